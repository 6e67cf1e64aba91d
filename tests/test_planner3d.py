"""The planner and the baselines on the 3D model: the SAA problem is the planar one on the plane, the
3D RA-SAA+FB and A*+PID+CBF fly lifted locations, and the pieces they share with the plane reduce to it."""
import numpy as np
import pytest

from uuv_msgs_py.layout import N_STATE_3D, PLANAR_IN_3D
from uuv_sim.kinds import PLANAR, THREE_D, kind_of, pack_obstacles_3d
from uuv_sim.model import ModelParams
from uuv_sim.model3d import ModelParams3d, joints_at_3d, output_map_3d, rest_state_3d, state_derivative_3d

FB_GAINS_KI = (400.0, 400.0, 400.0, 0.0)


def _lift_state(planar: np.ndarray) -> np.ndarray:
    lifted = np.zeros((*planar.shape[:-1], N_STATE_3D))
    lifted[..., list(PLANAR_IN_3D)] = planar
    return lifted


def _problems(n_samples=3, steps_cap=40):
    from uuv_feedback.law import FeedbackGains
    from uuv_planner.saa import SaaConfig, SaaProblem

    cfg = SaaConfig(gains=FeedbackGains(ki=FB_GAINS_KI, integral_error_clip=0.2), n_samples=n_samples, n_knots=6,
                    compile=False)
    return cfg, SaaProblem(cfg, steps_cap, ModelParams()), SaaProblem(cfg, steps_cap, ModelParams3d())


def test_the_3d_saa_problem_is_the_planar_one_on_the_plane():
    """Every row of the NLP (energy, terminal distance and speed, final depths, each sample's risk) and every
    closed-loop trajectory, at random inputs, noise, models and a sphere on the plane: to 1e-9."""
    from uuv_planner.saa import SampleSet, draw_samples

    cfg, planar, three_d = _problems()
    rng = np.random.default_rng(11)
    obstacle = np.array([[0.6, 4.2, 1.0]])
    samples = draw_samples(rng, cfg.n_samples, 0.2, obstacle, 40, cfg.dt_s)
    process = np.zeros((40, 6, cfg.n_samples))
    process[:, :4] = samples.process
    sensing = np.zeros((40, 12, cfg.n_samples))
    sensing[:, [0, 1, 2, 3, 6, 7, 8, 9]] = samples.sensing
    true = samples.models.obstacles  # (N, 1, 3): each sample's circle (x, d, radius)
    spheres = np.stack([true[..., 0], np.zeros_like(true[..., 0]), true[..., 1], true[..., 2]], axis=-1)
    lifted = SampleSet(samples.models, process, sensing, pack_obstacles_3d(spheres, np.zeros((3, 0, 3)), None, None))
    x0 = np.array([0.3, 3.0, 3.0, 1.5, 0.0, 0.0, 0.0, 0.0, *ModelParams().rest_trim(0.3)])
    target = (1.0, 4.8, 1.2)
    p2 = planar.parameters(x0, target, 30, samples, integral0_n=np.array([5.0, -3.0, 20.0, 0.0]))
    p3 = three_d.parameters(_lift_state(x0), (target[0], 0.0, target[1], target[2], 0.0), 30, lifted,
                            integral0_n=np.array([5.0, -3.0, 20.0, 0.0, 0.0, 0.0]))
    knots = rng.uniform(ModelParams().u_min, ModelParams().u_max, (6, 4)) * 0.3 + ModelParams().gravity_trim()
    w2 = planar.variables.fill({"knots_n": knots.ravel(), "objective_bound": 7.0}, 0.0)
    knots3 = np.zeros((6, 6))
    knots3[:, :4] = knots
    w3 = three_d.variables.fill({"knots_n": knots3.ravel(), "objective_bound": 7.0}, 0.0)
    assert list(planar.rows.blocks) == list(three_d.rows.blocks)
    g2 = np.asarray(planar.transcription.nlp(w2, p2)[1]).ravel()
    g3 = np.asarray(three_d.transcription.nlp(w3, p3)[1]).ravel()
    assert np.all(np.isfinite(g2)) and np.ptp(g2) > 0.1
    np.testing.assert_allclose(g3, g2, rtol=1e-9, atol=1e-9)
    traj2 = np.asarray(planar.transcription.report(w2, p2)[2])
    traj3 = np.asarray(three_d.transcription.report(w3, p3)[2])
    np.testing.assert_allclose(traj3[list(PLANAR_IN_3D)], traj2, rtol=1e-9, atol=1e-9)
    assert np.max(np.abs(np.delete(traj3, list(PLANAR_IN_3D), axis=0))) < 1e-12  # nothing leaves the plane


