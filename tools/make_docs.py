#!/usr/bin/env python3
"""Write every table of figures in README.md and docs/ from the committed data.

    .venv/bin/python tools/make_docs.py            # rewrite the generated blocks in place
    .venv/bin/python tools/make_docs.py --check    # exit 1 naming every page that is not up to date
    .venv/bin/python tools/make_docs.py --reliability-record /tmp/uuv_reliability.json

A page holds hand-written prose and generated blocks::

    <!-- generated:NAME -->
    ...written by GENERATORS[NAME]...
    <!-- /generated:NAME -->

Each generator reads committed files only (campaign summaries, ``docs/bench/bench.json``,
``docs/data/*.json``) and names under its table where the figures come from: the command, the
commit and the machine. A full test run writes a reliability record to a temporary file;
``--reliability-record`` takes it into ``docs/data/reliability.json`` with the commit and date.
"""
from __future__ import annotations

import argparse
import datetime
import json
import re
import subprocess
import sys
from pathlib import Path
from typing import Callable

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "tools"))
sys.path.insert(0, str(ROOT / "tests"))

PAGES = ("README.md", *sorted(str(p.relative_to(ROOT)) for p in (ROOT / "docs").glob("*.md")))
BLOCK = re.compile(r"(<!-- generated:(?P<name>[a-z0-9_]+) -->\n)(?P<body>.*?)(<!-- /generated:(?P=name) -->)", re.S)
GENERATORS: dict[str, Callable[[], str]] = {}


def generator(name: str):
    def register(fn):
        GENERATORS[name] = fn
        return fn

    return register


def load(path: str):
    return json.loads((ROOT / path).read_text())


def provenance(path: str) -> str:
    """One line: where the file's figures come from (``docs/data/provenance.json``)."""
    record = load("docs/data/provenance.json")
    entry = record["files"][path]
    return (f"*Source: `{path}`, committed at `{entry['commit']}` ({entry['date']}) on {record['machine']}; "
            f"written by `{entry['command']}`.*")


def at_commit(meta: dict) -> str:
    """Where a measuring tool's figures were taken: "commit `c` (with local changes), date" (``_meta``)."""
    return f"commit `{meta['commit']}`{' (with local changes)' if meta.get('dirty') else ''}, {meta['date']}"


def measured_at(meta: dict) -> str:
    """:func:`at_commit` and the machine: "commit `c`, date, on CPU (n cores)"."""
    return f"{at_commit(meta)}, on {meta['cpu_model']} ({meta['cpus']} cores)"


def table(columns, rows) -> str:
    lines = ["| " + " | ".join(columns) + " |", "|" + "---|" * len(columns)]
    lines += ["| " + " | ".join(str(c) for c in row) + " |" for row in rows]
    return "\n".join(lines)


def percent(x: float, digits: int = 1) -> str:
    return f"{100 * x:.{digits}f} %"


# -- campaign tables ---------------------------------------------------------------------------------------------
def campaign_rows(summary: dict, eps=None):
    from uuv_planner.methods import label

    methods = summary["config"]["methods"]
    rows = [r for r in summary["rows"] if eps is None or r["eps"] == eps]
    return sorted(rows, key=lambda r: (r["eps"], methods.index(r["method"]))), label


def mean_std(row: dict, key: str, fmt: str, survivors: set | None = None) -> str:
    """``mean ± std``, ``*`` when the row's test against RA-SAA+FB was significant, and ``†`` when it
    still is after Holm's adjustment (``survivors``: :func:`holm_survivors`)."""
    star = "*" if row.get(f"{key}_significant") else ""
    dagger = "†" if survivors is not None and (row["method"], row["eps"], key) in survivors else ""
    return f"{fmt.format(row[key + '_mean'])} ± {fmt.format(row[key + '_std'])}{star}{dagger}"


def holm_survivors(rows: list, level: float = 0.05) -> tuple[set, int, int]:
    """The tests of a table's rows (every ``<metric>_p``) that stay below ``level`` after Holm's adjustment
    over all of them: ``(survivors as (method, eps, metric), significant before, tests)``."""
    from uuv_planner.evaluation.stats import holm

    tests = [((r["method"], r["eps"], k[:-2]), r[k]) for r in rows for k in sorted(r) if k.endswith("_p")]
    adjusted = holm([p for _, p in tests])
    survivors = {name for (name, _), q in zip(tests, adjusted) if q < level}
    return survivors, sum(p < level for _, p in tests), int(np.sum(~np.isnan([p for _, p in tests])))


def holm_caption(survivors: set, significant: int, tests: int) -> str:
    return (f"† = still significant after Holm's adjustment over the table's {tests} tests: {len(survivors)} of "
            f"the {significant} raw flags survive")


def infeasible(row: dict) -> str:
    rate = row.get("infeasible_rate")
    return "—" if rate is None else f"{rate:.2f} ({row.get('preplan_retries', 0)} retried)"


# -- the paper-scale campaign of each profile, recomputed from its per-plant results --------------------------
PROFILE_CAMPAIGNS = {"project": "docs/campaign_authors", "authors": "docs/campaign_authors_profile"}


def profile_results(profile: str):
    """``(Results, summary rows, label)`` of a profile's committed campaign, every figure recomputed from
    its ``results.csv.gz`` (the summary's own rows are not read)."""
    from uuv_planner.evaluation.results import METRICS, read_results
    from uuv_planner.evaluation.stats import summary_rows
    from uuv_planner.methods import label

    results = read_results(ROOT / PROFILE_CAMPAIGNS[profile] / "results.csv.gz")
    rows = summary_rows(results.location_means(), results.methods, results.eps, METRICS)
    for row in rows:
        row["infeasible_rate"] = results.infeasible_rate(row["method"], row["eps"])
        row["preplan_retries"] = results.retries(row["method"], row["eps"])
    return results, rows, (lambda m: label(m, profile))


