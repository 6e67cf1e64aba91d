"""The methods' controllers behind one interface (``base.Controller``); the registry is ``uuv_planner.methods``."""
from __future__ import annotations

from .astar_cbf import AStarPidCbf
from .mppi import Mppi, MppiConfig
from .ra_saa import RaSaa

__all__ = ["AStarPidCbf", "Mppi", "MppiConfig", "RaSaa"]
