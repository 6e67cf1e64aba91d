#!/usr/bin/env python3
"""The paper's claims (docs/data/claims.yaml) read against a four-method campaign's per-plant results.

    python tools/claims.py project=out/eval-authors-paper/results.csv authors=out/eval-authors-profile/results.csv

Every check is paired by location. A location's value is its mean over its plants, and at one ε
every method meets the same plants there. A check across ε (``grows``, ``flat``) pairs a
location's means at the largest and the smallest ε: the plants differ, the location does not.
Each check is a paired t-test (``uuv_planner.evaluation.stats.paired_difference``). All the
table's p-values form one family, Holm-adjusted, and a verdict reads the adjusted ones at 5 %:

- ``reproduced``: every test the claim needs is significant in its direction (``lower``,
  ``grows``), or none shows the opposite (``similar``, ``flat``, ``not-higher``);
- ``direction only``: the means lie the way the claim says, but not every test is significant;
- ``not reproduced``: a mean lies the other way, or a difference the claim denies is significant.

Prints the Markdown table, one pair of columns per campaign given; ``tools/make_docs.py`` renders
the committed campaigns' (both profiles) in docs/reproduction.md.
"""
from __future__ import annotations

import sys
from pathlib import Path


ROOT = Path(__file__).resolve().parents[1]
CLAIMS = ROOT / "docs" / "data" / "claims.yaml"
KINDS = ("lower", "not-higher", "similar", "grows", "flat")
LEVEL = 0.05


def load_claims(path: Path = CLAIMS) -> list[dict]:
    """The claims of ``path``; a ``ValueError`` naming the file and the entry that is wrong."""
    import yaml

    entries = yaml.safe_load(Path(path).read_text())["claims"]
    for entry in entries:
        check = entry.get("check", {})
        if check.get("kind") not in KINDS or not entry.get("sentence") or not check.get("metric"):
            raise ValueError(f"{path}: claim {entry.get('id')!r} needs a sentence, a metric and a kind of {KINDS}")
        if check["kind"] in ("lower", "not-higher", "similar") and not check.get("than"):
            raise ValueError(f"{path}: claim {entry['id']!r} ({check['kind']}) needs `than`")
    return entries


def location_means(results_csv: Path) -> dict:
    """``(method, eps, metric) -> (locations,)`` means over each location's plants, locations in order."""
    from uuv_planner.evaluation.results import read_results

    return read_results(results_csv).location_means()


def _tests(claim: dict, means: dict, eps_grid: list) -> list[dict]:
    """The paired tests a claim needs: ``{what, ours, other, alternative}`` each."""
    check = claim["check"]
    metric, kind = check["metric"], check["kind"]
    eps = eps_grid if check.get("eps", "all") == "all" else [float(e) for e in check["eps"]]
    tests = []
    for method in check["method"]:
        if kind in ("grows", "flat"):
            low, high = min(eps), max(eps)
            tests.append({"what": f"{method}, ε {high:g} against {low:g}", "ours": means[(method, high, metric)],
                          "other": means[(method, low, metric)], "alternative": "greater"})
            continue
        for other in check["than"]:
            for e in eps:
                alternative = {"lower": "less", "not-higher": "greater", "similar": "two-sided"}[kind]
                tests.append({"what": f"{method} against {other}, ε {e:g}", "ours": means[(method, e, metric)],
                              "other": means[(other, e, metric)], "alternative": alternative})
    return tests


