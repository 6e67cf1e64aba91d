"""The Monte Carlo: complete, resumable, identical on Dask."""
import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from scipy import stats
from process_support import alive, budget_s, children, ctrl_c_default, wait_until

from uuv_planner.evaluation import campaign as campaign_module
from uuv_planner.evaluation.campaign import CampaignConfig, cell_file, run_campaign

ROOT = Path(__file__).resolve().parents[1]
TINY = CampaignConfig(locations=2, models=3, eps=(0.2,))
pytestmark = pytest.mark.slow  # every test here runs (or shares) the 24-cell campaign: ~20-45 s


def numbers(summary):
    """The metrics and statistics of a summary (wall-clock times differ run to run)."""
    return [{k: v for k, v in r.items() if "time_s" not in k} for r in summary["rows"]]


@pytest.fixture(scope="module")
def tiny(tmp_path_factory):
    out = tmp_path_factory.mktemp("tiny")
    return out, run_campaign(TINY, out, workers=2, progress=False, keep_paths_at=(0.2, 1))  # evaluate's figure


def _all_but(ref_out, out, missing):
    """``out`` holds the reference campaign's cells but ``missing``: what a campaign stopped there left."""
    import shutil

    for cell in TINY.cells():
        if cell not in missing:
            target = cell_file(out, TINY, *cell)
            target.parent.mkdir(parents=True, exist_ok=True)
            shutil.copy(cell_file(ref_out, TINY, *cell), target)


def test_tiny_campaign_is_complete(tiny):
    out, summary = tiny
    assert summary["complete"]
    assert summary["code"] == [campaign_module.code_identity()]  # one code made every cell
    assert {(r["method"], r["eps"]) for r in summary["rows"]} == {(m, 0.2) for m in TINY.methods}
    for m, e, loc in TINY.cells():
        cell = json.loads(cell_file(out, TINY, m, e, loc).read_text())
        assert len(cell["final_error_m"]) == len(cell["collision"]) == len(cell["energy_n2s"]) == 3
        assert all(np.isfinite(cell["final_error_m"])) and all(v > 0 for v in cell["energy_n2s"])
    rows = (out / "results.csv").read_text().strip().splitlines()
    assert len(rows) == 1 + 4 * 2 * 3
    rows = {r["method"]: r for r in summary["rows"]}
    fb = rows["ra-saa-fb"]
    # measured on these 6 plants: 0.51 m, no collision, 6.0e6 N²s; the others 0.73-1.62 m and 1.3e7-1.9e7 N²s
    assert fb["collision_mean"] == 0.0 and fb["final_error_m_mean"] < 0.6
    assert all(fb["energy_n2s_mean"] < 0.7 * r["energy_n2s_mean"] for m, r in rows.items() if m != "ra-saa-fb")
    for m, r in rows.items():
        cells = [json.loads(cell_file(out, TINY, m, 0.2, loc).read_text()) for loc in range(2)]
        assert r["final_error_m_mean"] == pytest.approx(np.mean([np.mean(c["final_error_m"]) for c in cells]))
        if m != "ra-saa-fb":
            assert 0.0 <= r["final_error_m_p"] <= 1.0


def test_a_killed_campaign_resumes_without_redoing_cells(tiny, tmp_path):
    ref_out, ref = tiny
    missing = [("ra-saa-fb", 0.2, 0), ("astar-pid-cbf", 0.2, 1), ("ra-saa", 0.2, 1)]  # the cheaper cells
    _all_but(ref_out, tmp_path, missing)
    partial = run_campaign(TINY, tmp_path, workers=1, progress=False, max_cells=1)  # "killed" after 1 more cell
    assert partial == {"complete": False}
    done = {c: cell_file(tmp_path, TINY, *c).stat().st_mtime_ns for c in TINY.cells() if cell_file(tmp_path, TINY, *c).exists()}
    assert len(done) == len(TINY.cells()) - 2
    resumed = run_campaign(TINY, tmp_path, workers=2, progress=False)
    assert all(cell_file(tmp_path, TINY, *c).stat().st_mtime_ns == t for c, t in done.items())  # not redone
    assert numbers(resumed) == numbers(ref)  # and the same numbers as one uninterrupted run


