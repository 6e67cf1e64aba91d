"""One controller interface for every method, batched over sampled plants.

``reset(scenario, n)`` does the offline part (planning, path search) for a
scenario and ``n`` plants; ``command(k, t_s, x)`` maps the measured states of
all plants ``(n, 12)`` at control step ``k`` to inputs ``(n, 4)`` [N]. The
Monte Carlo (``evaluation.campaign``) runs every method through this.

A controller that reacts to what it sees of the obstacle also has
``observe_obstacles(estimate, fraction)``: before each command, the campaign hands it
each plant's current estimate ``(n, K, 3)``, the simulator's perception model
(:func:`uuv_sim.simulation.perceived_obstacles`: the prior's error shrinks as
the UUV approaches), as in the authors' experiment, and ``fraction (n,)``, the
share of the prior's error and uncertainty left (1: nothing seen yet).
RA-SAA(+FB) plans once at the start, on the prior, as in the paper; its
online variant replans on the estimate.
"""
from __future__ import annotations

from typing import Protocol

import numpy as np

from uuv_sim.scenario import Scenario


class Controller(Protocol):
    name: str
    offline_time_s: float  # wall time of the offline part of the last reset
    online_time_s: float  # wall time spent in command() since the last reset

    def reset(self, scenario: Scenario, n: int, rng: np.random.Generator) -> None: ...

    def command(self, k: int, t_s: float, x: np.ndarray) -> np.ndarray: ...
