#!/usr/bin/env python3
"""Do the SAA's samples pay for two threads? Their rollouts mapped ``serial`` against ``thread``.

The SAA's rows are a sum over its N samples of one function of a sample's closed-loop rollout
(``SaaTranscription.sample_terms``); the NLP calls it N times, one after the other. Here it is
mapped over the N samples of a real first solve (scenario 34 at eps 0.2, its parameters and its
starting guess), with CasADi's ``map(N, "serial")`` and ``map(N, "thread", 2)``, and timed: the
rows (one forward evaluation) and their Jacobian in the feedforward (reverse mode, as the NLP
takes it). Both are CasADi's interpreter (a ``thread`` map does not survive C code generation), so
the figure is a ratio between two maps, measured alternately, each the least of ``--repeat``
calls. Each is measured alone and beside ``--busy`` busy processes (two stand for a 2-worker
campaign on this 2-core machine). Beside them, what a certification round costs: one numpy
validation of 2 000 plants, its draw, and the compiled rows' cost per sample and step, and one
plant's compiled closed-loop rollout per step, against numpy's batch per plant and step.

Writes one JSON file (``--out``, default docs/data/thread_map.json) that ``tools/make_docs.py``
renders in docs/planner.md.

    python tools/thread_map.py
"""
from __future__ import annotations

import argparse
import multiprocessing
import sys
from pathlib import Path

import casadi as ca
import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "scripts"))

from bench import timed as bench_timed, write_result  # noqa: E402


def _busy(stop) -> None:
    while not stop.is_set():
        sum(i * i for i in range(10_000))


def sample_arguments(n: int):
    """One sample's function, the mapped arguments of scenario 34's first solve at N = ``n``, and
    the index of the feedforward ``U_steps`` among them (the input whose Jacobian the NLP takes)."""
    from uuv_planner.planner import Planner
    from uuv_planner.saa import SaaConfig
    from uuv_sim.scenario import generate

    scenario = generate(34)
    planner = Planner(scenario, SaaConfig(n_samples=n, compile=False), 0.2, np.random.default_rng(1))
    planner.plan(scenario.initial_state(), 0.0, warm=False)
    problem = planner.problem
    start = problem.nlp_start(planner.solved_request)
    p = np.asarray(start.p, dtype=float).ravel()
    blocks, offset = {}, 0
    for name, shape in problem.transcription.parameters:
        size = shape[0] * shape[1]
        blocks[name] = p[offset:offset + size].reshape(shape, order="F")
        offset += size
    u_steps, x_nom, *_ = (np.asarray(a) for a in problem.transcription.report(start.w0, p))
    x0 = blocks["x0"]
    if "integral0" in blocks:
        x0 = np.vstack([x0, blocks["integral0"]])
    args = [x0, np.hstack([blocks["x0"], x_nom[:, :-1]]), u_steps, blocks["xi"], blocks["dW"], blocks["nz"],
            blocks["obs"], blocks["dt"]]
    if problem.transcription.water:
        args += [blocks["env"], blocks["t_s"]]
    return problem.transcription.sample_terms, args + [blocks["active"], blocks["y_d"]], 2


def timed(function, args, repeat: int) -> float:
    """The least of ``repeat`` calls of ``function(*args)`` [s]."""
    return min(bench_timed(lambda: function(*args), repeat))


def measure(n: int, repeat: int) -> dict:
    sample_terms, args, u_index = sample_arguments(n)
    maps = {}
    for mode in ("serial", "thread"):
        mapped = sample_terms.map(n, mode, 2) if mode == "thread" else sample_terms.map(n, "serial")
        symbols = [ca.MX.sym(f"a{i}", *np.atleast_2d(a).shape) for i, a in enumerate(args)]
        outs = mapped(*symbols)
        rows = ca.vertcat(*(ca.vec(o) for o in outs[:2]))  # each sample's energy and collision sup
        forward = ca.Function(f"rows_{mode}", symbols, [rows])
        jacobian = ca.Function(f"jac_{mode}", symbols, [ca.jacobian(rows, symbols[u_index])],
                               {"ad_weight": 1.0, "ad_weight_sp": 1.0})
        maps[mode] = (forward, jacobian)
    values = [np.atleast_2d(a) for a in args]
    same = np.allclose(np.asarray(maps["serial"][0](*values)), np.asarray(maps["thread"][0](*values)))
    out = {"rows_equal": bool(same)}
    for what, index in (("rows", 0), ("jacobian", 1)):
        times = {"serial": float("inf"), "thread": float("inf")}
        for rep in range(2):  # alternately
            for mode in (("serial", "thread") if rep == 0 else ("thread", "serial")):
                times[mode] = min(times[mode], timed(maps[mode][index], values, repeat))
        out[f"{what}_serial_s"], out[f"{what}_thread_s"] = times["serial"], times["thread"]
        out[f"{what}_speedup"] = times["serial"] / times["thread"]
    return out


