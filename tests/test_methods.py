"""The method registry is the one place methods are defined; the layers only import downwards."""
import ast
import dataclasses
from pathlib import Path

import numpy as np
import pytest
from process_support import wait_until

from uuv_feedback.law import FeedbackGains, FeedbackLaw
from uuv_planner import methods
from uuv_planner.evaluation.campaign import CampaignConfig
from uuv_bringup.mission_nodes import MissionOptions, node_parameters
from uuv_bringup import missions
from uuv_planner.methods import make_online_planner
from uuv_planner.online import OnlineConfig
from uuv_planner.planner import closed_loop
from uuv_planner.saa import draw_samples
from uuv_sim.scenario import generate

ROOT = Path(__file__).resolve().parents[1]
LAYERS = ["uuv_interfaces", "uuv_msgs_py", "uuv_sim", "uuv_feedback", "uuv_planner", "uuv_bringup"]
PYTHON_LAYERS = LAYERS[1:]  # uuv_interfaces is ament_cmake: .msg files, no Python of its own


def test_unknown_methods_are_refused_with_the_valid_names():
    for make in (lambda: methods.get("mpc"), lambda: CampaignConfig(methods=("ra-saa-fb", "mpc")),
                 lambda: missions.seeded(17, "mpc"), lambda: node_parameters(MissionOptions(bag=Path("b"), method="mpc"))):
        with pytest.raises(ValueError, match="unknown method 'mpc'; choose from ra-saa-fb, ra-saa, astar-pid-cbf, mppi"):
            make()
    with pytest.raises(ValueError, match="does not plan"):
        make_online_planner(OnlineConfig(compile=False), missions.seeded(17, "mppi"))
    assert methods.names(campaign_only=True) == ("ra-saa-fb", "ra-saa", "astar-pid-cbf", "mppi")
    assert methods.names(planning_only=True) == ("ra-saa-fb", "ra-saa", "ra-saa-fb-blind")
    assert CampaignConfig().methods == methods.names(campaign_only=True)
    assert methods.label("astar-pid-cbf") == "A*+PID+CBF" and methods.label("other") == "other"


def _feedback_node_on(mission):
    """A feedback node in its own context, given ``mission`` on the topic, until it has built its tracker."""
    import rclpy
    from rclpy.context import Context
    from rclpy.executors import SingleThreadedExecutor
    from std_msgs.msg import String
    from uuv_msgs_py import convert, topics

    from uuv_feedback.feedback_node import FeedbackNode

    ctx = Context()
    rclpy.init(context=ctx, args=["--ros-args"])
    try:
        node = FeedbackNode(context=ctx)
        owner = rclpy.create_node("owner", context=ctx)
        topics.publisher(owner, String, topics.MISSION).publish(convert.json_msg(mission.to_dict()))
        ex = SingleThreadedExecutor(context=ctx)
        ex.add_node(node)
        wait_until(lambda: node.tracker is not None, "the feedback node getting the mission", 10.0,
                   lambda: ex.spin_once(timeout_sec=0.05))
        gains = node.tracker.law.gains
        ex.shutdown()
        node.destroy_node()
        owner.destroy_node()
        return gains
    finally:
        rclpy.try_shutdown(context=ctx)


def test_the_registrys_gains_reach_the_planners_samples_the_tracker_and_the_campaign(monkeypatch):
    soft = FeedbackGains((400.0, 300.0, 200.0, 100.0), (40.0, 30.0, 20.0, 10.0))
    monkeypatch.setitem(methods.REGISTRY, "ra-saa-fb", dataclasses.replace(methods.get("ra-saa-fb"), gains=soft))
    mission = missions.seeded(17)  # the mission carries the registry's gains to every node
    assert mission.gains == soft
    # the planner's problem: its closed-loop samples are rolled with these gains
    scenario = generate(17)
    planner = make_online_planner(OnlineConfig(compile=False), mission)
    assert planner.config.gains == soft
    result = planner.plan(scenario.initial_state(), 0.0, warm=False)
    twin = draw_samples(np.random.default_rng(OnlineConfig().rng_seed), 10, 0.2, scenario.obstacle_array,
                        result.plan.steps, 0.05)
    replay = closed_loop(result.plan, FeedbackLaw(soft), twin.models, result.plan.nominal[0], twin.process, twin.sensing)
    assert np.allclose(replay.states, result.samples, rtol=1e-6, atol=1e-6)  # the plan is clipped to its bounds
    default = closed_loop(result.plan, FeedbackLaw(), twin.models, result.plan.nominal[0], twin.process, twin.sensing)
    assert not np.allclose(default.states, result.samples, atol=1e-3)  # other gains, other samples
    # the tracking node takes the same gains from the mission, and has no parameter of its own for them
    assert _feedback_node_on(mission) == soft
    assert not any("kp" in values or "kd" in values for values in node_parameters(MissionOptions(bag=Path("b"))).values())
    # and so is the campaign's controller
    controller = methods.make_controller("ra-saa-fb", 0.2)
    assert controller.config.gains == soft and controller.law.gains == soft


