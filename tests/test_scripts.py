"""Every script refuses a bad argument or a bad bag in one line, before any work, never with a traceback."""
import os
import subprocess
import sys
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path
from process_support import budget_s

ROOT = Path(__file__).resolve().parents[1]


def _run(args):
    return subprocess.run([sys.executable, *args], capture_output=True, text=True, timeout=budget_s(120))


def _bad_bags(tmp: Path) -> dict[str, Path]:
    (tmp / "empty-folder").mkdir()
    (tmp / "zero.mcap").write_bytes(b"")
    (tmp / "garbage.mcap").write_bytes(b"\x89MCAP0\r\n" + b"\x00" * 100)
    (tmp / "fifo-bag").mkdir()
    os.mkfifo(tmp / "fifo-bag" / "z.mcap")  # once hung score_bag.py for good
    return {"missing": tmp / "nowhere", "empty folder": tmp / "empty-folder", "zero bytes": tmp / "zero.mcap",
            "garbage": tmp / "garbage.mcap", "a FIFO named z.mcap": tmp / "fifo-bag"}


def test_scripts_refuse_bad_arguments_and_bad_bags_in_one_line(tmp_path):
    scripts = ROOT / "scripts"
    unwritable = tmp_path / "a-file"  # not a folder (a read-only folder would not stop root, and CI is root)
    unwritable.write_text("")
    cases = {  # (args, what the one line must say)
        "plan --samples 0": ([scripts / "plan.py", "--samples", "0"], "n_samples must be a whole number in 1..500"),
        "plan --samples 1e5": ([scripts / "plan.py", "--samples", "100000"], "n_samples must be a whole number"),
        "plan --eps 1.5": ([scripts / "plan.py", "--eps", "1.5"], "eps (relative parameter uncertainty)"),
        "plan --validate -5": ([scripts / "plan.py", "--validate", "-5"], "--validate must be"),
        "plan --alpha 0": ([scripts / "plan.py", "--alpha", "0"], "alpha (the CVaR level) must be in (0, 1]"),
        "mission --alpha with --mission": ([scripts / "mission.py", "--mission", "m.yaml", "--alpha", "0.05", "--bag",
                                            str(tmp_path / "b")], "drop --alpha"),
        "mission --alpha 2": ([scripts / "mission.py", "--alpha", "2", "--bag", str(tmp_path / "b")],
                              "alpha (the CVaR level) must be in (0, 1]"),
        "plan --plot into nowhere": ([scripts / "plan.py", "--plot", "/nonexistent/x.png"], "--plot: cannot write"),
        "plan --plot not png": ([scripts / "plan.py", "--plot", str(tmp_path / "x.txt")], "--plot must name a .png"),
        "evaluate --locations 0": ([scripts / "evaluate.py", "--locations", "0", "--out", str(tmp_path / "e")],
                                   "locations must be a whole number >= 1"),
        "evaluate --eps abc": ([scripts / "evaluate.py", "--eps", "abc", "--out", str(tmp_path / "e")],
                               "--eps must be comma-separated numbers"),
        "evaluate --workers 0": ([scripts / "evaluate.py", "--workers", "0", "--out", str(tmp_path / "e")],
                                 "--workers must be >= 1"),
        "evaluate --figure-location 9": ([scripts / "evaluate.py", "--figure-location", "9", "--out",
                                          str(tmp_path / "e")], "--figure-location must be one of"),
        "evaluate unwritable --out": ([scripts / "evaluate.py", "--out", str(unwritable / "e")],
                                      "is not a writable folder"),
        "evaluate --current x": ([scripts / "evaluate.py", "--current", "x", "--out", str(tmp_path / "e")],
                                 "--current and --waves must be comma-separated numbers"),
        "evaluate --waves -0.2": ([scripts / "evaluate.py", "--waves", "-0.2", "--out", str(tmp_path / "e")],
                                  "waves_m must be in [0, 1]"),
        "evaluate --alpha 1.5": ([scripts / "evaluate.py", "--alpha", "1.5", "--out", str(tmp_path / "e")],
                                 "alpha (the CVaR level) must be in (0, 1]"),
        "replay --rate 0": ([scripts / "replay.py", str(tmp_path), "--rate", "0"], "--rate must be a positive"),
        "replay --domain-id 300": ([scripts / "replay.py", str(tmp_path), "--domain-id", "300"],
                                   "--domain-id must be in 0..232"),
    }
    for name, bag in _bad_bags(tmp_path).items():
        cases[f"replay {name}"] = ([scripts / "replay.py", str(bag)], "bag" if name != "missing" else "no bag at")
        cases[f"score_bag {name}"] = ([scripts / "score_bag.py", str(bag)], "cannot score")
    with ThreadPoolExecutor(2) as pool:
        results = dict(zip(cases, pool.map(lambda case: _run(case[0]), cases.values())))
    for name, out in results.items():
        lines = out.stderr.strip().splitlines()
        assert out.returncode == 2, (name, out.returncode, out.stderr[-1500:])
        assert "Traceback" not in out.stderr and cases[name][1] in lines[-1], (name, out.stderr[-1500:])
    assert not (tmp_path / "e").exists() and not (tmp_path / "b").exists()  # refused before any work


def test_evaluate_runs_one_campaign_per_water_and_compares_them(tmp_path):
    """``--current 0,0.2``: two campaigns on the same plants, their folders, and water.png / water.json."""
    import json

    out = tmp_path / "w"
    done = _run([ROOT / "scripts" / "evaluate.py", "--locations", "1", "--models", "2", "--eps", "0.2",
                 "--methods", "astar-pid-cbf", "--current", "0,0.2", "--waves", "0", "--workers", "1",
                 "--no-progress", "--out", str(out)])
    assert done.returncode == 0, done.stderr[-2000:]
    waters = json.loads((out / "water.json").read_text())
    assert [(w["current_m_s"], w["waves_m"]) for w in waters] == [(0.0, 0.0), (0.2, 0.0)]
    errors = [w["rows"][0]["final_error_m_mean"] for w in waters]
    assert errors[0] != errors[1]  # the current moved the plants
    assert (out / "water.png").stat().st_size > 10_000
    assert (out / "current0-waves0" / "summary.json").exists() and (out / "current0.2-waves0" / "result.png").exists()


def test_a_real_time_run_that_fell_behind_says_so_and_one_that_kept_up_or_ran_lockstep_does_not():
    """Under CPU load a real-time run once ran at 0.42 of the wall clock and said nothing of it."""
    import importlib.util

    spec = importlib.util.spec_from_file_location("mission_script", ROOT / "scripts" / "mission.py")
    mission = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mission)
    assert "fell behind the wall clock (0.42 simulated s per wall s)" in mission.pacing_warning({"rtf": 0.42}, True)
    assert mission.pacing_warning({"rtf": 0.95}, True) == ""  # kept up
    assert mission.pacing_warning({"rtf": 0.42}, False) == ""  # lockstep: as fast as it goes, never behind
    assert mission.pacing_warning({}, True) == ""  # a bag older than the simulator's figure: nothing measured
    # processes mode: the factor the simulator reports in its status, read from the bag
    assert "(0.42 simulated s per wall s)" in mission.pacing_warning({"sim_rtf": 0.42}, True)
    assert mission.pacing_warning({"sim_rtf": float("nan")}, True) == ""
