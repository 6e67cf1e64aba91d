"""A ROS user's workspace: colcon build, then every node where ``ros2 run`` looks, and the launcher on the install."""
import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest
from process_support import budget_s

ROOT = Path(__file__).resolve().parents[1]
PACKAGES = ("uuv_interfaces", "uuv_msgs_py", "uuv_sim", "uuv_feedback", "uuv_planner", "uuv_bringup")
NODES = (("uuv_sim", "uuv_sim_node"), ("uuv_feedback", "uuv_feedback_node"), ("uuv_planner", "uuv_planner_node"),
         ("uuv_planner", "uuv_method_node"), ("uuv_bringup", "uuv_mission_node"), ("uuv_msgs_py", "uuv_recorder"),
         ("uuv_msgs_py", "uuv_player"))


@pytest.fixture(scope="module")
def install(tmp_path_factory):
    work = tmp_path_factory.mktemp("ws")
    shutil.copytree(ROOT / "ros_ws" / "src", work / "src", ignore=shutil.ignore_patterns("*.egg-info", "__pycache__"))
    colcon = shutil.which("colcon", path=str(Path(sys.executable).parent))
    assert colcon, "colcon is pinned in requirements.txt and should be in the venv"
    # the ROS underlay is the venv's wheels: CMake finds ament_cmake and rosidl there (tools/ros_wheels.py)
    underlay = {**os.environ, "CMAKE_PREFIX_PATH": sys.prefix, "AMENT_PREFIX_PATH": sys.prefix}
    out = subprocess.run([colcon, "--log-base", str(work / "log"), "build", "--event-handlers", "console_direct-",
                          "--base-paths", str(work / "src"),
                          "--build-base", str(work / "build"), "--install-base", str(work / "install"),
                          "--cmake-args", f"-DPython3_EXECUTABLE={sys.executable}", "-DBUILD_TESTING=OFF"],
                         cwd=work, env=underlay, capture_output=True, text=True, timeout=budget_s(600))
    assert out.returncode == 0, out.stdout[-3000:] + out.stderr[-3000:]
    assert sorted(line.split()[2] for line in out.stdout.splitlines() if line.startswith("Finished <<<")) == sorted(
        PACKAGES), out.stdout[-2000:]
    return work / "install"


def _env(install: Path) -> dict:
    """What sourcing the install's setup script sets for these packages: the ament index and the Python path."""
    site = [str(p) for p in sorted(install.glob("*/lib/python3*/site-packages"))]
    libs = [str(install / "uuv_interfaces" / "lib")]
    return {**os.environ, "AMENT_PREFIX_PATH": os.pathsep.join(str(install / p) for p in PACKAGES),
            "PYTHONPATH": os.pathsep.join(site + [os.environ.get("PYTHONPATH", "")]),
            "LD_LIBRARY_PATH": os.pathsep.join(libs + [os.environ.get("LD_LIBRARY_PATH", "")])}


@pytest.mark.slow
def test_colcon_builds_the_workspace_and_every_node_is_where_ros2_run_looks(install):
    for package in PACKAGES:
        assert (install / package / "share" / "ament_index" / "resource_index" / "packages" / package).is_file()
    types = (install / "uuv_interfaces" / "share" / "ament_index" / "resource_index" / "rosidl_interfaces" /
             "uuv_interfaces").read_text().split()
    assert "msg/PlannerTick.msg" in types
    typed = subprocess.run([sys.executable, "-c", "import uuv_interfaces.msg as m; print(m.__file__)"], env=_env(install),
                           capture_output=True, text=True, timeout=budget_s(60), check=True)
    assert typed.stdout.strip().startswith(str(install / "uuv_interfaces"))  # the workspace's, not the venv's
    for package, exe in NODES:
        path = install / package / "lib" / package / exe
        assert path.is_file() and os.access(path, os.X_OK), path
    share = install / "uuv_bringup" / "share" / "uuv_bringup"
    assert (share / "config" / "mission.yaml").is_file() and (share / "launch" / "mission.launch.py").is_file()
    assert (share / "missions" / "harbour_two_obstacles.yaml").is_file()
    # the installed code finds its executables through the ament index, and they run
    env = _env(install)
    found = subprocess.run([sys.executable, "-c", "import json; from uuv_msgs_py.runner import executable; "
                            f"print(json.dumps([str(executable(p, e)) for p, e in {list(NODES)!r}]))"],
                           env=env, capture_output=True, text=True, timeout=budget_s(60), check=True)
    assert json.loads(found.stdout) == [str(install / p / "lib" / p / e) for p, e in NODES]
    out = subprocess.run([str(install / "uuv_sim" / "lib" / "uuv_sim" / "uuv_sim_node"), "--help"], env=env,
                         capture_output=True, text=True, timeout=budget_s(60))
    assert out.returncode == 0 and "physics_rate_hz" in out.stdout


@pytest.mark.slow
def test_the_launcher_runs_a_mission_from_the_colcon_install(install, tmp_path):
    import domain_coordinator

    env = _env(install)
    with domain_coordinator.domain_id() as domain:
        out = subprocess.run([sys.executable, str(ROOT / "scripts" / "mission.py"), "--seed", "5", "--processes",
                              "--bag", str(tmp_path / "bag"), "--domain-id", str(domain), "--json"],
                             env=env, capture_output=True, text=True, timeout=budget_s(300))
    assert out.returncode == 0, out.stderr[-3000:]
    summary = json.loads(out.stdout.strip().splitlines()[-1])
    assert summary["replans_feasible"] == summary["replans"] >= 3 and not summary["metrics"]["collision"]
    assert summary["launched_from"] == str(install / "uuv_sim" / "lib" / "uuv_sim" / "uuv_sim_node")
