"""The mission: one typed, validated description, from a seed or a YAML file, the same on the wire."""
import json
import math
import subprocess
import sys
from pathlib import Path

import pytest

from uuv_bringup import missions
from uuv_planner import methods
from uuv_sim.mission import FeedbackGains, Mission, goal_problem, mission_from_dict
from uuv_sim.scenario import generate
from process_support import budget_s

ROOT = Path(__file__).resolve().parents[1]
HARBOUR = ROOT / "ros_ws" / "src" / "uuv_bringup" / "uuv_bringup" / "missions" / "harbour_two_obstacles.yaml"


def test_a_seeded_mission_is_the_generators_scenario_with_the_registrys_gains():
    m = missions.seeded(17)
    assert m.scenario == generate(17) and m.method == "ra-saa-fb" and m.leg == 0 and m.start_s == 0.0
    assert m.gains == methods.get("ra-saa-fb").gains
    assert missions.seeded(17, "ra-saa").gains == FeedbackGains.open_loop()
    assert missions.seeded(17, "mppi").gains == FeedbackGains.open_loop()  # no PD feedback of its own


def test_the_dictionary_form_round_trips_through_json_exactly():
    for m in (missions.seeded(17), missions.seeded(3, "mppi", 0.4), missions.load(HARBOUR)):
        again = mission_from_dict(json.loads(json.dumps(m.to_dict())))
        assert again == m
        assert again.to_dict() == m.to_dict()


def test_the_cvar_level_is_a_mission_key_that_reaches_the_planners_problem():
    from uuv_planner.online import OnlineConfig

    data = {**_base(), "alpha": 0.05}
    mission = missions.from_dict(data)
    assert mission.alpha == 0.05 and mission_from_dict(json.loads(json.dumps(mission.to_dict()))) == mission
    assert missions.from_dict(_base()).alpha == 0.02  # a mission without the key (every older bag's) keeps the paper's
    assert missions.seeded(17, alpha=0.1).alpha == 0.1
    assert methods.saa_config(OnlineConfig(), mission).alpha == 0.05
    assert methods.make_online_planner(OnlineConfig(compile=False), mission).config.alpha == 0.05


def test_the_example_files_load_and_say_what_they_hold():
    files = {p.name: p for p in missions.examples()}
    assert {"harbour_two_obstacles.yaml", "seed17.yaml"} <= set(files)
    harbour = missions.load(files["harbour_two_obstacles.yaml"])
    assert len(harbour.scenario.obstacles) == 2 and harbour.scenario.start_y == (2.0, 1.5, 2.0)
    assert harbour.terminal.seabed_depth_m == 8.0 and harbour.gains == methods.get("ra-saa-fb").gains  # registry default
    seeded = missions.load(files["seed17.yaml"])
    assert seeded.scenario == generate(17) and seeded == missions.seeded(17)


def _base():
    return {"method": "ra-saa-fb", "scenario": {"start_y": [1.0, 2.0, 1.0], "target_y": [-1.0, 3.0, -1.0],
                                                  "obstacles": [[0.0, 5.0, 0.5]]}}


@pytest.mark.parametrize("change, message", [
    (lambda d: d.update(colour="red"), r"^mission: unknown key\(s\) colour; valid: "),
    (lambda d: d["scenario"].update(target=[0, 1, 0]), r"^scenario: unknown key\(s\) target; valid: "),
    (lambda d: d.update(model={"mass": 3.0}), r"^model: unknown key\(s\) mass; valid: "),
    (lambda d: d.update(terminal={"delta_m2": float("nan")}), r"^terminal.delta_m2 must be positive"),
    (lambda d: d["scenario"].update(target_y=[float("nan"), 3.0, 0.0]), r"^scenario.target_y must be finite"),
    (lambda d: d["scenario"].update(target_y=[0.0, -0.5, 0.0]), r"^Scenario.target_y: depth must be > 0"),
    (lambda d: d.update(terminal={"seabed_depth_m": 2.5}), r"^target depth 3.0 m is at or below the seabed"),
    (lambda d: d["scenario"].update(target_y=[0.0, 5.2, 0.0]), r"^target \(0.0, 5.2\) is inside the obstacle"),
    (lambda d: d["scenario"].update(start_y=[0.1, 4.8, 0.0]), r"^start \(0.1, 4.8\) is inside the obstacle"),
    (lambda d: d.update(method="mpc"), r"^unknown method 'mpc'; choose from ra-saa-fb"),
    (lambda d: d.update(eps=1.5), r"^eps must be in \[0, 1\)"),
    (lambda d: d.update(alpha=0.0), r"^alpha \(the CVaR level\) must be in \(0, 1\]"),
    (lambda d: d.update(alpha="0.05"), r"^alpha \(the CVaR level\) must be a number"),
    (lambda d: d.update(gains={"kp": [1, 2, 3]}), r"^FeedbackGains.kp must be 4 \(or, in 3D, 6\) finite gains"),
    (lambda d: d.update(gains={"kp": [1, 2, 3, "x"], "kd": [0, 0, 0, 0]}), r"^FeedbackGains.kp must be 4 \(or, in 3D, 6\) finite"),
    (lambda d: d["scenario"].update(obstacles=[[0.0, 1.0]]), r"^scenario.obstacles\[\] must be 3 numbers"),
    (lambda d: d.pop("method"), r"^mission: 'method' is required"),
    (lambda d: d.update(scenario={"seed": "17"}), r"^scenario.seed must be an integer"),
    # a forged /uuv/mission once crashed the scoring with these (TypeError, OverflowError)
    (lambda d: d.update(leg=None), r"^leg must be an integer in \[0, 2\^31\), got None"),
    (lambda d: d.update(leg=[1]), r"^leg must be an integer in \[0, 2\^31\), got \[1\]"),
    (lambda d: d.update(leg=float("inf")), r"^leg must be an integer"),
    (lambda d: d.update(leg=10**400), r"^leg must be an integer"),
    (lambda d: d.update(leg=2.0), r"^leg must be an integer"),
    (lambda d: d.update(leg=True), r"^leg must be an integer"),
])
def test_a_bad_mission_is_refused_with_its_reason(change, message):
    data = _base()
    missions.from_dict(data)  # the base is good
    change(data)
    with pytest.raises(ValueError, match=message):
        missions.from_dict(data)