def test_a_3d_problem_refuses_what_it_cannot_fly_with_the_reason():
    from uuv_planner.saa import SaaConfig, SaaTranscription

    with pytest.raises(ValueError, match="still water only"):
        SaaTranscription(SaaConfig(water=True, compile=False), 40, ModelParams3d())
    with pytest.raises(ValueError, match="piles are obstacles of the 3D problem only"):
        SaaTranscription(SaaConfig(n_piles=1, compile=False), 40, ModelParams())
    with pytest.raises(ValueError, match="n_piles"):
        SaaConfig(n_piles=-1)
    assert kind_of(ModelParams()) is PLANAR and kind_of(ModelParams3d()) is THREE_D
    with pytest.raises(TypeError):
        kind_of(object())


def test_a_3d_solve_checks_its_samples_and_target_before_solving():
    from uuv_planner.saa import SolveRequest, draw_samples_3d
    from uuv_sim.scene3d import Scene3d

    cfg, _, three_d = _problems()
    scene = Scene3d((0.0, 0.0, 3.0, 0.0, 0.0), (1.5, 1.0, 4.0, 1.5, 1.0), 2.0, spheres=((0.8, 2.0, 3.5, 0.4),))
    samples = draw_samples_3d(np.random.default_rng(1), cfg.n_samples, 0.2, scene, 40, cfg.dt_s)
    x0 = rest_state_3d(scene.start_y)
    bad_target = three_d.solve(SolveRequest(x0, (1.5, 4.0, 1.5), 30, samples, np.zeros((0, 3))))
    assert bad_target.status == "infeasible" and "target must be 5 finite values" in bad_target.reason
    planar_samples = three_d.solve(SolveRequest(x0, scene.target_y, 30, samples.__class__(
        samples.models, samples.process, samples.sensing), np.zeros((0, 3))))
    assert "each sample's obstacles are 7 finite values" in planar_samples.reason
    above = three_d.solve(SolveRequest(x0, (1.5, 1.0, -0.5, 1.5, 1.0), 30, samples, np.zeros((0, 3))))
    assert "above the surface limit" in above.reason and above.plan is None


def test_the_3d_samples_draw_their_obstacles_around_the_estimate_and_their_noise_on_six_joints():
    from uuv_planner.saa import draw_samples_3d
    from uuv_sim.scene3d import Scene3d, Seabed

    scene = Scene3d((0.0, 0.0, 3.0, 0.0, 0.0), (1.5, 1.0, 4.0, 1.5, 1.0), 2.0, spheres=((0.8, 2.0, 3.5, 0.4),),
                    piles=((-3.0, 1.0, 0.5),), seabed=Seabed(9.0, 0.05, -0.02))
    a = draw_samples_3d(np.random.default_rng(4), 50, 0.2, scene, 12, 0.05)
    b = draw_samples_3d(np.random.default_rng(4), 50, 0.2, scene, 12, 0.05)
    assert a.process.shape == (12, 6, 50) and a.sensing.shape == (12, 12, 50)
    assert a.obstacle_rows.shape == (50, THREE_D.obstacle_width(1, 1)) == (50, 10)
    assert np.array_equal(a.obstacle_rows, b.obstacle_rows) and np.array_equal(a.process, b.process)
    sphere, pile, floor = a.obstacle_rows[:, :4], a.obstacle_rows[:, 4:7], a.obstacle_rows[:, 7:]
    assert np.all(np.abs(sphere[:, :3] - scene.spheres[0][:3]) <= 0.3) and np.ptp(sphere[:, 1]) > 0.3
    assert np.all(np.abs(sphere[:, 3] / 0.4 - 1.0) <= 0.1) and np.all(np.abs(pile[:, :2] - (-3.0, 1.0)) <= 0.3)
    assert np.all(np.abs(floor[:, 0] - 9.0) <= 0.3) and np.all(floor[:, 1:] == (0.05, -0.02))
    # the swing across the plane takes the swing's process noise, the vessel's sway its surge's
    std = a.process.std(axis=(0, 2))
    assert std[4] == pytest.approx(std[0], rel=0.3) and std[5] == pytest.approx(std[3], rel=0.3)
    mask = THREE_D.radius_mask(1, 1)
    assert list(np.flatnonzero(mask)) == [3, 6]