def test_dask_gives_the_same_numbers_as_the_local_pool(tiny, tmp_path):
    from dask.distributed import Client, LocalCluster

    ref_out, ref = tiny
    _all_but(ref_out, tmp_path, [("ra-saa-fb", 0.2, 1), ("mppi", 0.2, 0)])  # two methods' cells on Dask
    with LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None) as cluster:
        with Client(cluster) as client:
            summary = run_campaign(TINY, tmp_path, scheduler=client, progress=False)
    assert numbers(summary) == numbers(ref)


def test_evaluate_script_writes_tables_and_figures(tiny, tmp_path):
    out_dir, _ = tiny
    out = subprocess.run([sys.executable, str(ROOT / "scripts" / "evaluate.py"), "--locations", "2", "--models", "3",
                          "--eps", "0.2", "--out", str(out_dir), "--no-progress"],
                         check=True, capture_output=True, text=True, timeout=budget_s(600))
    assert "RA-SAA+FB" in out.stdout
    for name in ("summary.csv", "summary.json", "results.csv", "result.png", "trajectories.png"):
        assert (out_dir / name).stat().st_size > 100
    # the figure's paths are the ones the campaign's cell kept, the plants it flew: flown again, the same
    from uuv_planner.evaluation.campaign import cell_with_paths, run_cell

    kept = cell_with_paths(TINY, out_dir, "astar-pid-cbf", 0.2, 1)
    assert np.asarray(kept["paths_y"]).shape == (3, 241, 3)  # 3 plants, 12 s at 0.05 s, y = (x, d, X)
    assert run_cell("astar-pid-cbf", 0.2, 1, 3, keep_paths=True)["paths_y"] == kept["paths_y"]


@pytest.mark.parametrize("how", ["kill -9", "Ctrl-C"])
def test_no_campaign_worker_outlives_evaluate(tmp_path, how):
    """``evaluate.py --workers 2`` killed with ``kill -9`` must not leave its workers running."""
    import signal
    import time

    proc = subprocess.Popen([sys.executable, str(ROOT / "scripts" / "evaluate.py"), "--locations", "6", "--models", "20",
                             "--methods", "mppi", "--workers", "2", "--out", str(tmp_path), "--no-progress"],
                            stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True, preexec_fn=ctrl_c_default)
    wait_until(lambda: len(children(proc.pid)) >= 2 or proc.poll() is not None, "evaluate.py's workers", 120.0)
    workers = children(proc.pid)
    assert proc.poll() is None and len(workers) >= 2, "evaluate.py started no workers"
    time.sleep(1.0)  # the workers are inside their first cells (7-8 s each)
    cells = tmp_path / "cells"
    before = sorted(cells.rglob("*.json")) if cells.exists() else []
    proc.send_signal(signal.SIGKILL if how == "kill -9" else signal.SIGINT)
    proc.wait(timeout=budget_s(60))  # not communicate(): the workers hold the stderr pipe open as long as they live
    wait_until(lambda: not any(alive(w) for w in workers), "the workers' end after evaluate.py's", 3.0)
    # they died with it, not after their cells: a worker that lived on would have finished its cell
    after = sorted(cells.rglob("*.json")) if cells.exists() else []
    assert after == before or how == "Ctrl-C", f"a worker finished a cell after evaluate.py died: {after}"
    err = proc.stderr.read()
    if how == "Ctrl-C":
        assert proc.returncode == 130 and "the finished cells are kept" in err and "Traceback" not in err, err


