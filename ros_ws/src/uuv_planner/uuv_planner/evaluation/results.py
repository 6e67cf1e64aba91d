"""A campaign's per-plant results: ``results.csv``, one row per plant, and its reader.

:func:`write_results` writes it from a campaign's cells (``aggregate`` does, beside the summary);
:func:`read_results` reads it back, plain or gzipped, into arrays by ``(method, eps)``, from which
every committed campaign table and the claims' verdicts are recomputed (``tools/make_docs.py``,
``tools/claims.py``). The committed copies are gzipped CSV, not Parquet: a campaign is at most a few
tens of thousands of rows, gzip keeps them to about a megabyte, and any tool reads them without a
columnar library (``gzip_copy`` writes them byte-reproducibly).

Columns: ``method, eps, location, model``, the metrics (``final_error_m, collision, energy_ns,
energy_n2s, min_clearance_m``), and the cell's ``plan_status`` and ``plan_retry`` (empty for a
method that solves no problem; the same on every plant of a cell).
"""
from __future__ import annotations

import csv
import gzip
import shutil
from dataclasses import dataclass
from pathlib import Path

import numpy as np

METRICS = ("final_error_m", "collision", "energy_ns", "energy_n2s")  # energy both ways: the authors' and the paper's
PER_PLANT = (*METRICS, "min_clearance_m")
COLUMNS = ("method", "eps", "location", "model", *PER_PLANT, "plan_status", "plan_retry")


def write_results(path: str | Path, cells: dict) -> None:
    """``cells``: ``(method, eps, location) -> cell`` (``run_cell``'s dict); rows by eps, location and
    method, the methods in the order ``cells`` first names them (the campaign's)."""
    order = {m: i for i, m in enumerate(dict.fromkeys(m for m, _e, _loc in cells))}
    with open(path, "w", newline="") as fh:
        writer = csv.writer(fh)
        writer.writerow(COLUMNS)
        for (m, e, loc), cell in sorted(cells.items(), key=lambda kv: (kv[0][1], kv[0][2], order[kv[0][0]])):
            status, retry = cell.get("plan_status", ""), cell.get("plan_retry", "")
            for j in range(cell["models"]):
                writer.writerow([m, e, loc, j, *(cell[metric][j] for metric in PER_PLANT), status, retry])


def gzip_copy(source: str | Path, target: str | Path) -> None:
    """``source`` gzipped to ``target``, the same bytes for the same data (no time stamp, no name)."""
    with open(source, "rb") as src, open(target, "wb") as raw, \
            gzip.GzipFile(filename="", fileobj=raw, mode="wb", mtime=0) as dst:
        shutil.copyfileobj(src, dst)


@dataclass(frozen=True)
class Results:
    """Per-plant results by ``(method, eps)``.

    Attributes:
        methods: in the order of their first row; eps: ascending.
        values: ``(method, eps, metric) -> (locations, plants)`` array.
        plan_status: ``(method, eps) -> (locations,)`` each location's solve status (``""``: none).
        plan_retry: ``(method, eps) -> (locations,)`` what its retry ended as (``""``: no retry).
    """

    methods: tuple[str, ...]
    eps: tuple[float, ...]
    values: dict
    plan_status: dict
    plan_retry: dict

    @property
    def locations(self) -> int:
        return next(iter(self.values.values())).shape[0]

    @property
    def plants(self) -> int:
        """Plants per location."""
        return next(iter(self.values.values())).shape[1]

    def location_means(self) -> dict:
        """``(method, eps, metric) -> (locations,)``: each location's mean over its plants (the paper's unit)."""
        return {key: v.mean(axis=1) for key, v in self.values.items()}

    def infeasible_rate(self, method: str, eps: float) -> float | None:
        """The share of locations whose solve ended infeasible; ``None`` for a method that solves none."""
        status = self.plan_status[(method, eps)]
        return None if np.all(status == "") else float(np.mean(status != "feasible"))

    def retries(self, method: str, eps: float) -> int:
        return int(np.sum(self.plan_retry[(method, eps)] != ""))


