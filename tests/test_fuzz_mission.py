"""Fuzzing the edges (the two costliest decoders, in a file of their own so the two test workers share the load).

Each payload must become a typed object or a ``MessageError`` (``ValueError``
for the mission's dictionary form); nothing else may escape. The plant must
stay finite under any finite command, however large.
"""
import functools
import json
import math

import pytest
from hypothesis import assume, given
from hypothesis import strategies as st

from fuzz_support import (FUZZ, SPOILS, any_float, decodes_or_refuses, float_lists, names, seconds, variants)

from uuv_msgs_py import convert


@pytest.mark.slow
@FUZZ
@given(names, st.lists(st.tuples(float_lists, float_lists, float_lists, st.integers(-5, 2**31 - 1),
                                 st.integers(0, 10**9 - 1)), max_size=6), seconds)
def test_any_joint_trajectory_is_a_plan_or_a_message_error(name, points, sec):
    from builtin_interfaces.msg import Duration
    from trajectory_msgs.msg import JointTrajectory, JointTrajectoryPoint

    for k in range(SPOILS):
        msg = JointTrajectory(joint_names=name)
        msg.header.stamp.sec = sec
        msg.points = [JointTrajectoryPoint(positions=variants(p)[k], velocities=v, effort=variants(e)[k],
                                           time_from_start=Duration(sec=s, nanosec=n)) for p, v, e, s, n in points]
        decodes_or_refuses(convert.msg_to_plan, msg)


json_values = st.recursive(
    st.one_of(st.none(), st.booleans(), st.integers(-10**30, 10**30), any_float, st.text(max_size=10)),
    lambda children: st.one_of(st.lists(children, max_size=5), st.dictionaries(st.text(max_size=12), children,
                                                                               max_size=6)),
    max_leaves=8)
mission_keys = st.sampled_from(["scenario", "method", "gains", "eps", "model", "noise", "obstacle_uncertainty",
                                "terminal", "leg", "start_s", "name", "seed", "start_y", "target_y", "obstacles",
                                "t_f_s", "kp", "kd", "m", "delta_m2"])
missionish = st.recursive(json_values, lambda children: st.dictionaries(mission_keys, children, max_size=6),
                          max_leaves=12)


@pytest.mark.slow
@FUZZ
@given(st.one_of(missionish, st.text(max_size=60)))
def test_any_string_is_a_mission_or_a_clear_refusal(value):
    from std_msgs.msg import String

    from uuv_sim.mission import Mission, mission_from_dict

    try:
        text = value if isinstance(value, str) else json.dumps(value)
    except (ValueError, TypeError):
        assume(False)
    # the document, and nine spoilt versions of it: cut short, doubled, NaN-laden, an overflowing number,
    # wrapped in a list, its first character gone, its quotes gone, upper case, reversed
    spoilt = (text, text[: len(text) // 2], text + text, text.replace("0", "NaN", 1), text.replace("1", "1e999", 1),
              f"[{text}]", text[1:], text.replace('"', ""), text.upper(), text[::-1])
    assert len(spoilt) == SPOILS
    for payload in spoilt:
        try:
            mission = mission_from_dict(convert.msg_to_json(String(data=payload), "mission"))
        except ValueError:
            continue
        assert isinstance(mission, Mission)
        assert all(math.isfinite(v) for v in (*mission.scenario.start_y, *mission.scenario.target_y))


def _leaf_paths(value, path=()):
    """Every path into a mission's dictionary form: each key of each mapping, each item of each list."""
    yield path
    if isinstance(value, dict):
        for key, child in value.items():
            yield from _leaf_paths(child, (*path, key))
    elif isinstance(value, list):
        for i, child in enumerate(value):
            yield from _leaf_paths(child, (*path, i))


def _replaced(value, path, new):
    if not path:
        return new
    head, rest = path[0], path[1:]
    copy = dict(value) if isinstance(value, dict) else list(value)
    copy[head] = _replaced(value[head], rest, new)
    return copy


@functools.cache
def _valid_mission_dict():
    from uuv_sim.environment import Environment
    from uuv_sim.mission import FeedbackGains, seeded_mission

    return seeded_mission(17, "ra-saa-fb", FeedbackGains(), environment=Environment(0.1, 0.05)).to_dict()


@functools.cache
def _mission_paths() -> list:
    return list(_leaf_paths(_valid_mission_dict()))[1:]


@pytest.mark.slow
@FUZZ
@given(json_values, st.randoms(use_true_random=False))
def test_any_value_at_any_key_of_a_valid_mission_is_a_mission_or_one_value_error(value, rng):
    """A valid mission with one value changed anywhere in it: the deep paths the random documents above seldom
    reach (``leg: null`` once crashed the scoring with a TypeError, a 400-digit number with an OverflowError)."""
    from uuv_sim.mission import Mission, mission_from_dict

    base = _valid_mission_dict()
    for path in rng.sample(_mission_paths(), SPOILS):  # each drawn value at ten places
        try:
            mission = mission_from_dict(_replaced(base, path, value))
        except ValueError:
            continue
        assert isinstance(mission, Mission)
        assert all(math.isfinite(v) for v in (*mission.scenario.start_y, *mission.scenario.target_y))