def test_the_online_report_puts_each_locations_realized_rate_beside_its_certified_bounds(tmp_path):
    """tools/online_report.py on two locations' cells: the means over locations, the certified share
    over all plans, and per location the realized rate next to the mean and largest bound."""
    import importlib.util
    import json

    spec = importlib.util.spec_from_file_location("online_report", Path(__file__).resolve().parents[1]
                                                  / "tools" / "online_report.py")
    report = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(report)
    run = tmp_path / "cells" / "run"
    for method, loc, hits, cert in (("ra-saa-fb", 0, 2, None), ("ra-saa-fb", 1, 0, None),
                                    ("ra-saa-fb-certified", 0, 1, (10, 9, 0.01, 0.05)),
                                    ("ra-saa-fb-certified", 1, 0, (30, 30, 0.002, 0.002))):
        cell = {"method": method, "eps": 0.2, "location": loc, "models": 10, "collision": [1.0] * hits + [0.0] * (10 - hits),
                "final_error_m": [0.3] * 10, "energy_ns": [100.0 + loc + (cert is not None)] * 10,
                "cell_time_s": 2.0}
        if cert:
            cell["certification"] = {"replans": cert[0], "certified": cert[1], "bound_mean": cert[2],
                                     "bound_max": cert[3], "margin_mean_m": 0.01}
        path = run / method / "eps0.2" / f"loc{loc:04d}.json"
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(json.dumps(cell))
    assert report.main([str(tmp_path), "--out", str(tmp_path / "out")]) == 0
    rows = {r["method"]: r for r in json.loads((tmp_path / "out" / "online.json").read_text())}
    assert rows["ra-saa-fb"]["collision_rate"] == pytest.approx(0.1) and rows["ra-saa-fb"]["plants"] == 20
    certified = rows["ra-saa-fb-certified"]
    assert certified["collision_rate"] == pytest.approx(0.05) and certified["replans_certified_share"] == 39 / 40
    assert certified["per_location"]["0"] == {"realized": 0.1, "bound_mean": 0.01, "bound_max": 0.05}
    assert certified["bound_max"] == 0.05 and (tmp_path / "out" / "online.png").stat().st_size > 10_000
    paired = json.loads((tmp_path / "out" / "online_paired.json").read_text())
    assert len(paired) == 1 and paired[0]["method"] == "ra-saa-fb-certified"  # offline is the reference
    row = paired[0]
    assert (row["collided"], row["offline_collided"], row["plants"]) == (1, 2, 20) and row["collided_at"] == {"0": 1}
    assert row["collision_rate_upper"] == pytest.approx(stats.beta.ppf(0.95, 2, 19)) and not row["within_limit"]
    assert row["collision_rate_interval"] == pytest.approx([stats.beta.ppf(0.025, 1, 20), stats.beta.ppf(0.975, 2, 19)])
    # clustered by location: a resample is both locations' 1 of 20, or one of them twice (2 or 0 of 20),
    # so its 95 % quantile is 2 of 20
    assert row["collision_rate_upper_clustered"] == pytest.approx(0.1) and not row["rate_within_limit"]
    assert row["energy_ns"]["difference"]["mean"] == pytest.approx(1.0)  # certified flies 1 N s more everywhere
    # the family of the table's two tests: energy (p 0, a constant difference) and final error (p 1, none)
    assert (row["energy_ns"]["p_holm"], row["final_error_m"]["p_holm"]) == (0.0, 1.0)
    assert row["final_error_m"]["wilcoxon_p"] == 1.0 and 0.0 < row["energy_ns"]["wilcoxon_p"] <= 1.0
    assert "| 0.2 | ra-saa-fb-certified | 2 | 1 of 20 (2) | 5.00 % [0.13, 24.87] | 21.61 / 10.00 % | **no** |" \
        in (tmp_path / "out" / "online.md").read_text()


def test_a_summary_of_cells_from_two_code_versions_says_so(tiny, tmp_path, caplog):
    """A resumed run reuses any cell whose settings match: the summary lists the code of its cells."""
    import logging

    ref_out, _ = tiny
    _all_but(ref_out, tmp_path, missing=())
    older = cell_file(tmp_path, TINY, "mppi", 0.2, 1)
    cell = json.loads(older.read_text())
    del cell["code"]  # a cell from before cells recorded their code
    older.write_text(json.dumps(cell))
    with caplog.at_level(logging.WARNING):
        summary = campaign_module.aggregate(TINY, tmp_path)
    assert summary["code"] == sorted([campaign_module.code_identity(), "unrecorded"])
    assert "come from 2 code versions" in caplog.text
    assert json.loads((tmp_path / "summary.json").read_text())["code"] == summary["code"]
    assert campaign_module.code_identity().startswith("sha256:") and len(campaign_module.code_identity()) == 19