def profile_table(profile: str) -> str:
    """A profile's four-method table in the paper's form: mean ± std over locations, the unpaired
    one-sided t flags (*) and those that survive Holm (†)."""
    results, rows, label = profile_results(profile)
    survivors, significant, tests = holm_survivors(rows)
    body = table(("method", "ε", "final error [m]", "collision rate", "energy ∫\\|f\\| dt [N s]",
                  "energy ∫\\|f\\|² dt [N² s]", "infeasible solves"),
                 [(label(r["method"]), f"{r['eps']:g}", mean_std(r, "final_error_m", "{:.3f}", survivors),
                   mean_std(r, "collision", "{:.3f}", survivors), mean_std(r, "energy_ns", "{:.4g}", survivors),
                   mean_std(r, "energy_n2s", "{:.3g}", survivors), infeasible(r)) for r in rows])
    path = f"{PROFILE_CAMPAIGNS[profile]}/results.csv.gz"
    return (body + f"\n\nMean ± std over the {results.locations} locations of the per-location mean over "
            f"{results.plants} plants; \\* = RA-SAA+FB significantly lower "
            "(one-sided Student t-test at 5 %, unpaired, as the authors' `ttest2`); "
            + holm_caption(survivors, significant, tests) + "; the infeasible share is over locations, of the one "
            "solve per cell. Recomputed from the per-plant results.\n\n" + provenance(path))


@generator("campaign_authors")
def campaign_authors() -> str:
    return profile_table("project")


@generator("campaign_authors_profile")
def campaign_authors_profile() -> str:
    return profile_table("authors")


def _difference(t: dict, metric: str) -> str:
    """``+12 [+5, +19] mm, p 3e-4 → 0.01``: a paired test's mean, interval, raw and Holm p."""
    from claims import DIFFERENCE_UNITS

    scale, unit = DIFFERENCE_UNITS[metric]
    mark = ("†" if t["p_holm"] < 0.05 else "") + ("w" if t["p_wilcoxon_holm"] < 0.05 else "")
    return (f"{scale * t['mean']:+.3g} [{scale * t['low']:+.3g}, {scale * t['high']:+.3g}] {unit}, "
            f"p {t['p']:.2g} → {t['p_holm']:.2g}{mark}")


@generator("campaign_paired")
def campaign_paired() -> str:
    """Each method against RA-SAA+FB on the same plants, paired by location, under each profile."""
    from uuv_planner.evaluation.results import METRICS, paired_comparison

    blocks = []
    for profile, folder in PROFILE_CAMPAIGNS.items():
        results, _rows, label = profile_results(profile)
        tests = paired_comparison(results)
        by = {(t["method"], t["eps"], t["metric"]): t for t in tests}
        lines = []
        for e in results.eps:
            for m in results.methods:
                if m == "ra-saa-fb":
                    continue
                lines.append((label(m), f"{e:g}", *(_difference(by[(m, e, metric)], metric) for metric in METRICS)))
        survivors = sum(t["p_holm"] < 0.05 for t in tests)
        agree = sum((t["p_holm"] < 0.05) == (t["p_wilcoxon_holm"] < 0.05) for t in tests)
        blocks.append(f"**{profile} profile.**\n\n" + table(
            ("method − RA-SAA+FB", "ε", "final error", "collision rate", "energy ∫\\|f\\| dt",
             "energy ∫\\|f\\|² dt"),
            lines) + f"\n\nMean difference over the {results.locations} locations' means, its 95 % t interval, the "
            f"paired t's p → Holm-adjusted over the table's {len(tests)} tests; † = significant after Holm "
            f"({survivors} of {len(tests)}); w = the Wilcoxon signed-rank test, Holm-adjusted, is significant too; "
            f"the two agree on {agree} of {len(tests)}.\n\n" + provenance(f"{folder}/results.csv.gz"))
    return "\n\n".join(blocks)


@generator("campaign_rates")
def campaign_rates() -> str:
    """Every collision rate of both profiles with its exact and its location-clustered 95 % interval."""
    from uuv_planner.evaluation.results import collision_intervals

    blocks = []
    for profile, folder in PROFILE_CAMPAIGNS.items():
        results, _rows, label = profile_results(profile)
        rows = collision_intervals(results, np.random.default_rng(0))
        methods = list(results.methods)
        by = {(r["method"], r["eps"]): r for r in rows}
        def rate(r):
            return (f"{100 * r['rate']:.2f} [{100 * r['exact'][0]:.2f}, {100 * r['exact'][1]:.2f}] / "
                    f"[{100 * r['clustered'][0]:.2f}, {100 * r['clustered'][1]:.2f}]")

        lines = [(f"{e:g}", *(rate(by[(m, e)]) for m in methods)) for e in results.eps]
        blocks.append(f"**{profile} profile.**\n\n" + table(("ε", *(label(m) for m in methods)), lines)
                      + f"\n\nCollided plants of {rows[0]['plants']} at each ε, in %: the rate [two-sided 95 % "
                      "Clopper–Pearson interval] / [95 % bootstrap interval over locations, 10 000 resamples, "
                      "seed 0].\n\n"
                      + provenance(f"{folder}/results.csv.gz"))
    return "\n\n".join(blocks)


@generator("claims")
def claims_table() -> str:
    """Every claim of the paper's §4.3 with its verdict under each profile (tools/claims.py)."""
    import claims

    listed = claims.load_claims()
    setups = {profile: claims.verdicts(listed, profile_results(profile)[0].location_means())
              for profile in PROFILE_CAMPAIGNS}
    # the project's setup with the authors' MPPI in place of the tuned one (their MPPI is the authors' profile's)
    project = profile_results("project")[0].location_means()
    swapped = {(m, e, k): v for (m, e, k), v in project.items() if m not in ("mppi", "mppi-authors")}
    swapped.update({("mppi", e, k): v for (m, e, k), v in project.items() if m == "mppi-authors"})
    setups = {"project": setups["project"], "project, authors' MPPI": claims.verdicts(listed, swapped),
              "authors": setups["authors"]}
    return (claims.markdown(setups) + "\n\n"
            + "\n".join(provenance(f"{folder}/results.csv.gz") for folder in PROFILE_CAMPAIGNS.values()))