def test_ra_saa_flies_its_plan_open_loop_online():
    assert _feedback_node_on(missions.seeded(17, "ra-saa")) == FeedbackGains.open_loop()
    assert node_parameters(MissionOptions(bag=Path("b"), method="ra-saa"))["uuv_mission"]["method"] == "ra-saa"
    direct = node_parameters(MissionOptions(bag=Path("b"), method="mppi"))
    assert "uuv_planner" not in direct and "uuv_feedback" not in direct and "uuv_method" in direct
    assert direct["uuv_sim"]["min_state_subscribers"] == 2  # the method node and the recorder


def _imports(path: Path):
    tree = ast.parse(path.read_text())
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            yield from ((a.name, node.lineno) for a in node.names)
        elif isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            yield node.module, node.lineno


def test_no_import_climbs_the_layers_not_even_a_lazy_one():
    climbs = []
    for i, package in enumerate(LAYERS):
        for path in (ROOT / "ros_ws" / "src" / package).rglob("*.py"):
            for name, line in _imports(path):
                top = name.split(".")[0]
                if top in LAYERS and LAYERS.index(top) > i:
                    climbs.append(f"{path.relative_to(ROOT)}:{line} imports {name}")
    assert climbs == []


# import name -> (rosdep key, or None where rosdep has none; setup.py requirement). The keys were read
# in ros/rosdistro's rosdep/python.yaml (commit 000730dc); rosbags, mcap, osqp, dask and distributed
# have no key there, so package.xml cannot name them: they come from requirements.txt (README).
DEPENDENCY_KEYS = {
    "numpy": ("python3-numpy", "numpy"), "scipy": ("python3-scipy", "scipy"), "casadi": ("casadi-pip", "casadi"),
    "matplotlib": ("python3-matplotlib", "matplotlib"), "tqdm": ("python3-tqdm", "tqdm"),
    "yaml": ("python3-yaml", "PyYAML"), "psutil": ("python3-psutil", "psutil"),
    "websockets": ("python3-websockets", "websockets"),
    "rosbags": (None, "rosbags"), "mcap": (None, "mcap"), "osqp": (None, "osqp"), "dask": (None, "dask"),
    "distributed": (None, "distributed"), "foxglove": (None, "foxglove-sdk"),
}
# the ROS 2 Jazzy packages our package.xml files name (released in the distribution, so rosdep resolves them)
ROS_PACKAGES = {"rclpy", "std_msgs", "sensor_msgs", "geometry_msgs", "diagnostic_msgs", "visualization_msgs",
                "nav_msgs", "rosgraph_msgs", "trajectory_msgs", "builtin_interfaces", "rcl_interfaces",
                "ament_index_python", "domain_coordinator", "launch", "launch_ros", "ament_python", "tf2_msgs"}


def _declared(package: str):
    import re

    xml = (ROOT / "ros_ws" / "src" / package / "package.xml").read_text()
    keys = set(re.findall(r"<(?:exec_)?depend>([^<]+)</(?:exec_)?depend>", xml))
    setup = (ROOT / "ros_ws" / "src" / package / "setup.py").read_text()
    requires = set(re.findall(r'"([A-Za-z0-9_.-]+)"', setup[setup.index("install_requires"):].split("]")[0]))
    return keys, requires