def read_results(path: str | Path) -> Results:
    """The results of ``path`` (``results.csv`` or ``.csv.gz``); a ``ValueError`` naming the file when a
    column is missing, a value is not a number or the cells are not a full grid."""
    path = Path(path)
    opener = gzip.open if path.suffix == ".gz" else open
    rows: dict = {}
    status: dict = {}
    with opener(path, "rt", newline="") as fh:
        reader = csv.DictReader(fh)
        missing = set(COLUMNS[:-2]) - set(reader.fieldnames or ())
        if missing:
            raise ValueError(f"{path}: no column {', '.join(sorted(missing))}")
        try:
            for r in reader:
                key = (r["method"], float(r["eps"]))
                loc, model = int(r["location"]), int(r["model"])
                rows.setdefault(key, {})[(loc, model)] = [float(r[m]) for m in PER_PLANT]
                status.setdefault(key, {})[loc] = (r.get("plan_status") or "", r.get("plan_retry") or "")
        except (TypeError, ValueError) as exc:
            raise ValueError(f"{path}, line {reader.line_num}: {exc}") from None
    if not rows:
        raise ValueError(f"{path}: no rows")
    methods = tuple(dict.fromkeys(m for m, _ in rows))
    eps = tuple(sorted({e for _, e in rows}))
    values, plan_status, plan_retry = {}, {}, {}
    for key, plants in rows.items():
        locations = 1 + max(loc for loc, _ in plants)
        models = 1 + max(j for _, j in plants)
        if len(plants) != locations * models:
            raise ValueError(f"{path}: {key[0]} at eps {key[1]:g} is not {locations} locations x {models} plants")
        grid = np.empty((locations, models, len(PER_PLANT)))
        for (loc, j), v in plants.items():
            grid[loc, j] = v
        for i, metric in enumerate(PER_PLANT):
            values[(*key, metric)] = grid[:, :, i]
        plan_status[key] = np.array([status[key][loc][0] for loc in range(locations)])
        plan_retry[key] = np.array([status[key][loc][1] for loc in range(locations)])
    if len({v.shape for v in values.values()}) != 1 or len(values) != len(methods) * len(eps) * len(PER_PLANT):
        raise ValueError(f"{path}: every method needs the same locations and plants at every eps")
    return Results(methods, eps, values, plan_status, plan_retry)


def paired_comparison(results: Results, reference: str | None = None, metrics=METRICS) -> list[dict]:
    """Every other method against ``reference`` (default RA-SAA+FB) at every eps and metric, paired by
    location: ``other - reference``'s mean, its two-sided 95 % t interval, the paired t's p and the
    Wilcoxon signed-rank p, each Holm-adjusted over the whole family (the table's tests).

    One dict per test: ``method, eps, metric, mean, low, high, p, p_holm, p_wilcoxon, p_wilcoxon_holm``.
    """
    from .stats import REFERENCE, paired_family

    reference = REFERENCE if reference is None else reference
    if reference not in results.methods:
        raise ValueError(f"the results hold no {reference!r} to compare against (methods: {results.methods})")
    means = results.location_means()
    keys = [(m, e, metric) for e in results.eps for m in results.methods if m != reference for metric in metrics]
    tests = paired_family([(means[key], means[(reference, key[1], key[2])]) for key in keys])
    return [{"method": m, "eps": e, "metric": metric, **test} for (m, e, metric), test in zip(keys, tests)]


def collision_intervals(results: Results, rng: np.random.Generator, confidence: float = 0.95,
                        resamples: int = 10_000) -> list[dict]:
    """Each method's collision rate at each eps with its exact (Clopper–Pearson) interval over the
    plants and its bootstrap interval over locations (collisions cluster by location): one dict per
    (method, eps) with ``collided, plants, rate, exact: (low, high), clustered: (low, high)``."""
    from .stats import clopper_pearson, clustered_rate_interval

    out = []
    for e in results.eps:
        for m in results.methods:
            collided = results.values[(m, e, "collision")] > 0.5  # (locations, plants)
            events, trials = collided.sum(axis=1), np.full(collided.shape[0], collided.shape[1])
            exact = clopper_pearson(int(events.sum()), int(trials.sum()), confidence)
            clustered = clustered_rate_interval(events, trials, rng, confidence, resamples)
            out.append({"method": m, "eps": e, "collided": int(events.sum()), "plants": int(trials.sum()),
                        "rate": exact.estimate, "exact": (exact.low, exact.high),
                        "clustered": (clustered.low, clustered.high)})
    return out