@generator("headline")
def headline() -> str:
    """The README's table: the four methods at ε 0.2, and the certified online method at every ε."""
    four, paired = f"{PROFILE_CAMPAIGNS['project']}/results.csv.gz", "docs/paper_online/online_paired.json"
    _results, rows, label = profile_results("project")
    _results, theirs, _their_label = profile_results("authors")
    theirs = {r["method"]: r for r in theirs if r["eps"] == 0.2}
    # the authors' profile runs their MPPI under the name mppi; the tuned one has no counterpart there
    counterpart = {"mppi": None, "mppi-authors": "mppi"}

    def authors_setup(m):
        other = theirs.get(counterpart.get(m, m))
        return (("—",) * 3 if other is None else
                (f"{other['final_error_m_mean']:.3f}", percent(other["collision_mean"]), f"{other['energy_ns_mean']:.0f}"))

    body = table(("method (ε 0.2)", "final error [m]", "collision rate", "energy ∫\\|f\\| dt [N s]",
                  "authors' setup: final error [m]", "collision rate", "energy [N s]"),
                 [(label(r["method"]), f"{r['final_error_m_mean']:.3f}", percent(r["collision_mean"]),
                   f"{r['energy_ns_mean']:.0f}", *authors_setup(r["method"])) for r in rows if r["eps"] == 0.2])
    certified = [r for r in load(paired) if r["method"] == "ra-saa-fb-certified"]
    worst = max(certified, key=lambda r: r["collision_rate_upper"])
    clustered = max(certified, key=lambda r: r.get("collision_rate_upper_clustered", 0.0))
    within = ", ".join(f"{r['eps']:g}" for r in certified if r.get("within_limit")) or "none"
    within_count = sum(bool(r.get("within_limit")) for r in certified)
    return (body + f"\n\nWith every plan certified online (`ra-saa-fb-certified`), "
            f"{min(r['collided'] for r in certified)}–{max(r['collided'] for r in certified)} of "
            f"{certified[0]['plants']} plants collided at each ε of the grid, against "
            f"{min(r['offline_collided'] for r in certified)}–{max(r['offline_collided'] for r in certified)} offline "
            f"on the same plants; the largest one-sided 95 % bound is {percent(worst['collision_rate_upper'], 2)} "
            f"(ε {worst['eps']:g}), {percent(clustered['collision_rate_upper_clustered'], 2)} clustered by location "
            f"(ε {clustered['eps']:g}). Both bounds are within 1 % at {within_count} of the {len(certified)} ε "
            f"({within}).\n\n"
            + provenance(four) + "\n" + provenance(f"{PROFILE_CAMPAIGNS['authors']}/results.csv.gz") + "\n"
            + provenance(paired))


@generator("mppi_authors")
def mppi_authors() -> str:
    """The two MPPIs of the project profile's campaign at every ε, paired with each other by location."""
    from uuv_planner.evaluation.stats import holm, paired_difference

    results, rows, label = profile_results("project")
    by = {(r["method"], r["eps"]): r for r in rows}
    means = results.location_means()
    tests = [paired_difference(means[("mppi-authors", e, k)], means[("mppi", e, k)])
             for e in results.eps for k in ("final_error_m", "collision")]
    adjusted = iter(holm([t["p"] for t in tests]))
    lines = []
    for e in results.eps:
        cells = [f"{e:g}"]
        for m in ("mppi", "mppi-authors"):
            r = by[(m, e)]
            cells += [f"{r['final_error_m_mean']:.2f}", percent(r["collision_mean"]), f"{r['energy_ns_mean']:.0f}"]
        cells += [f"{next(adjusted):.1g}", f"{next(adjusted):.1g}"]
        lines.append(cells)
    tuned, theirs = label("mppi"), label("mppi-authors")
    return (table(("ε", f"{tuned}: final error [m]", "collision rate", "energy [N s]", f"{theirs}: final error [m]",
                   "collision rate", "energy [N s]", "p (Holm): final error", "p (Holm): collision"), lines)
            + f"\n\nMeans over the {results.locations} locations' means; p: the paired t-test of the two MPPIs by "
            f"location, Holm-adjusted over the table's {len(tests)} tests.\n\n"
            + provenance(f"{PROFILE_CAMPAIGNS['project']}/results.csv.gz"))


@generator("water_campaign")
def water_campaign() -> str:
    path = "docs/water/summary.json"
    rows, label = campaign_rows(load(path))
    survivors, significant, tests = holm_survivors(rows)
    body = table(("method", "final error [m]", "collision rate", "energy ∫\\|f\\| dt [N s]", "infeasible solves"),
                 [(label(r["method"]), mean_std(r, "final_error_m", "{:.3f}", survivors),
                   mean_std(r, "collision", "{:.3f}", survivors), mean_std(r, "energy_ns", "{:.4g}", survivors),
                   infeasible(r)) for r in rows])
    return (body + "\n\nThe authors' 100 locations × 20 plants at ε 0.2 in a 0.2 m/s current and 0.2 m waves; "
            "\\* = RA-SAA+FB significantly lower (one-sided t-test at 5 %, over the locations' means); "
            + holm_caption(survivors, significant, tests) + ".\n\n" + provenance(path))


@generator("water_grid")
def water_grid() -> str:
    from uuv_planner.methods import label

    path = "docs/water/water.json"
    grid = load(path)
    methods = [r["method"] for r in grid[0]["rows"]]
    rows = []
    for water in grid:
        by = {r["method"]: r for r in water["rows"]}
        rows.append([f"{water['current_m_s']:g} / {water['waves_m']:g}"]
                    + [f"{by[m]['final_error_m_mean']:.3f} m{'*' if by[m].get('final_error_m_significant') else ''}, "
                       f"{percent(by[m]['collision_mean'])}" for m in methods])
    return (table(["current [m/s] / waves [m]", *(label(m) for m in methods)], rows)
            + "\n\nFinal error and collision rate on the authors' first 20 locations × 20 plants at ε 0.2; \\* = "
            "significantly above RA-SAA+FB.\n\n" + provenance(path))


