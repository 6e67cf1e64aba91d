#!/usr/bin/env python3
"""The online phase's figures from a campaign folder: offline against online against certified
over eps, and each location's realized collision rate against the bounds its replans certified.

    python tools/online_report.py out/eval-online --out docs/online

Reads the cells of ``ra-saa-fb``, ``ra-saa-fb-online`` and ``ra-saa-fb-certified`` (any of them
may be missing) and writes ``online.png`` and ``online.json``, and the paired comparison with the
offline method on the locations both have (``online_paired.json``, ``online.md``): the plants that
collided, their rate's 95 % Clopper–Pearson interval and its one-sided 95 % upper bounds, exact
(plants independent) and clustered by location (a bootstrap over locations, seeded), and the energy
and final error against offline: paired t-intervals over locations, the paired t's p-value beside
the Wilcoxon signed-rank test's, and both Holm-adjusted over the table's family of tests.
"""
from __future__ import annotations

import argparse
import json
import sys
from collections import defaultdict
from pathlib import Path

import numpy as np

METHODS = ("ra-saa-fb", "ra-saa-fb-online", "ra-saa-fb-certified")
LABELS = {"ra-saa-fb": "offline (plan once)", "ra-saa-fb-online": "online (1 Hz)",
          "ra-saa-fb-certified": "online, certified"}


OFFLINE = METHODS[0]
RISK_LIMIT = 0.01  # the certified method's aim: at most 1 % of plants collide, at every eps
BETA = 0.05  # the campaign rate's upper bounds are one-sided at 1 - BETA
BOOTSTRAP_SEED = 0  # the clustered bound's resamples: the report is reproducible from the cells
PAIRED_METRICS = ("energy_ns", "final_error_m")


def collided_plants(cell: dict) -> int:
    """How many of a cell's plants collided (its ``collision`` holds one 0/1 flag per plant)."""
    return int(round(float(np.sum(cell["collision"]))))


def paired_rows(cells: dict, eps_grid: list) -> list[dict]:
    """Each online method against offline on the locations both have, plant for plant.

    A location's plants are the same for every method (the campaign draws them from the location's
    seed), so counts are compared on the same plants and the metrics' differences are paired.
    """
    from uuv_planner.certify import clopper_pearson_upper
    from uuv_planner.evaluation.stats import clopper_pearson, clustered_rate_interval, paired_family

    rows = []
    for eps in eps_grid:
        reference = cells.get((OFFLINE, eps), {})
        for m in METHODS[1:]:
            shared = sorted(set(cells.get((m, eps), {})) & set(reference))
            if not shared:
                continue
            ours = [cells[(m, eps)][k] for k in shared]
            ref = [reference[k] for k in shared]
            plants = sum(c["models"] for c in ours)
            hits = [collided_plants(c) for c in ours]
            collided = sum(hits)
            exact = clopper_pearson(collided, plants, 1.0 - BETA)
            clustered = clustered_rate_interval(hits, [c["models"] for c in ours], np.random.default_rng(BOOTSTRAP_SEED),
                                                1.0 - 2.0 * BETA)
            upper = clopper_pearson_upper(collided, plants, BETA)
            row = {"method": m, "eps": eps, "locations": len(shared), "plants": plants, "collided": collided,
                   "offline_collided": sum(collided_plants(c) for c in ref),
                   "collision_rate": collided / plants,
                   "collision_rate_interval": [exact.low, exact.high],
                   "collision_rate_upper": upper,
                   "collision_rate_upper_clustered": clustered.high,
                   # the aim is met only as far as both bounds reach: a point rate below it is not enough
                   "rate_within_limit": collided / plants <= RISK_LIMIT,
                   "within_limit": max(upper, clustered.high) <= RISK_LIMIT,
                   "collided_at": {str(k): h for k, h in zip(shared, hits) if h}}
            for metric in PAIRED_METRICS:
                a = np.array([np.mean(c[metric]) for c in ours])
                b = np.array([np.mean(c[metric]) for c in ref])
                row[metric] = {"mean": float(a.mean()), "offline_mean": float(b.mean()), "pair": (a, b)}
            rows.append(row)
    # one family: every paired comparison of the table, adjusted together
    entries = [r[metric] for r in rows for metric in PAIRED_METRICS]
    for entry, test in zip(entries, paired_family([entry.pop("pair") for entry in entries])):
        p_holm, wilcoxon_p, wilcoxon_p_holm = (test.pop(k) for k in ("p_holm", "p_wilcoxon", "p_wilcoxon_holm"))
        entry.update(difference=test, wilcoxon_p=wilcoxon_p, p_holm=p_holm, wilcoxon_p_holm=wilcoxon_p_holm)
    return rows


