"""What the fuzz suites share: the payload budget, hypothesis settings, adversarial strategies and checks."""
import math

from hypothesis import HealthCheck, settings
from hypothesis import strategies as st

from uuv_msgs_py import convert
from uuv_msgs_py.layout import JOINT_NAMES, JOINT_NAMES_3D

EXAMPLES = 10_000  # payloads per decoder: 1000 generated ones, each sent as itself and 9 adversarial variants
SPOILS = 10  # the payloads each generated example becomes (drawing the example costs more than decoding one)
SCALES = (1.0, 1e300, -1e300, math.nan, math.inf, -math.inf, -1.0, 0.0, 1e-300, 5e-324)  # for scalar fields
FUZZ = settings(max_examples=EXAMPLES // SPOILS, deadline=None, suppress_health_check=list(HealthCheck), derandomize=True,
                database=None)

# floats a sender can put in a float64 field: ordinary, huge, tiny, NaN and the infinities
any_float = st.one_of(st.floats(allow_nan=True, allow_infinity=True), st.sampled_from([0.0, 1e300, -1e300, 5e-324]),
                      st.floats(-10.0, 10.0))
float_lists = st.lists(any_float, max_size=14)
names = st.one_of(st.just(list(JOINT_NAMES)), st.just(list(JOINT_NAMES_3D)),
                  st.lists(st.sampled_from([*JOINT_NAMES_3D, "", "x", "θ"]), max_size=7),
                  st.lists(st.text(max_size=8), max_size=6))
seconds = st.integers(-(2**31), 2**31 - 1)
nanoseconds = st.integers(0, 2**32 - 1)


def decodes_or_refuses(decode, msg):
    try:
        decode(msg)
    except convert.MessageError:
        pass  # a clear refusal is the other allowed outcome


def variants(values: list) -> list[list]:
    """A generated float list and its ``SPOILS - 1`` adversarial variants: huge of either sign, poisoned with
    NaN and with an infinity, truncated, one too long, empty, reversed, giant."""
    return [values, [v * 1e300 for v in values], [v * -1e300 for v in values], [math.nan, *values[1:]],
            [*values[:-1], -math.inf], values[:-1], [*values, 0.0], [], values[::-1], (values or [1.0]) * 1000]


def stamp(msg, sec, nsec):
    msg.header.stamp.sec, msg.header.stamp.nanosec = sec, nsec