@generator("offline_runs")
def offline_runs() -> str:
    """RA-SAA+FB offline in the two committed runs that hold it, compared plant for plant."""
    from uuv_planner.evaluation.results import METRICS, read_results

    four, online = f"{PROFILE_CAMPAIGNS['project']}/results.csv.gz", "results/paper-online/results.csv"
    a, b = read_results(ROOT / four), read_results(ROOT / online)
    rows = []
    for eps in sorted(set(a.eps) & set(b.eps)):
        va, vb = ({m: r.values[("ra-saa-fb", eps, m)] for m in METRICS} for r in (a, b))
        plants = va["collision"].size
        same = int(np.sum(np.all([va[m] == vb[m] for m in METRICS], axis=0)))
        rows.append((f"{eps:g}", f"{int(va['collision'].sum())} of {plants}", f"{int(vb['collision'].sum())} of {plants}",
                     f"{va['final_error_m'].mean():.3f}", f"{vb['final_error_m'].mean():.3f}",
                     f"{same} of {plants}"))
    return (table(("ε", "collided, four-method run", "collided, online run", "final error [m], four-method",
                   "final error [m], online run", "plants identical in every metric"), rows)
            + "\n\n" + provenance(four) + "\n" + provenance("docs/paper_online/online_paired.json"))


# -- online and certification ------------------------------------------------------------------------------------
@generator("paper_online")
def paper_online() -> str:
    from online_report import markdown_rows

    path = "docs/paper_online/online_paired.json"
    return markdown_rows(load(path)) + "\n\n" + provenance(path)


@generator("campaign3d")
def campaign3d() -> str:
    """The 3D campaign (tools/campaign3d.py): per method, the final error, the collision rate with its exact
    95 % interval, and the energy, over every plant of every lifted location."""
    from uuv_planner.evaluation.stats import clopper_pearson

    from uuv_planner.methods import label

    data = load("docs/campaign3d/results.json")
    rows = []
    for name, cells in data["cells"].items():
        err = np.concatenate([c["final_error_m"] for c in cells])
        hits = np.concatenate([c["collision"] for c in cells]).astype(int)
        energy = np.concatenate([c["energy_ns"] for c in cells])
        rate = clopper_pearson(int(hits.sum()), int(hits.size))
        rows.append((f"{label(name)} (3D)", f"{err.mean():.2f} m (median {np.median(err):.2f})",
                     f"{int(hits.sum())} of {hits.size}: {percent(rate.estimate)} [{percent(rate.low)}, {percent(rate.high)}]",
                     f"{energy.mean():.0f} N·s"))
    meta = data["_meta"]
    return (table(("method", "final error, mean", "collisions [95 % Clopper–Pearson]", "energy ∫‖f‖ dt, mean"), rows)
            + f"\n\n*{data['locations']} lifted locations × {data['plants']} plants at ε {data['eps']:g}, "
              f"{data['wall_s'] / 60:.1f} min; `{meta['command']}` at {measured_at(meta)}; source: "
              "`docs/campaign3d/results.json`.*" + campaign3d_paired(data))


def campaign3d_paired(data: dict) -> str:
    """RA-SAA+FB against each other method of the 3D campaign, paired by location (every method flies the same
    plants): the mean difference of the location means, its 95 % interval and Holm-adjusted p-values."""
    from uuv_planner.evaluation.stats import paired_family
    from uuv_planner.methods import DEFAULT, label

    cells = data["cells"]
    if DEFAULT not in cells or len(cells) < 2:
        return ""
    others = [name for name in cells if name != DEFAULT]
    metrics = (("final_error_m", "final error [m]", "{:+.3f}"), ("collision", "collision rate", "{:+.3f}"),
               ("energy_ns", "energy [N·s]", "{:+.0f}"))

    def by_location(name, metric):
        return np.array([np.mean(c[metric]) for c in sorted(cells[name], key=lambda c: c["location"])])

    pairs = [(by_location(DEFAULT, metric), by_location(other, metric)) for other in others for metric, _, _ in metrics]
    tests = iter(paired_family(pairs))
    rows = []
    for other in others:
        for _metric, what, fmt in metrics:
            t = next(tests)
            rows.append((f"{label(DEFAULT)} − {label(other)}", what,
                         f"{fmt.format(t['mean'])} [{fmt.format(t['low'])}, {fmt.format(t['high'])}]",
                         f"{t['p_holm']:.2g}", f"{t['p_wilcoxon_holm']:.2g}"))
    return ("\n\n" + table(("difference", "metric", "mean of the location means [95 %]", "p (paired t, Holm)",
                              "p (Wilcoxon, Holm)"), rows)
            + f"\n\n*Paired by location over the {data['locations']} lifted locations (each method flies the same "
              "sampled plants); one family of tests, Holm-adjusted.*")


@generator("certify_heldout")
def certify_heldout() -> str:
    """The certified method on plants of a seed never used in development, beside offline on the same."""
    from online_report import markdown_rows

    path = "docs/certify_heldout/online_paired.json"
    return markdown_rows(load(path)) + "\n\n" + provenance(path)


@generator("online_1000")
def online_1000() -> str:
    from uuv_planner.methods import label

    path = "docs/online_1000/online.json"
    rows = [(label(r["method"]), r["plants"], percent(r["collision_rate"]), f"{r['final_error_m']:.3f}",
             f"{r['energy_ns']:.0f}", percent(r["bound_mean"], 2) if "bound_mean" in r else "—",
             percent(r["replans_certified_share"]) if "replans_certified_share" in r else "—")
            for r in load(path)]
    return table(("method", "plants", "collision rate", "final error [m]", "energy ∫\\|f\\| dt [N s]",
                  "mean certified bound", "plans certified"), rows) + "\n\n" + provenance(path)


@generator("certify_check")
def certify_check() -> str:
    lines = []
    for path, what in (("docs/certify/certify_check.json", "held-out generator scenarios (seeds 1000–1019)"),
                       ("docs/certify/certify_check_authors.json", "the authors' locations 0–19")):
        d = load(path)
        fresh = d["settings"]["fresh"]
        lines.append((what, d["scenarios"], f"{d['bound_holds']} of {d['planned']}",
                      f"{d['bound_holds_on_plant']} of {d['planned']}", f"{d['certified']} of {d['planned']}",
                      f"{d['certify_time_median_s']:.2f} s", fresh))
    out = table(("scenarios", "count", "bound held (rollouts)", "bound held (simulator's plant)", "certified",
                 "median certification", "fresh plants per plan"), lines)
    return out + "\n\n" + "\n".join(provenance(p) for p in ("docs/certify/certify_check.json",
                                                           "docs/certify/certify_check_authors.json"))