def _p(value: float) -> str:
    return f"{value:.2g}" if value >= 1e-3 else f"{value:.0e}"


def within(row: dict) -> str:
    """The aim, judged on the bounds: ``yes`` when both upper bounds are within it, ``rate only`` when
    only the point rate is, else ``no``."""
    if row.get("within_limit"):
        return "yes"
    return "rate only" if row.get("rate_within_limit") else "**no**"


def markdown_rows(rows: list[dict]) -> str:
    """The paired comparison as a Markdown table, with how to read it."""
    lines = [
        "| ε | method | locations | collided (offline) | rate [95 % interval] | upper: exact / clustered | ≤ 1 % "
        "| energy vs offline | p (Holm) | final error vs offline | p (Holm) |",
        "|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    for r in rows:
        e, f = r["energy_ns"], r["final_error_m"]
        de, df = e["difference"], f["difference"]
        energy = (f"{100 * de['mean'] / e['offline_mean']:+.2f} % [{100 * de['low'] / e['offline_mean']:+.2f}, "
                  f"{100 * de['high'] / e['offline_mean']:+.2f}] ({e['mean']:.0f} N s)")
        error = f"{1000 * df['mean']:+.1f} mm [{1000 * df['low']:+.1f}, {1000 * df['high']:+.1f}] ({f['mean']:.3f} m)"
        low, high = r["collision_rate_interval"]
        lines.append(f"| {r['eps']:g} | {r['method']} | {r['locations']} | {r['collided']} of {r['plants']} "
                     f"({r['offline_collided']}) | {100 * r['collision_rate']:.2f} % [{100 * low:.2f}, {100 * high:.2f}] | "
                     f"{100 * r['collision_rate_upper']:.2f} / {100 * r['collision_rate_upper_clustered']:.2f} % | "
                     f"{within(r)} | {energy} | {_p(de['p'])} ({_p(e['p_holm'])}) | {error} | "
                     f"{_p(df['p'])} ({_p(f['p_holm'])}) |")
    return "\n".join(lines + [
        "", f"*Collided*: plants that touched an obstacle, of all the locations' plants, with the two-sided "
        f"{100 * (1 - BETA):g} % Clopper–Pearson interval of that rate; *upper*: one-sided {100 * (1 - BETA):g} % "
        "bounds on it, *exact* (Clopper–Pearson: plants independent) and *clustered* (a bootstrap over locations, "
        f"10 000 resamples, seed {BOOTSTRAP_SEED}: a location's plants share its obstacle and plan). *≤ 1 %*: "
        "*yes* only if both bounds are; *rate only* if the rate is and a bound is not. Energy and final error: "
        "mean over locations, and the difference from offline with its paired 95 % t-interval over locations; "
        "*p*: the paired t-test's two-sided p-value, in brackets Holm-adjusted over the table's "
        f"{2 * len(rows)} tests (the Wilcoxon signed-rank test's are in the JSON beside them)."])


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("campaign", type=Path, help="an evaluate.py --out folder")
    ap.add_argument("--out", type=Path, required=True, help="folder for online.png and online.json")
    args = ap.parse_args(argv)
    cells = defaultdict(dict)  # (method, eps) -> location -> cell
    for path in sorted(args.campaign.glob("cells/*/*/eps*/loc*.json")):
        cell = json.loads(path.read_text())
        if cell.get("method") in METHODS:
            cells[(cell["method"], float(cell["eps"]))][int(cell["location"])] = cell
    if not cells:
        print(f"no cells of {', '.join(METHODS)} under {args.campaign}", file=sys.stderr)
        return 1
    eps_grid = sorted({e for _m, e in cells})
    table = []
    for eps in eps_grid:
        for m in METHODS:
            by_loc = cells.get((m, eps), {})
            if not by_loc:
                continue
            coll = np.array([np.mean(c["collision"]) for c in by_loc.values()])
            row = {"method": m, "eps": eps, "locations": len(by_loc), "plants": sum(c["models"] for c in by_loc.values()),
                   "collision_rate": float(coll.mean()),
                   "final_error_m": float(np.mean([np.mean(c["final_error_m"]) for c in by_loc.values()])),
                   "energy_ns": float(np.mean([np.mean(c["energy_ns"]) for c in by_loc.values()])),
                   "cell_time_s": float(np.mean([c["cell_time_s"] for c in by_loc.values()]))}
            cert = [c["certification"] for c in by_loc.values() if "certification" in c]
            if cert:
                row.update({"replans_certified_share": sum(c["certified"] for c in cert) / sum(c["replans"] for c in cert),
                            "bound_mean": float(np.mean([c["bound_mean"] for c in cert])),
                            "bound_max": float(np.max([c["bound_max"] for c in cert])),
                            "margin_mean_m": float(np.mean([c["margin_mean_m"] for c in cert])),
                            "per_location": {str(k): {"realized": float(np.mean(c["collision"])),
                                                      "bound_mean": c["certification"]["bound_mean"],
                                                      "bound_max": c["certification"]["bound_max"]}
                                             for k, c in sorted(by_loc.items()) if "certification" in c}})
            table.append(row)
    args.out.mkdir(parents=True, exist_ok=True)
    (args.out / "online.json").write_text(json.dumps(table, indent=2))
    paired = paired_rows(cells, eps_grid)
    (args.out / "online_paired.json").write_text(json.dumps(paired, indent=2))
    (args.out / "online.md").write_text(
        f"# Online RA-SAA+FB against offline, on the same plants\n\nFrom the cells in `{args.campaign}`.\n\n"
        + markdown_rows(paired) + "\n\n![offline, online, certified](online.png)\n")

    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, (ax1, ax2) = plt.subplots(1, 2, figsize=(11, 4.2), dpi=110)
    width = 0.8 / len(METHODS)
    # the bars compare the methods on the same plants: the locations every method present has done
    common = {e: set.intersection(*[set(cells[(m, e)]) for m in METHODS if (m, e) in cells]) for e in eps_grid}
    tallest = RISK_LIMIT
    for j, m in enumerate(METHODS):
        rates = [np.mean([np.mean(cells[(m, e)][k]["collision"]) for k in common[e]])
                 if (m, e) in cells and common[e] else np.nan for e in eps_grid]
        ax1.bar(np.arange(len(eps_grid)) + (j - 1) * width, rates, width, label=LABELS[m])
        tallest = max([tallest] + [r for r in rates if np.isfinite(r)])
    ax1.set_ylim(0, 1.45 * tallest)  # room for the legend above the bars
    ax1.axhline(RISK_LIMIT, color="k", ls=":", lw=0.8, label=f"{100 * RISK_LIMIT:g} % (the certified method's aim)")
    ax1.set_xticks(np.arange(len(eps_grid)), [f"{e:g}\n({len(common[e])} loc.)" for e in eps_grid])
    ax1.set_xlabel("ε")
    ax1.set_ylabel("collision rate (mean over locations)")
    ax1.set_title("RA-SAA+FB: offline, online, online certified")
    ax1.legend(fontsize=8)
    for r in table:
        if "per_location" in r:
            loc = r["per_location"].values()
            ax2.plot([v["bound_mean"] for v in loc], [v["realized"] for v in loc], "o", ms=5, label=f"ε {r['eps']:g}")
    top = max([0.03] + [v for r in table if "per_location" in r for v in
                        [max(x["realized"] for x in r["per_location"].values())]])
    ax2.plot([0, top], [0, top], "k:", lw=0.8, label="realized = bound")
    ax2.set_xlabel("mean certified bound of the location's plans")
    plants = sorted({r["plants"] // r["locations"] for r in table if "per_location" in r})
    ax2.set_ylabel(f"realized collision rate ({'/'.join(map(str, plants))} plants per location)")
    ax2.set_title("per location: realized against certified")
    ax2.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(args.out / "online.png")
    for r in table:
        extra = (f", certified share {r['replans_certified_share']:.2f}, bound mean {r['bound_mean']:.4f} "
                 f"(max {r['bound_max']:.4f}), margin {r['margin_mean_m']:.3f} m") if "bound_mean" in r else ""
        print(f"{r['method']:<22} eps {r['eps']:<4g} {r['locations']} locations: collision {r['collision_rate']:.4f}, "
              f"final error {r['final_error_m']:.3f} m, energy {r['energy_ns']:.0f} N s, "
              f"cell {r['cell_time_s']:.1f} s{extra}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