def test_the_rest_trim_holds_the_vehicle_still_anywhere_and_the_joints_put_it_where_asked():
    rng = np.random.default_rng(8)
    params = ModelParams3d()
    for _ in range(20):
        y = (rng.uniform(-4, 4), rng.uniform(-4, 4), rng.uniform(0.5, 8), rng.uniform(-4, 4), rng.uniform(-4, 4))
        q = np.array(joints_at_3d(y))
        np.testing.assert_allclose(output_map_3d(np.concatenate([q, np.zeros(12)])), y, atol=1e-12)
        state = np.concatenate([q, np.zeros(6), params.rest_trim(q[0], q[4])])
        derivative = state_derivative_3d(state, params.rest_trim(q[0], q[4]), params)
        assert np.max(np.abs(derivative)) < 1e-9  # at rest on the trim: nothing moves, no force changes
    np.testing.assert_allclose(params.rest_trim(0.3, 0.0)[:4], ModelParams().rest_trim(0.3), atol=1e-12)


def test_a_star_searches_a_3d_grid_around_a_sphere_and_the_cbf_is_the_planar_one_on_the_plane():
    from uuv_planner.baselines.astar_cbf import CbfModel, astar

    cell = 0.2
    origin = np.array([-2.0, -2.0, 0.0])
    axes = [origin[a] + cell * np.arange(21) for a in range(3)]
    gx, gy, gd = np.meshgrid(*axes, indexing="ij")
    blocked = np.hypot(np.hypot(gx, gy), gd - 2.0) < 0.9
    start, goal = (-1.8, -1.8, 0.2), (1.8, 1.8, 3.8)  # the sphere sits on the diagonal between them
    path = np.asarray(astar(start, goal, blocked, origin, cell))
    assert np.all(np.linalg.norm(path - (0.0, 0.0, 2.0), axis=1) >= 0.9 - 1e-9)
    assert np.allclose(path[0], start) and np.allclose(path[-1], goal)
    steps = np.abs(np.diff(np.round((path - origin) / cell), axis=0))
    assert np.all(steps <= 1) and np.any(steps.sum(axis=1) == 3)  # 26-connected: diagonal moves in space

    rng = np.random.default_rng(2)
    planar = np.zeros((5, 12))
    planar[:, 0] = rng.uniform(-0.5, 0.5, 5)
    planar[:, 1] = planar[:, 2] = rng.uniform(2.0, 5.0, 5)
    planar[:, 3:8] = rng.normal(0.0, 0.5, (5, 5))
    planar[:, 8:12] = ModelParams().rest_trim(planar[:, 0])
    h2, lf2, lg2 = CbfModel(ModelParams(), (10.0, 10.0, 1.0))(planar, np.array([0.5, 4.0, 1.0]))
    h3, lf3, lg3 = CbfModel(ModelParams3d(), (10.0, 10.0, 1.0))(_lift_state(planar), np.array([0.5, 0.0, 4.0, 1.0]))
    np.testing.assert_allclose(h3, h2, rtol=1e-9)
    np.testing.assert_allclose(lf3, lf2, rtol=1e-9)
    np.testing.assert_allclose(lg3[:, :4], lg2, rtol=1e-9, atol=1e-9)
    np.testing.assert_allclose(lg3[:, 4:], 0.0, atol=1e-9)  # on the plane no out-of-plane input moves h


def _lifted(location: int):
    from graph_support import ROOT
    from uuv_sim.scenario import load_scenarios
    from uuv_sim.scene3d import lift

    return lift(load_scenarios(ROOT / "data" / "authors_scenarios" / "path_100_obs.json")[location], location)


@pytest.mark.slow
@pytest.mark.parametrize("method, error_m", [("ra-saa-fb", 0.35), ("astar-pid-cbf", 0.7)])
def test_the_3d_methods_fly_sampled_plants_of_a_lifted_location_to_its_target_without_collision(method, error_m):
    """Lifted location 6: a sphere near the line and the target 1.4 m out of the plane."""
    from uuv_planner import methods
    from uuv_planner.evaluation.campaign3d import run_cell_3d

    scene = _lifted(6)
    controller = methods.make_controller(method, 0.2, model="3d")
    cell = run_cell_3d(controller, scene, 0.2, 6, seed=6)
    assert abs(scene.target_y[1]) > 1.0  # out of the plane
    assert np.linalg.norm(np.subtract(scene.start_y[:3], scene.target_y[:3])) > 3.0 * error_m
    assert np.mean(cell["final_error_m"]) <= error_m and not any(cell["collision"])
    if method == "ra-saa-fb":
        assert controller.result.feasible and controller.result.plan.model_kind == "3d"
        assert controller.result.cvar_m <= 1e-3 and controller.result.terminal_mean_distance_m <= 0.3 + 1e-3