@generator("realtime")
def realtime() -> str:
    """The real-time missions of ``bench.py --only realtime``."""
    figures = load("docs/bench/realtime.json")
    meta = figures["_meta"]
    cases = (("default mission, alone", "_alone"), ("default mission, one busy process", "_loaded"),
             ("default mission, two busy processes", "_loaded2"), ("water mission, alone", "_water_alone"),
             ("water mission, one busy process", "_water_loaded"))
    rows = [(what, percent(figures[f"realtime_on_plan_fraction{k}"]), f"{figures[f'realtime_final_error_m{k}']:.3f}",
             f"{figures[f'realtime_accepted_replans{k}']:.0f} of 10", f"{figures[f'realtime_late_replans{k}']:.0f}",
             f"{figures[f'realtime_plan_age_max_s{k}']:.2f}", f"{figures[f'realtime_collisions{k}']:.0f} of 3")
            for what, k in cases]
    return (table(("run", "on a plan", "final error [m]", "replans flown", "late", "plan age max [s]",
                   "runs that collided"), rows)
            + f"\n\n*Measured by `python scripts/bench.py --only realtime --json --out docs/bench/realtime.json` at "
              f"{measured_at(meta)}; medians of three runs.*")


@generator("bench3d")
def bench3d() -> str:
    """The 3D model's figures beside the planar ones, measured in one run: ``bench.py --only rollout3d,plan3d``."""
    figures = load("docs/bench/model3d.json")
    meta = figures["_meta"]
    rows = [("closed-loop rollout, 1 000 models × 200 steps [state-steps/s]",
             f"{figures['rollout3d_planar_state_steps_per_s']:.3g}", f"{figures['rollout3d_state_steps_per_s']:.3g}",
             f"{figures['rollout3d_cost_ratio']:.2f}×")]
    for what, key in (("cold solve, N = 10 [s]", "cold"), ("warm replan at 1 s, N = 10 [s]", "warm")):
        rows.append((what, f"{figures[f'plan3d_{key}_median_s_planar']:.3f}", f"{figures[f'plan3d_{key}_median_s']:.3f}",
                     f"{figures[f'plan3d_{key}_ratio']:.2f}×"))
    rows.append(("cold solves feasible, of 5", f"{figures['plan3d_feasible_of_5_planar']:.0f}",
                 f"{figures['plan3d_feasible_of_5']:.0f}", "–"))
    rows.append(("cold solve's IPOPT iterations, median", f"{figures['plan3d_cold_iterations_median_planar']:.0f}",
                 f"{figures['plan3d_cold_iterations_median']:.0f}", "–"))
    return (table(("figure", "planar", "3D", "3D ÷ planar"), rows)
            + f"\n\n*Measured by `python scripts/bench.py --only rollout3d,plan3d --json --out docs/bench/model3d.json`"
              f" at {measured_at(meta)}: planar and 3D alternating in one run; a ratio is the median over the "
              "pairs (rollouts) or the five scenarios (solves) of the 3D time over the planar one.*")


@generator("compute_delay")
def compute_delay() -> str:
    """The online method in the campaign without and with a simulated compute delay, on the same plants."""
    rows = []
    for delay in ("0", "0.7"):
        folder = ROOT / "results" / "online-delay" / f"delay{delay}"
        summary = load(f"results/online-delay/delay{delay}/summary.json")
        row = next(r for r in summary["rows"] if r["method"] == "ra-saa-fb-online")
        cells = [json.loads(p.read_text()) for p in sorted(folder.glob("cells/*/*/eps*/loc*.json"))]
        plants = sum(c["models"] for c in cells)
        collided = sum(int(round(float(np.sum(c["collision"])))) for c in cells)
        replans = [c["replans"] for c in cells if "replans" in c]
        flown = (f"{sum(r['accepted'] for r in replans)} of {sum(r['feasible'] for r in replans)} feasible "
                 f"({sum(r['late'] for r in replans)} late)" if replans else "every feasible one, at once")
        rows.append((f"{float(delay):g} s", f"{row['final_error_m_mean']:.3f} ± {row['final_error_m_std']:.3f}",
                     f"{collided} of {plants}", f"{row['energy_ns_mean']:.0f}", flown))
    return (table(("compute delay", "final error [m]", "plants collided", "energy ∫\\|f\\| dt [N s]",
                   "replans flown"), rows)
            + "\n\n" + provenance("results/online-delay/delay0/summary.json") + "\n"
            + provenance("results/online-delay/delay0.7/summary.json"))


# -- hand-run measurements ---------------------------------------------------------------------------------------
def measurement(name: str) -> str:
    record = load("docs/data/measurements.json")
    entry = record["tables"][name]
    return (f"{entry['title']}:\n\n" + table(entry["columns"], entry["rows"])
            + f"\n\n*Measured by `{entry['command']}` at commit `{entry['commit']}` on {record['machine']}; "
              "source: `docs/data/measurements.json`.*")


for _name in ("samples_vs_collision", "terminal_forms", "station_keeping", "cold_start", "mutation"):
    GENERATORS[_name] = (lambda n: lambda: measurement(n))(_name)