def test_a_mission_file_that_is_not_a_mission_is_refused_naming_the_file(tmp_path):
    for text, message in (("[1, 2", "not YAML"), ("- 1\n- 2\n", "a mission is a mapping"),
                          ("method: ra-saa-fb\nscenario: {seed: 17}\nspeed: 3\n", "unknown key")):
        path = tmp_path / "bad.yaml"
        path.write_text(text)
        with pytest.raises(ValueError, match=f"^mission file {path}: .*{message}"):
            missions.load(path)
    with pytest.raises(ValueError, match="^mission file .*missing.yaml: No such file"):
        missions.load(tmp_path / "missing.yaml")
    path = tmp_path / "bad.yaml"
    out = subprocess.run([sys.executable, str(ROOT / "scripts" / "mission.py"), "--mission", str(path),
                          "--bag", str(tmp_path / "bag")], capture_output=True, text=True, timeout=budget_s(120))
    assert out.returncode == 2 and "unknown key(s) speed" in out.stderr and not (tmp_path / "bag").exists()
    out = subprocess.run([sys.executable, str(ROOT / "scripts" / "mission.py"), "--mission", str(HARBOUR),
                          "--seed", "3", "--bag", str(tmp_path / "bag")], capture_output=True, text=True, timeout=budget_s(120))
    assert out.returncode == 2 and "drop --seed" in out.stderr


def test_a_mission_file_of_any_size_and_shape_is_a_mission_or_one_line(tmp_path):
    """Each once gave a traceback, took half a minute, or misled."""
    import os

    base = "method: ra-saa-fb\nscenario: {seed: 17}\n"
    obstacles = ", ".join(["[0.0, 9.0, 0.1]"] * 65)
    cases = (
        (base + "leg: [1]\n", "leg must be an integer"),
        (base + "leg: null\n", "leg must be an integer"),
        (base + "eps: .inf\n", "eps must be in"),
        (base + "eps: " + "9" * 400 + "\n", "eps must be in"),
        ("a: " + "[" * 10_000 + "]" * 10_000 + "\n", "nested too deeply|not YAML"),
        (base + "name: " + "x" * 300 + "\n", "name must be a string of at most 200 characters"),
        ("method: ra-saa-fb\nscenario: {start_y: [0, 2, 0], target_y: [3, 3, 3], obstacles: [" + obstacles + "]}\n",
         "65 obstacles, at most 64"),
        (base + "# " + "x" * (1 << 20) + "\n", "bytes, at most 1048576"),
    )
    for text, message in cases:
        path = tmp_path / "m.yaml"
        path.write_text(text)
        with pytest.raises(ValueError, match=f"^mission file {path}: .*({message})"):
            missions.load(path)
    path = tmp_path / "m.yaml"
    path.write_text(base + "eps: 2e-1\nalpha: 5e-2\n")  # YAML 1.1 would read these as strings
    assert (missions.load(path).eps, missions.load(path).alpha) == (0.2, 0.05)
    fifo = tmp_path / "fifo.yaml"
    os.mkfifo(fifo)
    with pytest.raises(ValueError, match="not a regular file"):
        missions.load(fifo)