def test_the_3d_station_keeper_is_the_planar_one_on_the_plane():
    """Holding a target on the plane, from states on it: the same commands on the planar inputs to 1e-9 over a
    hold of 40 steps (glide, winch fill and integral included), zero across the plane."""
    from uuv_feedback.law import FeedbackGains
    from uuv_feedback.tracker import StationKeeper

    gains = FeedbackGains(ki=FB_GAINS_KI, integral_error_clip=0.2)
    planar, three_d = StationKeeper(gains, ModelParams()), StationKeeper(gains, ModelParams3d())
    planar.hold((1.0, 4.0, 1.3), integral_n=np.array([3.0, -2.0, 15.0, 0.0]))
    three_d.hold((1.0, 0.0, 4.0, 1.3, 0.0), integral_n=np.array([3.0, -2.0, 15.0, 0.0, 0.0, 0.0]))
    rng = np.random.default_rng(5)
    x = np.zeros((4, 12))
    x[:, 0] = rng.uniform(-0.3, 0.3, 4)
    x[:, 1] = x[:, 2] = rng.uniform(3.0, 5.0, 4)
    x[:, 3] = rng.uniform(0.5, 2.0, 4)
    x[:, 4:8] = rng.normal(0.0, 0.2, (4, 4))
    x[:, 8:12] = ModelParams().rest_trim(x[:, 0])
    for k in range(40):
        state = x + 0.01 * k  # a drifting measurement: the glide and the integral both act
        u2 = planar.command(state, 0.05 * k)
        u3 = three_d.command(_lift_state(state), 0.05 * k)
        np.testing.assert_allclose(u3[:, :4], u2, rtol=1e-9, atol=1e-9)
        np.testing.assert_allclose(u3[:, 4:], 0.0, atol=1e-9)


@pytest.mark.slow
def test_after_arrival_the_3d_planner_keeps_station_at_a_target_out_of_the_plane():
    """Lifted location 7 (1.1 m out of the plane), RA-SAA+FB, then a 5 s dwell on the 3D station keeper:
    within 0.5 m of the target throughout, within 0.15 m at the end (the median plant; the worst of four,
    with its sampled mass and drag, within 0.25 m)."""
    from uuv_planner import methods
    from uuv_planner.evaluation.campaign3d import run_cell_3d

    scene = _lifted(7)
    cell = run_cell_3d(methods.make_controller("ra-saa-fb", 0.2, model="3d"), scene, 0.2, 4, seed=7, dwell_s=5.0)
    assert abs(scene.target_y[1]) > 1.0 and not any(cell["collision"])
    assert max(cell["dwell_max_error_m"]) <= 0.5
    assert np.median(cell["dwell_end_error_m"]) <= 0.15 < min(cell["final_error_m"])  # it closed in while holding
    assert max(cell["dwell_end_error_m"]) <= 0.25


def test_a_3d_mission_file_loads_round_trips_and_the_graph_refuses_it_with_the_reason():
    import json

    from uuv_bringup import missions
    from uuv_sim.mission import mission_for_graph, mission_from_dict
    from uuv_sim.scene3d import Scene3d, Seabed

    files = {p.name: p for p in missions.examples()}
    mission = missions.load(files["harbour_3d.yaml"])
    assert mission.model_kind == "3d" and isinstance(mission.scenario, Scene3d)
    assert mission.scenario.target_y == (-2.0, 1.5, 4.0, -2.0, 1.5) and mission.scenario.seabed == Seabed(8.0, 0.05)
    assert isinstance(mission.params, ModelParams3d) and mission.params.planar == mission.model
    wire = json.loads(json.dumps(mission.to_dict()))
    assert wire["model_kind"] == "3d" and mission_from_dict(wire) == mission
    planar = missions.seeded(17)
    assert "model_kind" not in planar.to_dict()  # the planar wire form is as it was
    assert mission_for_graph(planar.to_dict()) == planar
    with pytest.raises(ValueError, match="the graph's nodes fly planar missions"):
        mission_for_graph(wire)
    leg = mission.with_goal(mission.scenario.start_y, (-1.0, -1.0, 3.0, -1.0, -1.0), 2.0)
    assert leg.leg == 1 and leg.scenario.spheres == mission.scenario.spheres and leg.scenario.t_f_s > 2.0


