"""Fuzzing the edges: every decoder meets random and adversarial payloads, the plant meets any finite command.

Each payload must become a typed object or a ``MessageError`` (``ValueError``
for the mission's dictionary form); nothing else may escape. The plant must
stay finite under any finite command, however large.
"""

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from fuzz_support import (EXAMPLES, FUZZ, SCALES, any_float, decodes_or_refuses, float_lists, names, nanoseconds,
                          seconds, stamp, variants)

from uuv_msgs_py import convert
from uuv_msgs_py.layout import JOINT_NAMES_3D


@pytest.mark.slow
@FUZZ
@given(names, float_lists, float_lists, float_lists, seconds, nanoseconds)
def test_any_joint_state_is_a_state_a_command_and_an_integral_or_a_message_error(name, pos, vel, eff, sec, nsec):
    from sensor_msgs.msg import JointState

    for p, v, e in zip(variants(pos), variants(vel), variants(eff)):
        msg = JointState(name=name, position=p, velocity=v, effort=e)
        stamp(msg, sec, nsec)
        decodes_or_refuses(convert.msg_to_state, msg)
        decodes_or_refuses(lambda m: convert.msg_to_state(m, JOINT_NAMES_3D), msg)
        decodes_or_refuses(convert.msg_to_command, msg)
        decodes_or_refuses(convert.msg_to_integral, msg)


@pytest.mark.slow
@FUZZ
@given(st.lists(st.tuples(any_float, any_float, any_float), max_size=6), any_float, any_float, any_float, seconds,
       nanoseconds)
def test_any_typed_estimate_is_an_obstacle_estimate_or_a_message_error(obstacles, halfwidth, size_rel, next_s, sec,
                                                                       nsec):
    from uuv_interfaces.msg import Obstacle, ObstacleEstimate

    for scale in SCALES:
        msg = ObstacleEstimate(obstacles=[Obstacle(x_m=x * scale, depth_m=d, radius_m=a * scale) for x, d, a in obstacles],
                               position_halfwidth_m=halfwidth, size_rel=size_rel, next_update_s=next_s * scale)
        stamp(msg, sec, nsec)
        decodes_or_refuses(convert.msg_to_obstacle_estimate, msg)


@pytest.mark.slow
@FUZZ
@given(st.lists(any_float, min_size=7, max_size=7), st.integers(0, 2**32 - 1), st.booleans())
def test_any_planner_tick_is_a_tick_answer_or_a_message_error(floats, iterations, feasible):
    from uuv_interfaces.msg import PlannerTick

    names = [k for k in convert.TICK_FIELDS if k not in ("iterations", "feasible")]
    msg = PlannerTick(iterations=iterations, feasible=feasible, **dict(zip(names, floats)))
    decodes_or_refuses(convert.msg_to_tick, msg)


@pytest.mark.slow
@FUZZ
@given(st.sampled_from(["world", "", "base_link", "world\x00"]), any_float, any_float, any_float)
def test_any_point_is_a_goal_or_a_message_error(frame, x, y, z):
    from geometry_msgs.msg import PointStamped

    for scale in SCALES:
        msg = PointStamped()
        msg.header.frame_id = frame
        msg.point.x, msg.point.y, msg.point.z = x * scale, y, z * scale
        decodes_or_refuses(convert.msg_to_goal, msg)


def test_sat_is_exact_for_any_finite_input():
    from uuv_sim.model import ModelParams, sat

    P = ModelParams()
    rng = np.random.default_rng(0)
    magnitudes = 10.0 ** rng.uniform(-3, 300, size=(EXAMPLES, 4))
    v = magnitudes * rng.choice([-1.0, 1.0], size=(EXAMPLES, 4))
    out = sat(v, P)
    assert np.all(out >= P.u_min) and np.all(out <= P.u_max)
    width = P.sat_softness * 0.5 * (P.u_max - P.u_min)
    beyond = np.abs(v) > P.u_max + width
    assert np.array_equal(out[beyond], np.sign(v[beyond]) * np.broadcast_to(P.u_max, v.shape)[beyond])
    inside = np.abs(v) < P.u_max - width
    assert np.array_equal(out[inside], v[inside])
    order = np.argsort(v[:, 2])
    assert np.all(np.diff(out[order, 2]) >= 0.0)  # monotone


