"""Figures of runs and campaigns (headless Agg)."""
from __future__ import annotations

import numpy as np

from uuv_sim.model import output_map
from uuv_sim.plotting import _pyplot, draw_scene, finish_axes, save
from uuv_sim.scenario import Scenario

from ..methods import DEFAULT_PROFILE, label
from .score import missions_of, true_obstacles_of


def mission_figure(path: str, run, title: str) -> None:
    """Path with plans, and the time series of depth, inputs and planner solve times."""
    plt = _pyplot()
    legs = missions_of(run)
    scenario = legs[0].scenario
    target_y = legs[-1].scenario.target_y
    fig = plt.figure(figsize=(12, 6.4), dpi=110)
    ax = fig.add_subplot(1, 2, 1)
    try:
        truth = true_obstacles_of(run)
    except ValueError:
        truth = np.zeros((0, 3))  # a bag without the simulator's truth still shows what was planned
    draw_scene(ax, scenario, true_obstacles=truth)
    for leg in legs[1:]:
        ax.plot(*leg.scenario.target_y[:2], "*", color="tab:red", ms=11,
                label=f"goal of leg {leg.leg}" if leg.leg == 1 else None)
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
    for v, c in zip(target_y, ("C0", "C1", "C2")):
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
    certified = [(tt, float(v["certified_collision_bound"]), v["certification"]) for tt, _m, v in run.planner
                 if "certified_collision_bound" in v and "certification" in v]
    if certified:  # the certified P(collision) bound of each replan, beside its solve time
        ax5 = ax4.twinx()
        tt, bound, status = zip(*certified)
        ax5.plot(tt, bound, "k.", ms=5, label="certified P(collision) bound")
        for t_k, b_k, s_k in certified:
            if s_k != "certified":
                ax5.plot(t_k, b_k, "x", color="tab:red", ms=7)
        ax5.set_ylim(0.0, max(0.03, 1.2 * max(bound)))
        ax5.set_ylabel("bound [1]")
        ax5.legend(fontsize=7, loc="upper right")
    fig.tight_layout()
    save(fig, path)
    plt.close(fig)


PANELS = (("final_error_m", "Final position error [m]"), ("collision", "Collision rate"),
          ("energy_ns", "Energy ∫|f| dt [N s] (authors' figure)"), ("energy_n2s", "Energy ∫|f|² dt [N² s] (paper's text)"))


def _significance_bars(ax, groups: list, methods, metric: str, profile: str = DEFAULT_PROFILE) -> None:
    """Bars of ``metric`` per method in each group of summary rows (``groups[g][m]``: method ``m``'s row
    in group ``g``), upper std whiskers only (a rate or an energy is never negative, as in the paper),
    and * over a bar where RA-SAA+FB is significantly better than that method."""
    width = 0.8 / len(methods)
    for i, m in enumerate(methods):
        rows = [group[m] for group in groups]
        x = np.arange(len(groups)) + (i - (len(methods) - 1) / 2) * width
        mean = np.array([r[f"{metric}_mean"] for r in rows])
        std = np.array([r[f"{metric}_std"] for r in rows])
        ax.bar(x, mean, width, yerr=[np.zeros_like(std), std], capsize=2, label=label(m, profile), color=f"C{i}")
        for xi, r, top in zip(x, rows, mean + std):
            if r.get(f"{metric}_significant"):
                ax.text(xi, top * 1.02 + 1e-9, "*", ha="center", va="bottom", fontsize=12)
    ax.set_xticks(np.arange(len(groups)))
    ax.grid(axis="y", alpha=0.3)


def result_figure(path: str, summary: dict) -> None:
    """The paper's Fig. "result": grouped bars per metric vs eps, std whiskers, * where significant."""
    plt = _pyplot()
    rows = summary["rows"]
    eps_list = summary["config"]["eps"]
    methods = summary["config"]["methods"]
    profile = summary["config"].get("profile", DEFAULT_PROFILE)
    fig, axes = plt.subplots(1, len(PANELS) + 1, figsize=(4.3 * (len(PANELS) + 1), 4.2), dpi=110)
    width = 0.8 / len(methods)
    by_eps = [{r["method"]: r for r in rows if r["eps"] == e} for e in eps_list]
    for ax, (metric, title) in zip(axes, PANELS):
        _significance_bars(ax, by_eps, methods, metric, profile)
        ax.set_xticklabels([f"{e:g}" for e in eps_list])
        ax.set_xlabel("uncertainty ε")
        ax.set_title(title, fontsize=10)
    ax = axes[-1]  # the paper explains RA-SAA's degradation by infeasibility: the share of infeasible solves
    for i, m in enumerate(methods):
        rates = [next(r for r in rows if r["method"] == m and r["eps"] == e).get("infeasible_rate") for e in eps_list]
        if all(v is not None for v in rates):
            x = np.arange(len(eps_list)) + (i - (len(methods) - 1) / 2) * width
            ax.bar(x, rates, width, label=label(m, profile), color=f"C{i}")
    ax.set_xticks(np.arange(len(eps_list)))
    ax.set_xticklabels([f"{e:g}" for e in eps_list])
    ax.set_xlabel("uncertainty ε")
    ax.set_title("Infeasible solves (methods that solve one)", fontsize=10)
    ax.set_ylim(0.0, 1.0)
    ax.grid(axis="y", alpha=0.3)
    axes[0].legend(fontsize=8)
    fig.suptitle("* : RA-SAA+FB significantly lower (one-sided t-test, 5 %)", fontsize=9, y=0.995)
    fig.tight_layout()
    save(fig, path)
    plt.close(fig)