@pytest.mark.parametrize("change, message", [
    (lambda d: d.update(model_kind="4d"), r"model_kind must be one of planar, 3d"),
    (lambda d: d["scenario"].update(target_y=[0.0, 1.0, 3.0]), r"scenario.target_y must be 5 numbers"),
    (lambda d: d["scenario"].update(obstacles=[[0, 1, 1]]), r"scenario: unknown key\(s\) obstacles"),
    (lambda d: d["scenario"].update(target_y=[0.0, 1.4, 2.9, 0.0, 1.4]), r"inside an obstacle or the seabed"),
    (lambda d: d["scenario"].update(target_y=[0.0, 0.0, 8.2, 0.0, 0.0]), r"inside an obstacle or the seabed"),
    (lambda d: d["scenario"].update(target_y=[0.0, 31.0, 5.0, 0.0, 0.0]), r"farther than the tether reaches"),
    (lambda d: d["scenario"].update(spheres=[[0.0, 1.4, 2.9]]), r"scenario.spheres\[\] must be 4 numbers"),
    (lambda d: d["scenario"].update(seabed={"depth_m": -1.0}), r"a seabed is a finite depth > 0"),
    (lambda d: d.update(environment={"current_surface_m_s": 0.2}), r"still water only"),
    (lambda d: d["scenario"].update(t_f_s=0.5), r"out of reach in a leg of 0.5 s"),
])
def test_a_3d_mission_refuses_what_it_cannot_fly_with_the_reason(change, message):
    from uuv_bringup import missions

    data = {"model_kind": "3d", "method": "ra-saa-fb",
            "scenario": {"start_y": [2.0, 0.0, 1.5, 2.0, 0.0], "target_y": [-2.0, 1.5, 4.0, -2.0, 1.5],
                         "spheres": [[0.0, 1.4, 2.9, 0.5]], "seabed": {"depth_m": 8.0}}}
    assert missions.from_dict(data).model_kind == "3d"
    change(data)
    with pytest.raises(ValueError, match=message):
        missions.from_dict(data)


@pytest.mark.slow
def test_the_3d_example_mission_flies_past_the_sphere_to_its_target_and_keeps_station():
    """harbour_3d.yaml in the campaign's closed loop: RA-SAA+FB on four sampled plants, a 5 s dwell."""
    from uuv_bringup import missions
    from uuv_planner import methods
    from uuv_planner.evaluation.campaign3d import run_cell_3d

    mission = missions.load(next(p for p in missions.examples() if p.name == "harbour_3d.yaml"))
    controller = methods.make_controller(mission.method, mission.eps, model="3d")
    cell = run_cell_3d(controller, mission.scenario, mission.eps, 4, seed=3, dwell_s=5.0)
    assert controller.result.feasible and not any(cell["collision"])
    assert np.mean(cell["final_error_m"]) <= 0.35 and max(cell["dwell_max_error_m"]) <= 0.5


def test_the_launcher_refuses_a_3d_mission_and_says_where_it_flies(tmp_path):
    import subprocess
    import sys

    from graph_support import ROOT
    from process_support import budget_s
    from uuv_bringup import missions

    path = next(p for p in missions.examples() if p.name == "harbour_3d.yaml")
    out = subprocess.run([sys.executable, str(ROOT / "scripts" / "mission.py"), "--mission", str(path), "--bag",
                          str(tmp_path / "bag")], capture_output=True, text=True, timeout=budget_s(120))
    assert out.returncode == 2 and "the graph's nodes fly planar missions" in out.stderr
    assert "scripts/evaluate.py --model 3d" in out.stderr and not (tmp_path / "bag").exists()