# -- benchmarks --------------------------------------------------------------------------------------------------
BENCH_FIGURES = (  # (figure, what it measures); the bench's own TARGETS give the targets
    ("rollout_state_steps_per_s", "1 000 sampled models × 200 Euler–Maruyama steps, open loop"),
    ("rollout_closed_loop_state_steps_per_s", "the same with the PD law in the loop"),
    ("rollout_closed_loop_water_state_steps_per_s", "the same in a current and waves"),
    ("plan_cold_median_s", "cold solve, N = 10, five scenarios at ε 0.2"),
    ("plan_warm_median_s", "warm replan 1 s along the plan"),
    ("plan_cold_median_s_n20", "cold solve, N = 20"),
    ("plan_warm_median_s_n20", "warm replan, N = 20"),
    ("plan_cold_median_s_n50", "cold solve, N = 50"),
    ("plan_warm_median_s_n50", "warm replan, N = 50"),
    ("plan_iteration_over_eval_ratio", "wall time per IPOPT iteration ÷ one forward evaluation of the rows"),
    ("certify_median_s", "certifying the warm replan, 2 000 plants a round"),
    ("certified_of_5", "of the five replans, certified"),
    ("plan_cold_median_s_water", "cold solve in a 0.2 m/s current and 0.2 m waves"),
    ("plan_warm_median_s_water", "warm replan in water"),
    ("plan_first_build_with_compile_s", "building one N = 10 problem with an empty compile cache"),
    ("plan_cold_median_s_interpreted", "cold solve without code generation"),
    ("plan_peak_rss_mb", "peak memory of a process that builds and solves N = 50"),
    ("mission_lockstep_rtf", "lockstep mission, simulated ÷ wall time, planner wait taken out"),
    ("mission_lockstep_rtf_with_planner", "the same, planner wait left in"),
    ("mission_realtime_wall_over_sim", "real-time mission, wall ÷ simulated time"),
    ("feedback_latency_p99_ms", "state in → command out in the feedback node, 99th percentile"),
    ("planner_replan_median_s", "replan in the planner node"),
    ("mppi_strong_rate_hz", "MPPI 1 000 samples × 200 steps, one plant"),
    ("campaign_paper_scale_estimate_s", "the four-method paper-scale campaign (2 400 cells), extrapolated"),
    ("campaign_online_paper_scale_estimate_s", "the online and certified campaign (1 200 cells), extrapolated"),
    ("campaign_worker_peak_rss_mb", "peak memory of a campaign worker"),
)