def validation_costs(repeat: int) -> dict:
    """A certification round's parts on scenario 34's replan at 1 s (N = 10, compiled): one validation of
    2 000 plants, its draw of them, and the compiled rows' cost per sample against numpy's per plant."""
    from uuv_planner.planner import Planner
    from uuv_planner.saa import SaaConfig, draw_samples
    from uuv_sim.scenario import generate

    scenario = generate(34)
    planner = Planner(scenario, SaaConfig(), 0.2, np.random.default_rng(1))
    first = planner.plan(scenario.initial_state(), 0.0, warm=False)
    again = planner.plan(first.plan.nominal[20], 1.0, warm=True, measured=True)
    steps = again.plan.steps
    validation = timed(lambda: planner.validate(again, np.random.default_rng(0), 2000), (), repeat)
    draw = timed(lambda: draw_samples(np.random.default_rng(0), 2000, 0.2, planner.obstacles, steps, 0.05,
                                      planner.noise), (), repeat)
    problem = planner.problem
    start = problem.nlp_start(planner.solved_request)
    rows = timed(problem._rows_at, (start.w0, start.p), repeat)
    return {"steps": steps, "plants": 2000, "validation_s": validation, "draw_s": draw,
            "numpy_per_plant_step_s": validation / 2000 / steps,
            "compiled_rows_per_sample_step_s": rows / problem.config.n_samples / problem.steps_cap,
            "compiled_rollout_per_plant_step_s": compiled_rollout(planner, again.plan, repeat)}


def compiled_rollout(planner, plan, repeat: int, plants: int = 100) -> float:
    """One plant's closed loop compiled: the problem's own ``sample_trajectory`` (one sample's rollout
    over the built horizon, the steps past the plan frozen with dt = 0) in C, called through ctypes
    holding the GIL, plant by plant; its cost per plant and flown step [s]. The alternative to
    numpy's batch for validation."""
    from uuv_planner.saa import draw_samples
    from uuv_sim.codegen import NativeFunction

    problem = planner.problem
    rollout = NativeFunction(problem.transcription.sample_trajectory)
    S, steps = problem.steps_cap, plan.steps
    fresh = draw_samples(np.random.default_rng(0), plants, 0.2, planner.obstacles, steps, 0.05, planner.noise)

    def padded(values, rows):  # (steps, rows) or (steps, rows, n) -> (rows, S) / (S, rows, n), zero past the plan
        out = np.zeros((S, *np.shape(values)[1:]))
        out[:steps] = np.asarray(values)[:steps]
        return out.T if out.ndim == 2 else out

    x0 = np.zeros(rollout.fn.size1_in(0))
    x0[:12] = plan.nominal[0]
    nominal, inputs = padded(plan.nominal, 12), padded(plan.u, 4)
    dt = padded(np.full((steps, 1), plan.dt_s), 1)
    dW, nz = padded(fresh.process, 4), padded(fresh.sensing, 8)
    xi, obstacles = fresh.models.xi(), fresh.models.obstacles.reshape(plants, -1).T

    def all_plants():
        for j in range(plants):
            rollout(x0, nominal, inputs, xi[:, j], dW[:, :, j].T, nz[:, :, j].T, obstacles[:, j], dt)

    return timed(all_plants, (), repeat) / plants / steps


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--samples", default="10,50", help="comma-separated N")
    ap.add_argument("--repeat", type=int, default=5)
    ap.add_argument("--busy", type=int, default=2, help="busy processes of the loaded measurement")
    ap.add_argument("--out", type=Path, default=ROOT / "docs" / "data" / "thread_map.json")
    args = ap.parse_args()
    results = {}
    costs = validation_costs(args.repeat)
    print(costs, flush=True)
    for n in (int(s) for s in args.samples.split(",")):
        results[f"n{n}_alone"] = measure(n, args.repeat)
        stop = multiprocessing.Event()
        workers = [multiprocessing.Process(target=_busy, args=(stop,), daemon=True) for _ in range(args.busy)]
        for w in workers:
            w.start()
        try:
            results[f"n{n}_loaded"] = measure(n, args.repeat)
        finally:
            stop.set()
            for w in workers:
                w.join()
        print(n, results[f"n{n}_alone"], results[f"n{n}_loaded"], flush=True)
    write_result(args.out, {"busy_processes": args.busy, "repeat": args.repeat, "cases": results,
                            "validation": costs},
                 "tools/thread_map.py")
    return 0


if __name__ == "__main__":
    sys.exit(main())
