#!/usr/bin/env python3
"""Plant known bugs one at a time in a scratch copy of the tree and check the fast suite catches each.

Bugs of the kinds that matter (signs, lags, units, statistics, streams). Each bug is a text patch
of one line of the core; the copy's packages shadow the editable installs
through ``PYTHONPATH``, so the working tree is never touched. A bug that
no fast test (``-m "not slow"``) catches is a hole in the suite.

    .venv/bin/python tools/planted_bugs.py            # all
    .venv/bin/python tools/planted_bugs.py energy ru  # by name
"""
from __future__ import annotations

import argparse
import os
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
SRC = "ros_ws/src"
PACKAGES = ("uuv_msgs_py", "uuv_sim", "uuv_feedback", "uuv_planner")

# name: (file, old text, new text, test files that should catch it)
BUGS = {
    "radial-drag": ("uuv_sim/uuv_sim/model.py", "v_r = r_d - X_d * sin_th", "v_r = r_d + X_d * sin_th",
                    ["tests/test_physics.py"]),
    "theta-drag": ("uuv_sim/uuv_sim/model.py", "v_th = r * th_d - X_d * cos_th", "v_th = r * th_d + X_d * cos_th",
                   ["tests/test_physics.py"]),
    "pivot-coupling": ("uuv_sim/uuv_sim/model.py", "p.m * X_dd * cos_th - 2.0", "-p.m * X_dd * cos_th - 2.0",
                       ["tests/test_physics.py"]),
    "lags-swapped": ("uuv_sim/uuv_sim/model.py", "taus = (p.T_theta, p.T_r, p.T_l, p.T_X)",
                     "taus = (p.T_theta, p.T_r, p.T_X, p.T_l)", ["tests/test_physics.py"]),
    "energy-no-dt": ("uuv_sim/uuv_sim/metrics.py", "np.sum(f2 * np.diff(times_s))", "np.sum(f2)",
                     ["tests/test_metrics_stats.py"]),
    "plan-one-ahead": ("uuv_msgs_py/uuv_msgs_py/types.py", "return self.u[k].copy(), (1.0 - w)",
                       "return self.u[min(k + 1, self.steps - 1)].copy(), (1.0 - w)", ["tests/test_feedback.py"]),
    "sensing-off": ("uuv_sim/uuv_sim/uncertainty.py", "sensing_std: float = 0.2", "sensing_std: float = 0.0",
                    ["tests/test_simulation.py"]),
    "stale-effort": ("uuv_msgs_py/uuv_msgs_py/runner.py",
                     "publisher.publish(convert.command_to_msg(u, t))",
                     "prev, node._prev_u = getattr(node, '_prev_u', u), u\n"
                     "    publisher.publish(convert.command_to_msg(prev, t))",
                     ["tests/test_nodes.py"]),
    "clearance-sign": ("uuv_sim/uuv_sim/metrics.py",
                       "return -signed_clearance(output_map(states)", "return signed_clearance(output_map(states)",
                       ["tests/test_metrics_stats.py"]),
    "final-error-early": ("uuv_sim/uuv_sim/metrics.py", "output_map(states[-1])",
                          "output_map(states[-2])", ["tests/test_metrics_stats.py"]),
    "ttest-swapped": ("uuv_planner/uuv_planner/evaluation/stats.py",
                      "p = one_sided_ttest(per_location[(reference, e, metric)], v)",
                      "p = one_sided_ttest(v, per_location[(reference, e, metric)])", ["tests/test_metrics_stats.py"]),
    "ttest-two-sided": ("uuv_planner/uuv_planner/evaluation/stats.py", 'alternative="less"',
                        'alternative="two-sided"', ["tests/test_metrics_stats.py"]),
    "std-ddof0": ("uuv_planner/uuv_planner/evaluation/stats.py", "v.std(ddof=1)", "v.std(ddof=0)",
                  ["tests/test_metrics_stats.py"]),
    "pooled-per-plant": ("uuv_planner/uuv_planner/evaluation/campaign.py",
                         "per_location.setdefault((m, e, metric), np.zeros(config.locations))[loc] = "
                         "float(np.mean(cell[metric]))",
                         "per_location[(m, e, metric)] = np.concatenate("
                         "[per_location.get((m, e, metric), np.zeros(0)), np.asarray(cell[metric], float)])",
                         ["tests/test_metrics_stats.py"]),
    "unfair-plants": ("uuv_planner/uuv_planner/evaluation/campaign.py",
                      "ctrl_rng = _streams(seed, location, eps)",
                      "ctrl_rng = _streams(seed + (method == 'mppi'), location, eps)",
                      ["tests/test_metrics_stats.py"]),
    "ru-alpha-dropped": ("uuv_planner/uuv_planner/saa/transcription.py", "s_j + ca.sum1(excess) / (config.alpha * N))",
                         "s_j + ca.sum1(excess) / N)", ["tests/test_planner.py"]),
    "casadi-lse": ("uuv_planner/uuv_planner/saa/transcription.py",
                   "return top + ca.log(ca.sum2(W * ca.exp(beta * (values - top)))) / beta",
                   "return top + ca.log(ca.sum2(W * ca.exp(beta * (values - top)))) / (2 * beta)",
                   ["tests/test_planner.py"]),
    "seabed-dropped": ("uuv_planner/uuv_planner/saa/transcription.py", "smooth_sup(depth_k - seabed)",
                       "smooth_sup(depth_k - seabed - 1e3)", ["tests/test_planner.py"]),
    "perception-stuck": ("uuv_sim/uuv_sim/simulation.py", "f = self.estimate_fraction()\n", "f = 1.0\n",
                         ["tests/test_simulation.py"]),
    "noise-not-added": ("uuv_sim/uuv_sim/integrate.py", "out[5] = s[5] + dW[1]", "out[5] = s[5]",
                        ["tests/test_integrate.py"]),
    "integral-error-sign": ("uuv_feedback/uuv_feedback/law.py", "error = saturate(x_nom[i] - x[i], -clip, clip, soft, ops)",
                            "error = saturate(x[i] - x_nom[i], -clip, clip, soft, ops)", ["tests/test_feedback.py"]),
    "integral-unbounded": ("uuv_feedback/uuv_feedback/law.py",
                           "out.append(saturate(integral[i] + dt_s * ki[i] * error, -bound, bound, soft, ops))",
                           "out.append(integral[i] + dt_s * ki[i] * error)", ["tests/test_feedback.py"]),
    "integral-not-in-samples": ("uuv_planner/uuv_planner/saa/transcription.py",
                                "mu = self.law.components(ca.vertsplit(u), ca.vertsplit(x_nom), seen, ops, f_i)",
                                "mu = self.law.components(ca.vertsplit(u), ca.vertsplit(x_nom), seen, ops)",
                                ["tests/test_planner.py"]),
    "rest-trim-swing-sign": ("uuv_sim/uuv_sim/model.py", "return np.stack([weight * np.sin(theta), radial_share_r",
                             "return np.stack([-weight * np.sin(theta), radial_share_r", ["tests/test_physics.py"]),
    "lag-fill-dropped": ("uuv_feedback/uuv_feedback/tracker.py",
                         "feedforward[..., 1] += self._winch_command_n - x[..., 10]",
                         "feedforward[..., 1] += 0.0 * (self._winch_command_n - x[..., 10])", ["tests/test_feedback.py"]),
    "law-derivative-sign": ("uuv_feedback/uuv_feedback/law.py", "+ kd[i] * (x_nom[N_JOINT + i] - x[N_JOINT + i])",
                            "+ kd[i] * (x[N_JOINT + i] - x_nom[N_JOINT + i])", ["tests/test_feedback.py"]),
}