def test_every_import_of_a_package_is_declared_in_its_manifests():
    import sys

    missing = []
    for package in PYTHON_LAYERS:
        src = ROOT / "ros_ws" / "src" / package
        if not src.exists():
            continue
        keys, requires = _declared(package)
        for path in (src / package).rglob("*.py"):
            for name, line in _imports(path):
                top = name.split(".")[0]
                if top in sys.stdlib_module_names or top == package:
                    continue
                where = f"{path.relative_to(ROOT)}:{line} imports {name}"
                if top == "uuv_interfaces":  # built by colcon (or tools/ros_wheels.py), not pip
                    want_xml, want_py = top, None
                elif top in LAYERS:
                    want_xml, want_py = top, top
                elif top in DEPENDENCY_KEYS:
                    want_xml, want_py = DEPENDENCY_KEYS[top]
                else:  # a ROS package (rclpy, the message packages): package.xml only
                    want_xml, want_py = top, None
                if want_xml is not None and want_xml not in keys:
                    missing.append(f"{where}: package.xml of {package} lacks {want_xml}")
                if want_py is not None and want_py not in requires:
                    missing.append(f"{where}: setup.py of {package} lacks {want_py}")
    assert sorted(set(m.split(": ", 1)[1] for m in missing)) == [], "\n".join(missing)


def test_every_rosdep_key_in_a_package_xml_is_one_that_resolves():
    resolvable = {key for key, _pip in DEPENDENCY_KEYS.values() if key} | ROS_PACKAGES | set(LAYERS) | {
        "python3-pytest"}
    unknown = {}
    for package in PYTHON_LAYERS:
        keys, _requires = _declared(package)
        xml = (ROOT / "ros_ws" / "src" / package / "package.xml").read_text()
        import re

        keys |= set(re.findall(r"<test_depend>([^<]+)</test_depend>", xml))
        if keys - resolvable:
            unknown[package] = sorted(keys - resolvable)
    assert unknown == {}
    readme = (ROOT / "README.md").read_text()
    for _key, pip in (v for v in DEPENDENCY_KEYS.values() if v[0] is None):
        assert f"`{pip}`" in readme, f"README should say that {pip} has no rosdep key"


def test_the_launch_file_the_installed_params_and_the_python_launcher_agree():
    import yaml

    from uuv_bringup.mission_nodes import PROCESS_NODES, params_file

    launch = ast.parse((ROOT / "ros_ws" / "src" / "uuv_bringup" / "launch" / "mission.launch.py").read_text())
    constants = {t.id: ast.literal_eval(node.value) for node in launch.body if isinstance(node, ast.Assign)
                 for t in node.targets if isinstance(t, ast.Name)}
    assert list(constants["NODES"]) == list(PROCESS_NODES.values())
    assert Path(*constants["PARAMS_FILE"]) == Path(params_file()).relative_to(Path(params_file()).parents[1])
    installed = yaml.safe_load(params_file().read_text())
    expected = {f"/**/{name}": {"ros__parameters": values}
                for name, values in node_parameters(MissionOptions(bag=Path("out/bag"))).items()}
    assert installed == expected
    assert set(installed) == {f"/**/{name}" for _pkg, _exe, name in PROCESS_NODES.values()}  # each node a section
    from uuv_msgs_py import topics

    assert "/" + constants["NAMESPACE"] == topics.NAMESPACE  # the launch file puts the graph where the launcher does
    assert tuple(constants["GLOBAL_TOPICS"]) == topics.GLOBAL_TOPICS  # and remaps what the launcher remaps
    from uuv_bringup.mission_node import MissionNodeConfig

    arguments = {name: default for name, default, _text in constants["ARGUMENTS"]}
    assert set(arguments) == {"seed", "method", "mission_file", "bag", "namespace"}
    cfg = MissionNodeConfig()
    assert (int(arguments["seed"]), arguments["method"], arguments["mission_file"]) == (cfg.seed, cfg.method,
                                                                                        cfg.mission_file)
    assert arguments["namespace"] == constants["NAMESPACE"] and arguments["bag"] == ""  # a new bag per launch


def test_the_evaluation_sits_on_top_of_the_planner():
    planner = ROOT / "ros_ws" / "src" / "uuv_planner" / "uuv_planner"
    offenders = []
    for path in planner.rglob("*.py"):
        if "evaluation" in path.relative_to(planner).parts:
            continue
        for node in ast.walk(ast.parse(path.read_text())):
            names = []
            if isinstance(node, ast.ImportFrom):
                names = [("." * node.level) + (node.module or "")] + [a.name for a in node.names]
            elif isinstance(node, ast.Import):
                names = [a.name for a in node.names]
            if any("evaluation" in n.split(".") for n in names):
                offenders.append(f"{path.relative_to(ROOT)}:{node.lineno}")
    assert offenders == []