@generator("bench")
def bench() -> str:
    import importlib.util

    spec = importlib.util.spec_from_file_location("bench", ROOT / "scripts" / "bench.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    figures = load("docs/bench/bench.json")
    meta = figures.pop("_meta")
    described = dict(BENCH_FIGURES)
    order = [k for k, _ in BENCH_FIGURES if k in figures] + sorted(k for k in figures if k not in described)
    rows = []
    for key in order:
        target = module.TARGETS.get(key)
        verdict = module.check(key, figures[key]).split(" (")[0].strip() if target else ""
        rows.append((f"`{key}`", described.get(key, ""), f"{figures[key]:.4g}",
                     f"{target[0]} {target[1]:g}" if target else "–", verdict or "–"))
    return (table(("figure", "what", "value", "target", "met"), rows)
            + f"\n\n*Measured by `python scripts/bench.py --json --out docs/bench/bench.json` at "
              f"{measured_at(meta)}, Python {meta['python']}; medians of "
              f"{meta.get('repeat', 5)} runs where a figure is a time.*")


@generator("solvers")
def solvers() -> str:
    """The fast-replans planner against the reference: ``bench.py --only solvers``."""
    figures = load("docs/bench/solvers.json")
    meta = figures["_meta"]
    cases = (("cold, N = 10", "plan_cold_median_s", "plan_cold_iterations_median", ""),
             ("replan at 1 s, N = 10", "plan_warm_median_s", "plan_warm_iterations_median", ""),
             ("replans at 1–5 s (median), N = 10", "plan_warm_chain_median_s", None, ""),
             ("cold, N = 50", "plan_cold_median_s_n50", "plan_cold_iterations_median_n50", "_n50"),
             ("replan at 1 s, N = 50", "plan_warm_median_s_n50", "plan_warm_iterations_median_n50", "_n50"),
             ("cold, water", "plan_cold_median_s_water", "plan_cold_iterations_median_water", "_water"),
             ("replan at 1 s, water", "plan_warm_median_s_water", "plan_warm_iterations_median_water", "_water"),
             ("certification of the replan at 1 s, N = 10", "certify_median_s", None, ""),
             ("certifications of the replans at 2–5 s (margin carried), N = 10", "certify_replan_median_s", None, ""))
    rows = []
    for what, key, iterations, suffix in cases:
        if f"{key}_fast" not in figures:
            continue
        speedup = figures[key.replace("_median_s", "_speedup")]
        if iterations:
            its = f"{figures[f'{iterations}_reference']:.0f} / {figures[f'{iterations}_fast']:.0f}"
        elif key == "certify_median_s":
            its = f"{figures['certified_of_5_reference']:.0f} / {figures['certified_of_5_fast']:.0f} of 5 certified"
        elif key == "certify_replan_median_s":
            its = (f"{figures['certified_replans_reference']:.0f} of {figures['certifying_replans_reference']:.0f} / "
                   f"{figures['certified_replans_fast']:.0f} of {figures['certifying_replans_fast']:.0f} certified")
        else:
            its = "–"
        rows.append((what, f"{figures[f'{key}_reference']:.3f}", f"{figures[f'{key}_fast']:.3f}", f"{speedup:.2f}×",
                     its))
    return (table(("solve", "reference [s]", "fast replans [s]", "speed-up", "iterations (reference / fast)"), rows)
            + f"\n\n*Measured by `python scripts/bench.py --only solvers --json --out docs/bench/solvers.json` at "
              f"{measured_at(meta)}: for each of the five scenarios the least of "
              f"{max(1, meta.get('repeat', 5) // 2)} runs, the two planners alternating; the median over the "
              "scenarios, and the speed-up of those medians.*")


@generator("thread_map")
def thread_map() -> str:
    """The SAA's samples mapped serially and on two threads (``tools/thread_map.py``)."""
    path = "docs/data/thread_map.json"
    data = load(path)
    rows = []
    for case, r in data["cases"].items():
        n, load_ = case.split("_")
        rows.append((f"N = {n[1:]}", "alone" if load_ == "alone" else f"beside {data['busy_processes']} busy processes",
                     f"{1e3 * r['rows_serial_s']:.1f} / {1e3 * r['rows_thread_s']:.1f} ms", f"{r['rows_speedup']:.2f}×",
                     f"{1e3 * r['jacobian_serial_s']:.0f} / {1e3 * r['jacobian_thread_s']:.0f} ms",
                     f"{r['jacobian_speedup']:.2f}×"))
    meta, v = data["_meta"], data["validation"]
    return (table(("samples", "machine", "rows, serial / thread", "speed-up", "Jacobian, serial / thread", "speed-up"),
                  rows)
            + f"\n\nA certification round on scenario 34's replan ({v['steps']} steps): one validation of "
              f"{v['plants']} plants {v['validation_s']:.3f} s, of which drawing them {v['draw_s']:.3f} s; the compiled "
              f"rows {1e9 * v['compiled_rows_per_sample_step_s']:.0f} ns per sample and step, numpy's batch "
              f"{1e9 * v['numpy_per_plant_step_s']:.0f} ns per plant and step (the whole validation, the draw included), "
              "and one plant's closed loop compiled (the problem's `sample_trajectory` in C, plant by plant) "
              f"{1e9 * v['compiled_rollout_per_plant_step_s']:.0f} ns per plant and step."
            + f"\n\n*Measured by `{meta['command']}` at {measured_at(meta)}: CasADi's interpreter for the maps, "
              f"each figure the least of {data['repeat']} "
              "calls, the two maps alternating.*")


@generator("stat_coverage")
def stat_coverage() -> str:
    """How often the exact and the clustered upper bounds on a collision rate hold (``tools/stat_coverage.py``)."""
    path = "docs/data/stat_coverage.json"
    data = load(path)
    rows = [(percent(r["p"], 1), f"{r['rho']:g}", percent(r["exact"]), percent(r["clustered"]),
             f"{r['clustered_over_exact_median']:.2f}") for r in data["rows"]]
    meta = data["_meta"]
    return (table(("true rate *p*", "intra-location correlation ρ", "exact bound holds", "clustered bound holds",
                   "clustered / exact bound (median)"), rows)
            + f"\n\nEach row: {data['campaigns']} simulated campaigns of {data['locations']} locations × "
              f"{data['plants']} plants; one-sided {100 * (1 - data['beta']):g} % bounds, the bootstrap with "
              f"{data['resamples']} resamples; a bound *holds* when it is at least *p*."
            + f"\n\n*Measured by `{meta['command']}` at {measured_at(meta)}.*")


@generator("solver_quality")
def solver_quality() -> str:
    """Every scenario of ``tools/solver_quality.py``: the SQP on IPOPT's problems, both planners on the same plants."""
    path = "docs/data/solver_quality.json"
    data = load(path)
    rows = []
    for r in data["rows"]:
        ratios = [rp["objective_ratio"] for rp in r["replans"]]
        lost = sum(rp["feasible"] == [True, False] for rp in r["replans"])
        rows.append((r["scenario"], len(ratios), f"{100 * (max(ratios) - 1):+.2f} %" if ratios else "—",
                     f"{100 * (min(ratios) - 1):+.2f} %" if ratios else "—", lost,
                     f"{r['collisions_reference']} / {r['collisions_fast']}", f"{r['worse']} / {r['better']}"))
    s = data["summary"]
    meta = data["_meta"]
    return (table(("scenario", "replans", "SQP objective, worst", "best", "SQP infeasible where IPOPT is not",
                   "collisions (reference / fast)", "discordant plants (fast worse / better)"), rows)
            + f"\n\nOver {s['replans_compared']} replans the SQP's objective is at most "
              f"{100 * (s['objective_ratio_max'] - 1):+.2f} % from IPOPT's on the same problem (median "
              f"{100 * (s['objective_ratio_median'] - 1):+.3f} %); it is infeasible where IPOPT is feasible "
              f"{s['sqp_infeasible_where_ipopt_feasible']} times, and feasible where IPOPT is not "
              f"{s['ipopt_infeasible_where_sqp_feasible']} times. Along their own plans, "
              f"{s['infeasible_replans_reference']} of the reference's replans and {s['infeasible_replans_fast']} of "
              f"the fast planner's were infeasible (not flown). On {s['plans_validated']} plans × "
              f"{s['plants_per_plan']} plants, {s['collisions_reference']} flights of the reference's plans and "
              f"{s['collisions_fast']} of the fast planner's collided; McNemar's exact one-sided p of \"the fast "
              f"planner collides more often\" is {s['mcnemar_p_fast_collides_more']:.3g}.\n\n"
              f"*Measured by `{meta['command']}` at {measured_at(meta)}.*")


@generator("solver_variants")
def solver_variants() -> str:
    """The fast-replans planner without and with common random numbers, on the same plants (two runs of
    solver_quality.py)."""
    rows = []
    for what, path in (("fast replans", "docs/data/solver_quality.json"),
                       ("fast replans and common random numbers", "docs/data/solver_quality_crn.json")):
        data = load(path)
        s = data["summary"]
        worst = max(data["rows"], key=lambda r: r["collisions_fast"] - r["collisions_reference"])
        flights = s["plans_validated"] * s["plants_per_plan"]
        rows.append((what, f"{s['collisions_reference']} / {s['collisions_fast']} of {flights}",
                     f"{worst['scenario']}: {worst['collisions_reference']} / {worst['collisions_fast']}",
                     f"{s['discordant_worse']} / {s['discordant_better']}", f"{s['mcnemar_p_fast_collides_more']:.2g}",
                     f"`{path}`"))
    return table(("planner", "collisions (reference / it)", "most against it", "discordant (worse / better)",
                  "McNemar p (it collides more)", "source"), rows)


@generator("water_arrival")
def water_arrival() -> str:
    """Two water campaigns of RA-SAA+FB on the same plants, plant by plant (``tools/water_arrival.py``)."""
    path = "docs/data/water_arrival.json"
    d = load(path)
    ref, cand = d["runs"]["reference"], d["runs"]["candidate"]
    c = d["collisions"]

    def diff(block, fmt):
        lo, hi = block["difference_ci95"]
        return f"{block['difference_mean']:+{fmt}} [{lo:+{fmt}}, {hi:+{fmt}}], p = {block['paired_t_p']:.2g}"

    rows = [("first solves infeasible (of the locations)", f"{ref['infeasible_rate']:.0%}", f"{cand['infeasible_rate']:.0%}",
             "–"),
            (f"collided plants (of {d['plants']})", str(c["reference"]), str(c["candidate"]),
             f"{c['candidate_only']} only with it, {c['reference_only']} only without; McNemar p = {c['two_sided_p']:.2g} "
             f"(it collides more: {c['candidate_more_p']:.2g})"),
            ("final error, mean [m]", f"{d['final_error_m']['reference_mean']:.3f}",
             f"{d['final_error_m']['candidate_mean']:.3f}", diff(d["final_error_m"], ".3f")),
            ("energy, mean [N s]", f"{d['energy_ns']['reference_mean']:.0f}", f"{d['energy_ns']['candidate_mean']:.0f}",
             diff(d["energy_ns"], ".0f")),
            ("first solve per cell [s]", f"{ref['offline_time_s_mean']:.2f}", f"{cand['offline_time_s_mean']:.2f}", "–")]
    meta = d["_meta"]
    return (table(("", f"`{ref['method']}` (IPOPT, relative to the vessel)", f"`{cand['method']}`",
                   "paired difference, 95 % interval"), rows)
            + f"\n\n*Computed by `{meta['command']}` at {at_commit(meta)}, from the two campaigns' "
              f"per-plant results, kept in `{d['kept']['reference']}` and `{d['kept']['candidate']}`: the authors' "
              f"{d['locations']} locations × 20 plants at ε 0.2, 0.2 m/s current, 0.2 m waves, the same plants "
              "(`scripts/evaluate.py --scenarios data/authors_scenarios/path_100_obs.json --locations 100 --models 20 "
              "--eps 0.2 --current 0.2 --waves 0.2 --workers 2 --methods ra-saa-fb` and `--methods "
              "ra-saa-fb-ground-sqp`).*")


@generator("water_first_solves")
def water_first_solves() -> str:
    """The water campaign's first solves, by how the samples are drawn, what arrival reads and which
    solver solves them (``tools/water_first_solves.py``, one file per run)."""
    paths = ("docs/data/water_first_solves.json", "docs/data/water_first_solves_sqp.json",
             "docs/data/water_first_solves_sqp_n20.json")
    what = {"fresh": ("as the campaign draws them (N = 10)", "over the ground", "IPOPT"),
            "stratified": ("wave phases stratified (N = 10)", "over the ground", "IPOPT"),
            "n20": ("N = 20", "over the ground", "IPOPT"),
            "stratified_n20": ("wave phases stratified, N = 20", "over the ground", "IPOPT"),
            "vessel": ("as the campaign draws them (N = 10)", "relative to the vessel (the default)", "IPOPT"),
            "sqp": ("as the campaign draws them (N = 10)", "over the ground", "SQP"),
            "sqp_vessel": ("as the campaign draws them (N = 10)", "relative to the vessel (the default)", "SQP"),
            "sqp_n20": ("N = 20", "over the ground", "SQP")}
    rows, notes = [], []
    for path in paths:
        data = load(path)
        rows += [(*what.get(v, (v, "", "")), f"{s['infeasible']} of {s['solves']}", f"{s['solve_time_median_s']:.2f} s")
                 for v, s in data["summary"].items()]
        meta = data["_meta"]
        notes.append(f"`{meta['command']}` at {at_commit(meta)}")
    return (table(("samples", "terminal speed", "cold solver", "first solves infeasible", "median solve"), rows)
            + f"\n\n*Measured by {'; '.join(notes)}, on {meta['cpu_model']} ({meta['cpus']} cores): each "
              "location's first solve as its campaign cell solves it (the controller's stream, the mean water), "
              "the retry from the deterministic plan included.*")


# -- reliability -------------------------------------------------------------------------------------------------
@generator("reliability")
def reliability_table() -> str:
    import reliability

    record = load("docs/data/reliability.json")
    return (reliability.render(record["observed"])
            + f"\n\n*Observed in the full test run (`./run-tests`) at commit `{record['commit']}`, {record['date']}, "
              f"on {record['machine']}; source: `docs/data/reliability.json`.*")


@generator("defects")
def defects_table() -> str:
    import reliability

    record = load("docs/data/reliability.json")
    reproduced = load(f"docs/data/defects_at_{reliability.DEFECTS_FOUND_AT}.json")
    return (reliability.render_defects(record["observed"], reproduced)
            + f"\n\n*At `{reliability.DEFECTS_FOUND_AT}`: each test run on that commit's packages "
              f"(`{reproduced['command']}`, {reproduced['date']}); a test that needs what that code did not have "
              "fails on the import, and says so. Now: the full test run of `docs/data/reliability.json` (commit "
              f"`{record['commit']}`).*")


def take_reliability_record(path: Path) -> None:
    import reliability

    observed = json.loads(path.read_text())
    unknown = set(observed) - reliability.known_names()
    if unknown:
        raise SystemExit(f"{path}: attack classes not in tests/reliability.py: {sorted(unknown)}")
    commit = subprocess.run(["git", "rev-parse", "--short=7", "HEAD"], cwd=ROOT, capture_output=True,
                            text=True).stdout.strip()
    record = {"commit": commit, "date": datetime.datetime.now(datetime.timezone.utc).date().isoformat(),
              "machine": load("docs/data/provenance.json")["machine"], "observed": observed}
    (ROOT / "docs/data/reliability.json").write_text(json.dumps(record, indent=1, sort_keys=True) + "\n")


# -- pages -------------------------------------------------------------------------------------------------------
def render_page(text: str, page: str) -> str:
    def fill(match: re.Match) -> str:
        name = match.group("name")
        if name not in GENERATORS:
            raise SystemExit(f"{page}: no generator named {name!r} (known: {', '.join(sorted(GENERATORS))})")
        return f"{match.group(1)}{GENERATORS[name]().rstrip()}\n{match.group(4)}"

    return BLOCK.sub(fill, text)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--check", action="store_true", help="change nothing; exit 1 naming the pages not up to date")
    ap.add_argument("--reliability-record", type=Path, help="take a test run's record into docs/data/reliability.json")
    args = ap.parse_args(argv)
    if args.reliability_record:
        take_reliability_record(args.reliability_record)
    stale = []
    for page in PAGES:
        path = ROOT / page
        text = path.read_text()
        new = render_page(text, page)
        if new != text:
            stale.append(page)
            if not args.check:
                path.write_text(new)
    if args.check and stale:
        print("not up to date (run tools/make_docs.py): " + ", ".join(stale), file=sys.stderr)
        return 1
    print(("rewrote " + ", ".join(stale)) if stale else "every page is up to date")
    return 0


if __name__ == "__main__":
    sys.exit(main())