def test_the_plant_stays_finite_under_random_commands_of_any_magnitude():
    from uuv_sim.mission import FeedbackGains, seeded_mission
    from uuv_sim.simulation import SimConfig, Simulation

    sim = Simulation(seeded_mission(17, "ra-saa-fb", FeedbackGains()), SimConfig(plant_seed=3))
    rng = np.random.default_rng(1)
    for _ in range(EXAMPLES):
        u = rng.choice([-1.0, 1.0], size=4) * 10.0 ** rng.uniform(-2, 300, size=4)
        sim.advance(u, sim.config.state_period_s)
    assert np.all(np.isfinite(sim.true_state())) and np.all(np.isfinite(sim.measured_state()))
    assert np.all(np.abs(sim.true_state()[8:]) <= 6000.0 + 1e-9)  # the force states stay within the bounds


@pytest.mark.slow
@FUZZ
@given(st.lists(st.tuples(st.sampled_from(sorted(convert.STATUS_NUMBERS | convert.STATUS_COUNTS) + ["status", "mode", ""]),
                          st.one_of(st.text(max_size=12), any_float.map(repr), st.integers().map(str))), max_size=8))
def test_any_status_is_statuses_or_a_message_error(pairs):
    """The score's inputs: every value a status can carry, as the reader meets it in a bag."""
    from diagnostic_msgs.msg import KeyValue

    for variant in (pairs, pairs[::-1], [(k, v * 3) for k, v in pairs], [(k, v[:1]) for k, v in pairs],
                    [(k, " " + v) for k, v in pairs], [(k, v + "e9") for k, v in pairs], [(k, "nan") for k, _ in pairs],
                    [(k, "-1") for k, _ in pairs], [(k, "") for k, _ in pairs], pairs * 20):
        msg = convert.diagnostics_msg("uuv_sim", "ok", "fuzz", {}, 1.0)
        msg.status[0].values = [KeyValue(key=k, value=v) for k, v in variant]
        decodes_or_refuses(convert.msg_to_diagnostics, msg)


cell_values = st.one_of(any_float, st.integers(), st.booleans(), st.text(max_size=4), st.none(),
                        st.lists(any_float, max_size=5))


@pytest.mark.slow
@FUZZ
@given(st.dictionaries(st.sampled_from(["final_error_m", "collision", "energy_ns", "energy_n2s", "min_clearance_m",
                                        "offline_time_s", "online_time_s", "paths_y", "models", "seed", "format"]),
                       st.one_of(cell_values, st.lists(cell_values, max_size=5)), max_size=11))
def test_any_cell_payload_is_a_cell_or_a_reason(changes):
    """A resumed campaign meets whatever a cell file holds: the check names a reason, it never raises."""
    import json

    from uuv_planner.evaluation.campaign import CampaignConfig, check_cell

    config = CampaignConfig(locations=1, models=3, eps=(0.2,), methods=("mppi",))
    key = config.cell_key("mppi", 0.2, 0)
    good = {**key, "final_error_m": [0.3] * 3, "collision": [0, 1, 0], "energy_ns": [5e3] * 3,
            "energy_n2s": [4e6] * 3, "min_clearance_m": [0.5] * 3, "offline_time_s": 1.0, "online_time_s": 0.1}
    assert check_cell(good, key) is None
    for payload in ({**good, **changes}, changes, {**good, **{k: [v] * 3 for k, v in changes.items()}},
                    json.loads(json.dumps({**good, **changes}, default=str).replace("NaN", "1e999"))):
        reason = check_cell(payload, key)
        assert reason is None or isinstance(reason, str)
