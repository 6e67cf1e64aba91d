"""The graph's own message types: built into the venv by the bootstrap, found where ROS tools look."""
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "tools"))

#: every type of uuv_interfaces, with its fields and their types as rosidl generates them
EXPECTED = {
    "Obstacle": {"x_m": "double", "depth_m": "double", "radius_m": "double"},
    "ObstacleEstimate": {"header": "std_msgs/Header", "obstacles": "sequence<uuv_interfaces/Obstacle>",
                         "position_halfwidth_m": "double", "size_rel": "double", "next_update_s": "double"},
    "PlannerTick": {"header": "std_msgs/Header", "tick_s": "double", "next_tick_s": "double", "plan_t0_s": "double",
                    "solve_time_s": "double", "iterations": "uint32", "cvar_m": "double",
                    "terminal_mean_sq_error_m2": "double", "status": "string", "reason": "string",
                    "feasible": "boolean",
                    "certified_collision_bound": "double"},
}


def test_the_ament_index_lists_the_packages_types_and_each_has_its_fields(monkeypatch):
    import importlib

    from ament_index_python.packages import get_package_share_directory
    from ament_index_python.resources import get_resource

    monkeypatch.setenv("AMENT_PREFIX_PATH", sys.prefix)  # the venv is the prefix the bootstrap installs into
    content, _prefix = get_resource("rosidl_interfaces", "uuv_interfaces")
    listed = sorted(Path(line).stem for line in content.splitlines() if line.endswith(".msg"))
    assert listed == sorted(EXPECTED)
    module = importlib.import_module("uuv_interfaces.msg")
    for name, fields in EXPECTED.items():
        assert getattr(module, name).get_fields_and_field_types() == fields, name
        assert (Path(get_package_share_directory("uuv_interfaces")) / "msg" / f"{name}.msg").is_file()


def test_a_typed_tick_round_trips_through_cdr_and_through_the_bags_typestore():
    import math

    from rclpy.serialization import deserialize_message, serialize_message
    from uuv_interfaces.msg import PlannerTick

    from uuv_msgs_py import convert
    from uuv_msgs_py.bag import typestore
    from uuv_msgs_py.types import TickAnswer

    msg = convert.tick_msg(TickAnswer(3.0, 4.0, 3.0), 0.25, 17, -0.02, 0.09, True, 0.004, "budget", "x" * 900)
    assert (msg.status, len(msg.reason)) == ("budget", convert.MAX_REASON_CHARS)
    data = serialize_message(msg)
    back = deserialize_message(data, PlannerTick)
    assert convert.msg_to_tick(back) == convert.msg_to_tick(msg)
    rosbags_view = typestore().deserialize_cdr(bytes(data), "uuv_interfaces/msg/PlannerTick")
    assert (rosbags_view.iterations, rosbags_view.feasible, rosbags_view.certified_collision_bound) == (17, True, 0.004)
    assert math.isnan(convert.msg_to_tick(convert.tick_msg(TickAnswer(3.0, None, None)))[1]["plan_t0_s"])


def test_the_wheel_builders_include_paths_are_pointed_at_this_interpreters(tmp_path):
    from ros_wheels import fix_exported_paths

    export = tmp_path / "share" / "std_msgs" / "cmake"
    export.mkdir(parents=True)
    text = ('set_target_properties(x PROPERTIES INTERFACE_INCLUDE_DIRECTORIES "/opt/python/cp311-cp311/include/'
            'python3.11;/opt/python/cp311-cp311/lib/python3.11/site-packages/numpy/_core/include")\n')
    (export / "export_std_msgs__rosidl_generator_pyExport.cmake").write_text(text)
    (export / "other.cmake").write_text("set(A /opt/ros/jazzy)\n")
    changed = fix_exported_paths(tmp_path / "share", "/venv/include/python3.11", "/venv/numpy/include")
    assert [p.name for p in changed] == ["export_std_msgs__rosidl_generator_pyExport.cmake"]
    assert '"/venv/include/python3.11;/venv/numpy/include"' in changed[0].read_text()
    assert fix_exported_paths(tmp_path / "share", "/venv/include/python3.11", "/venv/numpy/include") == []


def test_a_missing_compiler_is_named_before_cmake_runs(tmp_path):
    from ros_wheels import build, missing_compilers

    assert missing_compilers({"CC": "/nonexistent/cc", "CXX": "c++"}) == ["/nonexistent/cc"]
    assert missing_compilers({}) == []  # this machine builds the packages
    env = {"CC": "/nonexistent/cc"}
    with pytest.MonkeyPatch.context() as mp:
        for k, v in env.items():
            mp.setenv(k, v)
        with pytest.raises(RuntimeError, match="needs a C and a C\\+\\+ compiler; not found: /nonexistent/cc"):
            build(ROOT / "ros_ws" / "src" / "uuv_interfaces", tmp_path, tmp_path / "build")


def test_the_venvs_exports_name_no_path_of_the_wheel_builder():
    share = Path(sys.prefix) / "share"
    stale = [p for p in share.glob("*/cmake/*.cmake") if "/opt/python/" in p.read_text()]
    assert not stale, stale[:3]


@pytest.mark.parametrize("package", ["uuv_interfaces", "tf2_msgs"])
def test_the_interface_packages_import_with_their_type_support(package):
    import importlib

    from rclpy.type_support import check_for_type_support

    module = importlib.import_module(f"{package}.msg")
    for name in dir(module):
        cls = getattr(module, name)
        if isinstance(cls, type) and hasattr(cls, "get_fields_and_field_types"):
            check_for_type_support(cls)  # raises if the C type support did not load


def test_the_frames_are_the_state_geometry_and_the_section_turns_clicks_into_the_plane():
    """/tf's uuv sits where the output map puts the vehicle; a point in section maps to world as the
    static transform says."""
    import numpy as np

    from uuv_msgs_py import convert
    from uuv_sim.model import output_map, rest_state

    def rotate(q, v):  # v' = q v q*
        w, u = q.w, np.array([q.x, q.y, q.z])
        return v + 2.0 * np.cross(u, np.cross(u, v) + w * v)

    x = rest_state((1.5, 4.0, 0.5))
    x[0], x[4] = 0.3, 0.1  # swung
    theta, r, X = x[0], x[1], x[3]
    usv, uuv = convert.vehicle_transforms(theta, r, X, 0.2, 3.0).transforms
    pivot = np.array([usv.transform.translation.x, 0.0, usv.transform.translation.z])
    at = pivot + np.array([uuv.transform.translation.x, uuv.transform.translation.y, uuv.transform.translation.z])
    x_uuv, depth, _ = output_map(x)
    assert at == pytest.approx([x_uuv, 0.0, -(depth - 0.2)])  # the heave lifts the vehicle with the pivot
    up_the_tether = rotate(uuv.transform.rotation, np.array([0.0, 0.0, 1.0]))
    assert up_the_tether == pytest.approx((pivot - at) / r)  # its z axis points to the pivot
    section = convert.section_transform().transforms[0].transform.rotation
    for point in ((1.0, 2.0, 0.0), (-3.0, 0.5, 0.25)):
        assert rotate(section, np.array(point)) == pytest.approx(convert.section_to_world(point))