def verdicts(claims: list[dict], means: dict) -> list[dict]:
    """Each claim with its tests (mean difference, 95 % interval, p, Holm-adjusted p) and its verdict."""
    from uuv_planner.evaluation.stats import holm, paired_difference

    eps_grid = sorted({e for _m, e, _k in means})
    rows = []
    for claim in claims:
        tests = _tests(claim, means, eps_grid)
        for t in tests:
            t.update(paired_difference(t.pop("ours"), t.pop("other"), alternative=t["alternative"]))
        rows.append({"claim": claim, "tests": tests})
    family = [t for r in rows for t in r["tests"]]
    for t, adjusted in zip(family, holm([t["p"] for t in family])):
        t["p_holm"] = float(adjusted)
    for r in rows:
        kind, tests = r["claim"]["check"]["kind"], r["tests"]
        significant = [t["p_holm"] < LEVEL for t in tests]
        if kind in ("lower", "grows"):
            direction = all((t["mean"] < 0) if kind == "lower" else (t["mean"] > 0) for t in tests)
            r["verdict"] = ("reproduced" if all(significant) else "direction only" if direction
                            else "not reproduced")
        else:  # similar, flat, not-higher: the claim denies a difference
            r["verdict"] = "not reproduced" if any(significant) else "reproduced"
    return rows


#: how a difference of each metric is shown: ``(scale, unit)``, the metric's value times scale in unit
DIFFERENCE_UNITS = {"final_error_m": (1000.0, "mm"), "collision": (100.0, "pp"), "energy_ns": (1.0, "N s"),
                    "energy_n2s": (1e-6, "10⁶ N² s")}


def _difference(t: dict, metric: str) -> str:
    scale, unit = DIFFERENCE_UNITS[metric]
    return (f"{scale * t['mean']:+.3g} [{scale * t['low']:+.3g}, {scale * t['high']:+.3g}] {unit}, "
            f"p {t['p']:.2g} (Holm {t['p_holm']:.2g})")


def _deciding(r: dict) -> dict:
    """The test that decides a claim: the least significant for a claim of a difference, else the most."""
    tests = r["tests"]
    if r["claim"]["check"]["kind"] in ("lower", "grows"):
        return max(tests, key=lambda t: t["p_holm"])
    return min(tests, key=lambda t: t["p_holm"])


def markdown(by_setup: dict[str, list[dict]]) -> str:
    """One line per claim: the sentence, what was tested, and under each setup (a profile's
    campaign: ``name -> verdicts``) the deciding test's figures and the verdict."""
    names = list(by_setup)
    first = by_setup[names[0]]
    columns = ["claim (§4.3)", "tested, paired by location"]
    for name in names:
        columns += [f"{name}: deciding test, difference [95 %], p", name]
    lines = ["| " + " | ".join(columns) + " |", "|" + "---|" * len(columns)]
    for i, r in enumerate(first):
        check = r["claim"]["check"]
        tested = f"{check['metric']}: {len(r['tests'])} test{'s' if len(r['tests']) > 1 else ''} ({check['kind']})"
        cells = [f"*{r['claim']['sentence']}*", tested]
        for name in names:
            row = by_setup[name][i]
            worst = _deciding(row)
            cells += [f"{worst['what']}: {_difference(worst, check['metric'])}", f"**{row['verdict']}**"]
        lines.append("| " + " | ".join(cells) + " |")
    family = sum(len(r["tests"]) for r in first)
    return "\n".join(lines + [
        "", f"Each test is a paired t-test over the locations' means; a setup's {family} tests form one family, "
        f"Holm-adjusted, read at {100 * LEVEL:g} %. The deciding test is the least significant one for a claim "
        "that a difference exists, the most significant for a claim that none does. The checks are in "
        "`docs/data/claims.yaml`, the rules in `tools/claims.py`."])


def main(argv=None) -> int:
    args = sys.argv[1:] if argv is None else argv
    if not args:
        print("usage: python tools/claims.py [NAME=]RESULTS_CSV ... (campaigns' results.csv or .csv.gz; NAME "
              "heads its columns)", file=sys.stderr)
        return 2
    claims = load_claims()
    setups = {}
    for k, arg in enumerate(args):
        name, _, path = arg.rpartition("=")
        setups[name or f"run {k + 1}"] = verdicts(claims, location_means(Path(path)))
    print(markdown(setups))
    return 0


if __name__ == "__main__":
    sys.exit(main())
