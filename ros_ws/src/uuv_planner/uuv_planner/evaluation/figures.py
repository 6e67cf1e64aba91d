"""Figures of runs and campaigns (headless Agg)."""
from __future__ import annotations

import numpy as np

from uuv_sim.model import output_map
from uuv_sim.plotting import _pyplot, draw_scene, finish_axes, save
from uuv_sim.scenario import Scenario


def scenario_from_mission(info: dict) -> Scenario:
    return Scenario(tuple(info["start_y"]), tuple(info["target_y"]), float(info["t_f_s"]),
                    tuple(tuple(o) for o in info["obstacles_prior"]))


def mission_figure(path: str, run, title: str) -> None:
    """Path with plans, and the time series of depth, inputs and planner solve times."""
    plt = _pyplot()
    info = run.mission
    scenario = scenario_from_mission(info)
    fig = plt.figure(figsize=(12, 6.4), dpi=110)
    ax = fig.add_subplot(1, 2, 1)
    draw_scene(ax, scenario, true_obstacles=np.array(info["obstacles_true"]))
    for k, plan in enumerate(run.plans):
        y = output_map(plan.nominal)
        ax.plot(y[:, 0], y[:, 1], "--", color="0.55", lw=0.8, label="plans (nominal)" if k == 0 else None)
    y = output_map(run.truth)
    ax.plot(y[:, 0], y[:, 1], color="tab:blue", lw=1.8, label="UUV (true)")
    ax.plot(y[::100, 2], np.zeros_like(y[::100, 2]), "x", color="tab:blue", ms=4, label="USV")
    finish_axes(ax, title)
    ax.legend(fontsize=8, loc="best")
    t = run.truth_t
    ax2 = fig.add_subplot(3, 2, 2)
    ax2.plot(t, y[:, 0], label="x")
    ax2.plot(t, y[:, 1], label="d")
    ax2.plot(t, y[:, 2], label="X")
    for v, c in zip(info["target_y"], ("C0", "C1", "C2")):
        ax2.axhline(v, color=c, ls=":", lw=0.8)
    ax2.set_ylabel("[m]")
    ax2.legend(fontsize=7, ncol=3)
    ax2.grid(alpha=0.3)
    ax3 = fig.add_subplot(3, 2, 4, sharex=ax2)
    if len(run.command_t):
        for j, name in enumerate(("u_theta", "u_r", "u_l", "u_X")):
            ax3.plot(run.command_t, run.commands[:, j], lw=0.7, label=name)
    ax3.set_ylabel("command [N]")
    ax3.legend(fontsize=7, ncol=4)
    ax3.grid(alpha=0.3)
    ax4 = fig.add_subplot(3, 2, 6, sharex=ax2)
    ticks = [(tt, float(v["solve_time_s"]), v.get("status", "")) for tt, _m, v in run.planner if "solve_time_s" in v]
    if ticks:
        tt, st, status = zip(*ticks)
        colors = ["tab:green" if s == "feasible" else "tab:red" for s in status]
        ax4.bar(tt, st, width=0.3, color=colors)
    ax4.set_ylabel("solve [s]")
    ax4.set_xlabel("simulated time [s]")
    ax4.grid(alpha=0.3)
    fig.tight_layout()
    save(fig, path)
    plt.close(fig)
