"""RA-SAA(+FB) as a controller: plan once offline (t = 0), then track.

As in the paper's experiment: one SAA solve from the start over the whole
horizon with the expected obstacle, then the plan is applied open loop
(RA-SAA, K = 0) or tracked by the saturated PD law (RA-SAA+FB).
"""
from __future__ import annotations

import time

import numpy as np

from uuv_feedback.law import FeedbackGains, FeedbackLaw, IntegratingLaw
from uuv_feedback.tracker import StationKeeper
from uuv_sim.model import ModelParams
from uuv_sim.scenario import Scenario

from ..planner import Planner
from ..saa import SaaConfig


class RaSaa:
    """``gains``: the feedback's gains, in the plan's closed-loop samples and in tracking (zero: RA-SAA)."""

    def __init__(self, gains: FeedbackGains = FeedbackGains(), eps: float = 0.2, config: SaaConfig | None = None,
                 params: ModelParams = ModelParams(), name: str = "ra-saa-fb"):
        self.config = SaaConfig(gains=gains) if config is None else config
        gains = self.config.gains
        self.name = name  # the registry's name of this method
        self.eps = eps
        self.params = params
        self.law = FeedbackLaw(gains, params)
        self.offline_time_s = 0.0
        self.online_time_s = 0.0
        self.result = None

    def reset(self, scenario: Scenario, n: int, rng: np.random.Generator) -> None:
        t0 = time.perf_counter()
        planner = Planner(scenario, self.config, self.eps, rng, self.params)
        self.result = planner.plan(scenario.initial_state(self.params), 0.0, warm=False)
        self.plan = self.result.plan
        self.hold = scenario.initial_state(self.params)  # the start, at rest
        self.t_f_s = scenario.t_f_s
        self.target_y = scenario.target_y
        self.keeper = StationKeeper(self.config.gains, self.params)  # after t_f, as the feedback node does
        self.tracking = IntegratingLaw(self.law)  # each plant's F_I, as the feedback node keeps it
        self._holding = False
        self.offline_time_s = time.perf_counter() - t0
        self.online_time_s = 0.0

    def command(self, k: int, t_s: float, x: np.ndarray) -> np.ndarray:
        t0 = time.perf_counter()
        x = np.asarray(x, dtype=float).reshape(-1, 12)
        if self.plan is not None and t_s + 1e-9 >= self.t_f_s:  # the dwell: keep station at the target
            if not self._holding:
                self.keeper.hold(self.target_y, integral_n=self.tracking.integral_n)
                self._holding = True
            u = self.keeper.command(x, t_s)
        elif self.plan is None:  # no plan at all: hold the start (the safe fallback)
            u = self.law(self.params.gravity_trim(), np.broadcast_to(self.hold, x.shape), x)
        else:
            u_ff, x_nom = self.plan.sample(t_s)
            u = self.tracking.step(np.broadcast_to(u_ff, (x.shape[0], 4)), np.broadcast_to(x_nom, x.shape), x, t_s)
        self.online_time_s += time.perf_counter() - t0
        return u
