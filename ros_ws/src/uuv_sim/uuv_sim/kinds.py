"""The two model kinds, planar and 3D, as one interface the planner's problem is written against.

A :class:`ModelKind` names, for one model, what a transcription of it reads:
its sizes, one Euler–Maruyama step, its output and output velocity, its
parameter view with the sampled entries, and its collision function over the
obstacles packed as the problem's parameters. The equations stay where they are
written (:mod:`uuv_sim.model`, :mod:`uuv_sim.model3d`, :mod:`uuv_sim.scene3d`);
a kind only routes to them, so the planar kind calls exactly what the planar
problem called before kinds existed (its symbolic graph is unchanged).

Obstacles as the problem reads them, per sample (one column of the ``obs``
parameter block):

* planar: ``3 K`` entries, the rows ``(x, d, radius)``;
* 3D: ``4 K`` entries of spheres ``(x, y, d, radius)``, ``3 P`` of piles ``(x, y, radius)`` and
  three of the seabed, ``(depth, slope_x, slope_y)`` (:class:`~uuv_sim.scene3d.Seabed`; a scene
  without one is packed as a floor :data:`NO_SEABED_DEPTH_M` deep).
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Sequence

import numpy as np

from .integrate import em_step, em_step_3d
from .model import ModelParams, output, output_velocity, param_view, penetration, taut_rhs
from .model3d import ModelParams3d, output_3d, output_velocity_3d, param_view_3d, taut_rhs_3d
from .scene3d import SeabedRow, penetration_3d

#: the floor a 3D scene without a seabed is packed with [m]: far below any reachable depth
NO_SEABED_DEPTH_M = 1.0e3


@dataclass(frozen=True)
class ModelKind:
    """One model as a problem reads it (the sizes; the methods route to the model's equations).

    Attributes:
        name: ``planar`` or ``3d`` (the registry's and the missions' ``model_kind``).
        n_joint: joints ``q`` (= inputs); the state is ``(q, q_dot, f)``, ``3 n_joint`` entries.
        n_output: entries of ``y`` (planar ``(x, d, X)``, 3D ``(x, y, d, X, Y)``).
        depth_index: where ``y`` holds the depth; the UUV's position is ``y[:depth_index + 1]``.
    """

    name: str
    n_joint: int
    n_output: int
    depth_index: int

    @property
    def n_position(self) -> int:
        """Entries of the UUV's position in ``y``: ``(x, d)`` planar, ``(x, y, d)`` in 3D."""
        return self.depth_index + 1

    @property
    def n_state(self) -> int:
        return 3 * self.n_joint

    @property
    def n_input(self) -> int:
        return self.n_joint

    @property
    def n_sensed(self) -> int:
        """Channels of the sensing noise: ``(q, q_dot)``."""
        return 2 * self.n_joint

    @property
    def three_d(self) -> bool:
        return self.name == "3d"

    def step(self, s: Sequence, u: Sequence, p: Any, dt_s, dW, ops, min_radius_m: float, t=0.0) -> list:
        """One Euler–Maruyama step of the taut model (``t``: read by a planar wave only)."""
        if self.three_d:
            return em_step_3d(s, u, p, dt_s, dW, ops, min_radius_m)
        return em_step(s, u, p, dt_s, dW, ops, min_radius_m, t)

    def taut_rhs(self, s: Sequence, u: Sequence, p: Any, ops) -> list:
        """The taut model's time derivative (still water)."""
        return taut_rhs_3d(s, u, p, ops) if self.three_d else taut_rhs(s, u, p, ops)

    def output(self, s: Sequence, ops, heave_m=0.0) -> list:
        return output_3d(s, ops) if self.three_d else output(s, ops, heave_m)

    def output_velocity(self, s: Sequence, ops) -> list:
        return output_velocity_3d(s, ops) if self.three_d else output_velocity(s, ops)

    def view(self, params, m=None, m_bar=None, c=None, environment=None):
        """The parameters as the equations read them, the sampled entries replaced (the 3D kind flies
        still water only)."""
        if self.three_d:
            if environment is not None:
                raise ValueError("the 3D model's problem flies still water only")
            return param_view_3d(params, m=m, m_bar=m_bar, c=c)
        return param_view(params, m=m, m_bar=m_bar, c=c, environment=environment)

    def obstacle_width(self, n_obstacles: int, n_piles: int = 0) -> int:
        """Entries of one sample's obstacles (module docstring)."""
        return 4 * n_obstacles + 3 * n_piles + 3 if self.three_d else 3 * n_obstacles

    def collision(self, y: Sequence, obs: Sequence, n_obstacles: int, n_piles: int, ops):
        """The paper's ``C`` at the output ``y`` against one sample's packed obstacles ``obs``
        (``None`` planar with no obstacle: the caller's constant)."""
        if not self.three_d:
            rows = [(obs[3 * j], obs[3 * j + 1], obs[3 * j + 2]) for j in range(n_obstacles)]
            return penetration(y[0], y[1], rows, ops) if n_obstacles else None
        spheres = [tuple(obs[4 * j + i] for i in range(4)) for j in range(n_obstacles)]
        base = 4 * n_obstacles
        piles = [tuple(obs[base + 3 * j + i] for i in range(3)) for j in range(n_piles)]
        floor = SeabedRow(*(obs[base + 3 * n_piles + i] for i in range(3)))
        return penetration_3d(y[0], y[1], y[2], spheres, piles, floor, ops)

    def radius_mask(self, n_obstacles: int, n_piles: int = 0) -> np.ndarray:
        """``(width,)``: 1 on the entries that are radii (a margin inflates them), 0 elsewhere."""
        mask = np.zeros(self.obstacle_width(n_obstacles, n_piles))
        if self.three_d:
            mask[3:4 * n_obstacles:4] = 1.0
            mask[4 * n_obstacles + 2:4 * n_obstacles + 3 * n_piles:3] = 1.0
        else:
            mask[2::3] = 1.0
        return mask


PLANAR = ModelKind("planar", 4, 3, 1)
THREE_D = ModelKind("3d", 6, 5, 2)
KINDS = {kind.name: kind for kind in (PLANAR, THREE_D)}


def kind_of(params: ModelParams | ModelParams3d) -> ModelKind:
    """The kind a model's parameters belong to."""
    if isinstance(params, ModelParams3d):
        return THREE_D
    if isinstance(params, ModelParams):
        return PLANAR
    raise TypeError(f"no model kind for parameters {params!r}")


def pack_obstacles_3d(spheres: np.ndarray, piles: np.ndarray, seabed_depth_m: np.ndarray,
                      slopes: tuple[float, float] | None) -> np.ndarray:
    """``n`` samples' 3D obstacles packed as the problem reads them, ``(n, width)``: spheres ``(n, K, 4)``,
    piles ``(n, P, 3)``, the seabed's depth at the origin ``(n,)`` and its slopes (``None``: no seabed)."""
    spheres, piles = np.asarray(spheres, float), np.asarray(piles, float)
    n = spheres.shape[0]
    if slopes is None:
        floor = np.tile([NO_SEABED_DEPTH_M, 0.0, 0.0], (n, 1))
    else:
        floor = np.column_stack([np.asarray(seabed_depth_m, float), np.full(n, slopes[0]), np.full(n, slopes[1])])
    return np.concatenate([spheres.reshape(n, -1), piles.reshape(n, -1), floor], axis=1)