def test_a_3d_plan_travels_as_a_joint_trajectory_of_six_joints_and_a_planar_decoder_refuses_it():
    from rclpy.serialization import serialize_message
    from uuv_msgs_py import convert
    from uuv_msgs_py.layout import JOINT_NAMES_3D
    from uuv_msgs_py.types import Plan

    rng = np.random.default_rng(9)
    nominal = np.zeros((21, 18))
    nominal[:, :12] = rng.normal(0.0, 0.3, (21, 12))
    nominal[:, 1] = nominal[:, 2] = 3.0 + rng.random(21)
    plan = Plan(2.5, 0.05, rng.normal(0.0, 50.0, (20, 6)), nominal)
    assert plan.model_kind == "3d"
    msg = convert.plan_to_msg(plan)
    assert list(msg.joint_names) == list(JOINT_NAMES_3D) and len(msg.points[0].positions) == 6
    back = convert.raw_to_plan(serialize_message(msg), joints=JOINT_NAMES_3D)
    assert back.model_kind == "3d" and back.t0_s == pytest.approx(2.5) and back.dt_s == pytest.approx(0.05)
    np.testing.assert_allclose(back.u, plan.u)
    np.testing.assert_allclose(back.nominal[:, :12], plan.nominal[:, :12])  # force states are not carried
    with pytest.raises(convert.MessageError, match="joint names must be"):
        convert.msg_to_plan(msg)  # a planar decoder refuses it
    msg.points[3].positions[4] = 4.0  # phi beyond pi
    with pytest.raises(convert.MessageError, match=r"positions\[phi\] = 4 is beyond 3.14159"):
        convert.msg_to_plan(msg, joints=JOINT_NAMES_3D)


def test_the_feedback_tracker_flies_a_3d_plan_on_the_3d_simulation_and_holds_the_target_out_of_the_plane():
    """What the simulator and feedback nodes will run, ROS-free: RA-SAA+FB's plan of harbour_3d.yaml tracked by the
    feedback's tracker on the 3D simulation's true plant (``Simulation3d``, its sensing noise on), then
    ``hold:target`` for 5 s; a planar plan is refused."""
    from uuv_bringup import missions
    from uuv_feedback.tracker import HOLD_BAD_STATE, HOLD_TARGET, TRACK, PlanTracker, TrackerConfig
    from uuv_planner import methods
    from uuv_sim.simulation import SimConfig, Simulation3d
    from uuv_msgs_py.types import Plan

    mission = missions.load(next(p for p in missions.examples() if p.name == "harbour_3d.yaml"))
    scene = mission.scenario
    controller = methods.make_controller(mission.method, mission.eps, model="3d")
    controller.reset(scene, 1, np.random.default_rng(0))
    tracker = PlanTracker(TrackerConfig(), mission.params, mission.gains)
    tracker.arrive(scene.target_y, scene.t_f_s)
    assert tracker.offer(controller.plan, 0.0) == ""
    planar_plan = Plan(0.0, 0.05, np.zeros((3, 4)), np.tile([0.1, 3.0, 3.0, 0.0] + [0.0] * 8, (4, 1)))
    assert tracker.offer(planar_plan, 0.0) == "a planar plan, for a 3d vehicle"
    sim = Simulation3d(mission, SimConfig(plant_seed=3, physics_rate_hz=100.0, state_rate_hz=20.0))
    assert sim.clearance_m() > 0.0 and np.allclose(sim.true_output(), scene.start_y)
    dt, modes, error, clearance = sim.config.state_period_s, set(), [], []
    while sim.t_s < scene.t_f_s + 5.0 - 1e-9:
        u, mode = tracker.command(sim.measured_state(), sim.t_s)
        modes.add(mode)
        sim.advance(u, dt)
        error.append(np.linalg.norm(sim.true_output()[:3] - np.asarray(scene.target_y[:3])))
        clearance.append(sim.clearance_m())
    assert modes == {TRACK, HOLD_TARGET} and min(clearance) > 0.0
    arrival = int(round(scene.t_f_s / dt)) - 1
    assert error[arrival] <= 0.35 and max(error[arrival:]) <= 0.5 and error[-1] <= 0.15
    world = sim.world_info()
    assert len(world["spheres_true"]) == 1 and world["seabed_true"]["slope_x"] == 0.05
    assert Simulation3d(mission, SimConfig(plant_seed=3)).world_info() == world  # the truth is the seed's
    assert Simulation3d(mission, SimConfig(plant_seed=4)).world_info() != world
    with pytest.raises(ValueError, match="simulates a 3D mission, got a planar one"):
        Simulation3d(missions.seeded(17))
    assert tracker.command(np.zeros(12), 0.0)[1] == HOLD_BAD_STATE  # a planar state is unusable here