def run(name: str, scratch: Path) -> tuple[bool, str]:
    rel, old, new, tests = BUGS[name]
    for pkg in PACKAGES:  # a fresh copy per bug
        target = scratch / pkg
        if target.exists():
            shutil.rmtree(target)
        shutil.copytree(ROOT / SRC / pkg / pkg, target)
    path = scratch / rel.split("/", 1)[1]
    text = path.read_text()
    if text.count(old) != 1:
        return False, f"patch does not apply ({text.count(old)} matches)"
    path.write_text(text.replace(old, new))
    env = {**os.environ, "PYTHONPATH": str(scratch)}
    proc = subprocess.run([sys.executable, "-m", "pytest", "-q", "-x", "-m", "not slow", "-p", "no:cacheprovider",
                           "-o", "addopts=", *tests], cwd=ROOT, env=env, capture_output=True, text=True, timeout=900)
    last = proc.stdout.strip().splitlines()[-1] if proc.stdout.strip() else proc.stderr[-200:]
    return proc.returncode == 1, last


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("bugs", nargs="*", help=f"names (default all): {', '.join(BUGS)}")
    args = parser.parse_args(argv)
    names = args.bugs or list(BUGS)
    unknown = [n for n in names if n not in BUGS]
    if unknown:
        parser.error(f"unknown bug(s) {unknown}; known: {', '.join(BUGS)}")
    missed = []
    with tempfile.TemporaryDirectory(prefix="planted-") as tmp:
        for name in names:
            caught, last = run(name, Path(tmp))
            print(f"{'caught' if caught else 'MISSED':7s} {name:22s} {last}", flush=True)
            if not caught:
                missed.append(name)
    print(f"{len(names) - len(missed)} of {len(names)} planted bugs caught by the fast suite")
    return 1 if missed else 0


if __name__ == "__main__":
    sys.exit(main())