def water_figure(path: str, summaries: dict) -> None:
    """Where each method breaks in water: final error and collision rate per method over the campaign's
    (current, waves) grid, one group of bars per water, at the largest eps; ``summaries`` maps
    ``(current_m_s, waves_m)`` to a campaign summary (:func:`uuv_planner.evaluation.campaign.aggregate`)."""
    plt = _pyplot()
    waters = sorted(summaries)
    first = summaries[waters[0]]
    methods, e = first["config"]["methods"], max(first["config"]["eps"])
    fig, axes = plt.subplots(1, 2, figsize=(11, 4.2), dpi=110)
    by_water = [{r["method"]: r for r in summaries[w]["rows"] if r["eps"] == e} for w in waters]
    for ax, (metric, title) in zip(axes, (("final_error_m", "final error [m]"), ("collision", "collision rate"))):
        _significance_bars(ax, by_water, methods, metric)
        ax.set_xticklabels([f"{c:g} m/s\n{w:g} m" for c, w in waters])
        ax.set_xlabel("surface current / wave amplitude")
        ax.set_title(f"{title}, eps {e:g}", fontsize=10)
    axes[0].legend(fontsize=8)
    fig.suptitle("currents and waves: * where RA-SAA+FB is significantly better (one-sided t-test, 5 %)",
                 fontsize=10)
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)


def trajectory_panel_figure(path: str, scenario: Scenario, cells: dict, true_obstacles: np.ndarray,
                            title: str, profile: str = DEFAULT_PROFILE) -> None:
    """The paper's Fig. "trajectory": 2x2 panels of one location, sampled plants of each method."""
    from uuv_sim.plotting import draw_paths

    plt = _pyplot()
    fig, axes = plt.subplots(2, 2, figsize=(11, 9), dpi=110)
    for ax, (method, cell) in zip(axes.ravel(), cells.items()):
        draw_scene(ax, scenario, true_obstacles=true_obstacles)
        draw_paths(ax, np.asarray(cell["paths_y"]), label="sampled plants")
        collided = np.mean(cell["collision"])
        finish_axes(ax, f"{label(method, profile)}: mean error {np.mean(cell['final_error_m']):.2f} m, "
                        f"collisions {collided:.0%}")
    fig.suptitle(title, fontsize=11)
    fig.tight_layout()
    save(fig, path)
    plt.close(fig)


def campaign3d_figure(path: str, cells: dict, eps: float) -> None:
    """The 3D campaign's result (:func:`~uuv_planner.evaluation.campaign3d.run_campaign_3d`'s ``cells``): per
    method the mean over the locations of the final error and the energy with their std, the pooled collision
    rate with its 95 % Clopper–Pearson interval, and * where RA-SAA+FB is significantly lower (paired by
    location, one-sided t-test, 5 %)."""
    from ..methods import DEFAULT
    from .stats import clopper_pearson, paired_difference

    plt = _pyplot()
    methods = list(cells)
    by_location = {m: {metric: np.array([np.mean(c[metric]) for c in sorted(cells[m], key=lambda c: c["location"])])
                       for metric in ("final_error_m", "collision", "energy_ns")} for m in methods}
    fig, axes = plt.subplots(1, 3, figsize=(13, 4.2), dpi=110)
    panels = (("final_error_m", "final position error [m]"), ("collision", "collision rate"),
              ("energy_ns", "energy ∫|f| dt [N s]"))
    for ax, (metric, title) in zip(axes, panels):
        for i, m in enumerate(methods):
            values = by_location[m][metric]
            if metric == "collision":
                hits = np.concatenate([c["collision"] for c in cells[m]]).astype(int)
                rate = clopper_pearson(int(hits.sum()), int(hits.size))
                height, err = rate.estimate, [[rate.estimate - rate.low], [rate.high - rate.estimate]]
            else:
                height, err = float(values.mean()), [[0.0], [float(values.std())]]
            ax.bar(i, height, 0.7, yerr=err, capsize=3, color=f"C{i}", label=label(m))
            if m != DEFAULT and DEFAULT in by_location and len(values) > 1:
                test = paired_difference(by_location[DEFAULT][metric], values, alternative="less")
                if test["p"] < 0.05:
                    ax.text(i, height + err[1][0] + 1e-9, "*", ha="center", va="bottom", fontsize=12)
        ax.set_xticks(range(len(methods)))
        ax.set_xticklabels([label(m) for m in methods], rotation=20, fontsize=8)
        ax.set_title(title, fontsize=10)
        ax.grid(axis="y", alpha=0.3)
    locations = len(next(iter(cells.values()))) if cells else 0
    fig.suptitle(f"3D: {locations} lifted locations at ε {eps:g}; * RA-SAA+FB significantly lower (paired by "
                 "location, one-sided t-test, 5 %)", fontsize=9)
    fig.tight_layout()
    save(fig, path)
    plt.close(fig)