def _tool(name: str):
    import importlib.util

    spec = importlib.util.spec_from_file_location(name, Path(__file__).resolve().parents[1] / "tools" / f"{name}.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_the_papers_claims_are_read_paired_by_location_with_holm_and_a_verdict_each(tmp_path):
    """tools/claims.py on made-up per-plant results whose verdicts are known: a claimed difference that
    holds, one that goes the other way, a denied difference that holds, and the claims file itself."""
    import csv
    import gzip

    claims = _tool("claims")
    rng = np.random.default_rng(0)
    rows = []
    for loc in range(30):
        base = rng.uniform(0.2, 2.0)  # locations differ far more than methods: what pairing removes
        for eps in (0.01, 0.5):
            values = {"ra-saa-fb": base, "astar-pid-cbf": base + 0.05 + 0.01 * rng.standard_normal(),
                      "mppi": base - 0.05 + 0.01 * rng.standard_normal(),
                      "ra-saa": base + (0.5 if eps == 0.5 else 0.0) + 0.01 * rng.standard_normal()}
            for method, v in values.items():
                for model in range(2):
                    rows.append([method, eps, loc, model, v, 0.0, v, v, 1.0])
    path = tmp_path / "results.csv.gz"
    with gzip.open(path, "wt", newline="") as fh:
        writer = csv.writer(fh)
        writer.writerow(["method", "eps", "location", "model", "final_error_m", "collision", "energy_ns", "energy_n2s",
                         "min_clearance_m"])  # no plan columns: a file written before they existed
        writer.writerows(rows)
    means = claims.location_means(path)
    assert means[("ra-saa", 0.5, "final_error_m")].shape == (30,)

    def claim(kind, **check):
        return {"id": kind, "sentence": kind, "check": {"kind": kind, "metric": "final_error_m", **check}}

    made = claims.verdicts([claim("lower", method=["ra-saa-fb"], than=["astar-pid-cbf"], eps="all"),
                            claim("lower", method=["ra-saa-fb"], than=["mppi"], eps=[0.5]),
                            claim("grows", method=["ra-saa"]), claim("flat", method=["ra-saa"]),
                            claim("similar", method=["ra-saa"], than=["ra-saa-fb"], eps=[0.01])], means)
    # fb below A* (by 0.05 m) holds; below MPPI (which is 0.05 m lower) does not; RA-SAA grows by 0.5 m,
    # so "flat" fails; at 0.01 it differs from fb by zero-mean noise only: similar
    assert [r["verdict"] for r in made] == ["reproduced", "not reproduced", "reproduced", "not reproduced",
                                           "reproduced"]
    assert sum(len(r["tests"]) for r in made) == 6 and all(t["p_holm"] >= t["p"] for r in made for t in r["tests"])
    assert made[0]["tests"][0]["mean"] == pytest.approx(-0.05, abs=0.01)  # paired: the locations' spread is gone
    table = claims.markdown({"project": made, "authors": made})
    assert table.count("\n| ") == 5 and "**reproduced**" in table  # a row per claim
    assert table.splitlines()[0].count("| authors |") == 1  # a verdict column per setup
    # the committed claims: one entry per claim of the paper's results, each checkable
    committed = claims.load_claims()
    assert len(committed) == 9 and all(c["check"]["kind"] in claims.KINDS for c in committed)
    with pytest.raises(ValueError, match=r"claims.yaml: claim 'x' \(lower\) needs `than`"):
        bad = tmp_path / "claims.yaml"
        bad.write_text("claims:\n  - {id: x, sentence: s, check: {kind: lower, metric: collision}}\n")
        claims.load_claims(bad)


def test_a_stored_cell_recomputed_by_the_same_code_is_identical_and_a_changed_one_is_named(tiny, tmp_path):
    """What carries a long run across code changes: ``recompute_cell`` compares every field but the
    machine's, exactly."""
    import shutil

    from uuv_planner.evaluation.campaign import recompute_cell

    ref_out, _ = tiny
    cell = ("ra-saa-fb", 0.2, 0)
    stored, fresh, differ = recompute_cell(TINY, ref_out, *cell)
    assert differ == [] and fresh["final_error_m"] == stored["final_error_m"]
    target = cell_file(tmp_path, TINY, *cell)
    target.parent.mkdir(parents=True)
    shutil.copy(cell_file(ref_out, TINY, *cell), target)
    tampered = json.loads(target.read_text())
    tampered["energy_ns"][1] = float(np.nextafter(tampered["energy_ns"][1], np.inf))  # one bit of one plant
    tampered["cell_time_s"] += 100.0  # the machine's: not compared
    tampered["code"] = "sha256:000000000000"  # other code: what is being checked, not a difference
    target.write_text(json.dumps(tampered))
    assert recompute_cell(TINY, tmp_path, *cell)[2] == ["energy_ns"]


def test_per_plant_results_round_trip_and_recompute_paired_tables(tmp_path):
    """results.csv as the campaign writes it reads back to the same numbers; the paired comparison is
    the paired t of the locations' means, Holm over the family; the rate intervals hold the rate."""
    from scipy import stats as sps

    from uuv_planner.evaluation.results import (
        collision_intervals, gzip_copy, paired_comparison, read_results, write_results)

    rng = np.random.default_rng(3)
    cells = {}
    for e in (0.1, 0.5):
        for loc in range(8):
            for m, shift in (("ra-saa-fb", 0.0), ("mppi", 0.2)):
                err = rng.uniform(0.2, 1.0, 4) + shift
                cells[(m, e, loc)] = {"models": 4, "final_error_m": list(err),
                                      "collision": list((rng.uniform(size=4) < 0.3).astype(float)),
                                      "energy_ns": list(err * 100), "energy_n2s": list(err * 1e5),
                                      "min_clearance_m": list(-err), **({"plan_status": "feasible" if loc else
                                                                         "infeasible", "plan_retry": ""}
                                                                        if m == "ra-saa-fb" else {})}
    write_results(tmp_path / "results.csv", cells)
    gzip_copy(tmp_path / "results.csv", tmp_path / "a.csv.gz")
    gzip_copy(tmp_path / "results.csv", tmp_path / "b.csv.gz")
    assert (tmp_path / "a.csv.gz").read_bytes() == (tmp_path / "b.csv.gz").read_bytes()  # reproducible bytes
    results = read_results(tmp_path / "a.csv.gz")
    assert results.methods == ("ra-saa-fb", "mppi") and results.eps == (0.1, 0.5) and results.locations == 8
    assert np.array_equal(results.values[("mppi", 0.5, "final_error_m")][3], cells[("mppi", 0.5, 3)]["final_error_m"])
    assert results.infeasible_rate("ra-saa-fb", 0.1) == 1 / 8 and results.infeasible_rate("mppi", 0.1) is None
    tests = paired_comparison(results)
    assert len(tests) == 2 * 4 and all(t["method"] == "mppi" for t in tests)
    means = results.location_means()
    first = tests[0]
    assert first["p"] == pytest.approx(sps.ttest_rel(means[("mppi", 0.1, "final_error_m")],
                                                     means[("ra-saa-fb", 0.1, "final_error_m")]).pvalue)
    assert first["low"] < first["mean"] < first["high"] and first["mean"] == pytest.approx(0.2, abs=0.15)
    assert all(t["p_holm"] >= t["p"] and t["p_wilcoxon_holm"] >= t["p_wilcoxon"] for t in tests)
    for row in collision_intervals(results, np.random.default_rng(0), resamples=500):
        assert row["exact"][0] <= row["rate"] <= row["exact"][1] and row["plants"] == 32
        assert row["clustered"][0] <= row["rate"] <= row["clustered"][1]
    broken = tmp_path / "broken.csv"
    broken.write_text((tmp_path / "results.csv").read_text().replace(",0.1,3,2,", ",0.1,3,9,", 1))
    with pytest.raises(ValueError, match="broken.csv: .* is not 8 locations x 10 plants"):
        read_results(broken)
    with pytest.raises(ValueError, match="bad.csv: no column collision, energy_n2s, energy_ns, min_clearance_m"):
        (tmp_path / "bad.csv").write_text("method,eps,location,model,final_error_m\n")
        read_results(tmp_path / "bad.csv")