def test_a_goal_is_a_new_leg_from_where_the_vehicle_is():
    m = missions.seeded(17)
    leg = m.with_goal((0.0, 3.0, 0.2), (-1.0, 4.0, -1.0), 5.0)
    assert leg.leg == 1 and leg.start_s == 5.0 and leg.scenario.start_y == (0.0, 3.0, 0.2)
    assert leg.scenario.t_f_s == 5.0 + 4.0  # docs/design.md §2 horizon: ceil(1.0 / 0.3) = 4 s, even
    assert leg.scenario.obstacles == m.scenario.obstacles and leg.gains == m.gains and leg.method == m.method
    (x_o, d_o, a_o), = m.scenario.obstacles
    assert goal_problem((x_o, d_o, x_o), m.scenario.obstacles).startswith("(")
    assert "inside the obstacle" in goal_problem((x_o, d_o + 0.9 * a_o, x_o), m.scenario.obstacles)
    assert "above the surface" in goal_problem((0.0, 0.0, 0.0), ())
    assert "below the seabed" in goal_problem((0.0, 25.0, 0.0), ())
    assert "finite" in goal_problem((0.0, math.inf, 0.0), ())
    assert goal_problem((0.0, 3.0, 0.0), ()) == ""
    with pytest.raises(ValueError, match="depth must be > 0"):
        m.with_goal((0.0, 3.0, 0.2), (0.0, -1.0, 0.0), 5.0)
    assert isinstance(leg, Mission)
    # 10 km away was a 20 002 s leg that froze lockstep; the mission node refuses it with this reason
    with pytest.raises(ValueError, match="a leg of 20000 s, at most 120 s: .* through nearer goals"):
        m.with_goal((0.0, 3.0, 0.0), (10_000.0, 3.0, 10_000.0), 5.0)
    assert m.with_goal((0.0, 3.0, 0.0), (30.0, 3.0, 30.0), 5.0).scenario.t_f_s == 5.0 + 60.0  # 30 m at 0.5 m/s


def test_a_goal_lies_within_the_tether_and_a_leg_within_the_actuators_reach():
    """The workspace of a goal: its depth range, the tether's length from its vessel, and an arrival time
    that the actuators at their limits can make (a lower bound: a refused goal is out of reach)."""
    from uuv_sim.mission import leg_problem
    from uuv_sim.model import ModelParams

    m = missions.seeded(17)
    assert "farther than the tether reaches (max_tether_m 30 m)" in goal_problem((25.0, 18.0, 0.0), ())
    assert goal_problem((20.0, 18.0, 0.0), ()) == ""  # 26.9 m of tether
    short = ModelParams(max_tether_m=10.0)
    assert "tether" in goal_problem((0.0, 12.0, 0.0), (), params=short)
    with pytest.raises(ValueError, match="max_tether_m must exceed min_radius_m"):
        ModelParams(max_tether_m=0.2)
    vessel, relative = ModelParams().top_speeds_m_s()
    assert (vessel, relative) == (6000.0 / 1000.0, 6000.0 / 300.0)  # the vessel's and the winch's drag
    # 100 m of vessel travel needs at least 100 / 6 s
    assert "out of reach in a leg of 10 s" in leg_problem((0.0, 3.0, 0.0), (100.0, 3.0, 100.0), 10.0)
    assert leg_problem((0.0, 3.0, 0.0), (100.0, 3.0, 100.0), 17.0) == ""
    with pytest.raises(ValueError, match="out of reach"):
        m.with_goal((0.0, 3.0, 0.0), (100.0, 3.0, 100.0), 5.0, t_f_s=15.0)
    with pytest.raises(ValueError, match="tether reaches"):
        m.with_goal((0.0, 3.0, 0.0), (0.0, 3.0, 40.0), 5.0)
    with pytest.raises(ValueError, match="tether reaches"):
        mission_from_dict({**m.to_dict(), "model": {**m.to_dict()["model"], "max_tether_m": 5.0},
                           "scenario": {"start_y": [0, 3, 0], "target_y": [0, 6, 0], "obstacles": []}})


def test_a_missions_terminal_bound_is_0_2_m_and_a_files_keys_change_it_key_by_key():
    """Station keeping travels whatever of the bound the plan used, so a mission arrives within 0.2 m;
    the campaign's and plan.py's problem keeps the authors' 0.3 m."""
    from uuv_planner.saa import SaaConfig
    from uuv_sim.mission import MISSION_TERMINAL

    def gains(name):
        return methods.get(name).gains

    base = {"scenario": {"seed": 17}, "method": "ra-saa-fb"}
    assert mission_from_dict(base, gains).terminal == MISSION_TERMINAL and MISSION_TERMINAL.delta_m == 0.2
    slower = mission_from_dict({**base, "terminal": {"delta_v_m_s": 0.2}}, gains).terminal
    assert (slower.delta_m, slower.delta_v_m_s, slower.form) == (0.2, 0.2, "authors")
    squared = mission_from_dict({**base, "terminal": "paper-squared"}, gains).terminal
    assert squared.form == "paper-squared" and squared.delta_m2 == MISSION_TERMINAL.delta_m2
    assert SaaConfig().terminal.delta_m == 0.3
