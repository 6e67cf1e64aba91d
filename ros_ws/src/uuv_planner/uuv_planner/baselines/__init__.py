"""The four methods behind one interface (``base.Controller``); add one file and one line here."""
from __future__ import annotations

from .astar_cbf import AStarPidCbf
from .mppi import Mppi, MppiConfig
from .ra_saa import RaSaa

METHODS = ("ra-saa-fb", "ra-saa", "astar-pid-cbf", "mppi")


def make_controller(name: str, eps: float):
    """A fresh controller for method ``name`` (the campaign's and the node's registry)."""
    if name == "ra-saa-fb":
        return RaSaa(feedback=True, eps=eps)
    if name == "ra-saa":
        return RaSaa(feedback=False, eps=eps)
    if name == "astar-pid-cbf":
        return AStarPidCbf()
    if name == "mppi":
        return Mppi(MppiConfig(samples=64, horizon=100))
    if name == "mppi-authors":
        return Mppi(MppiConfig.authors())
    raise ValueError(f"unknown method {name!r}; choose from {METHODS + ('mppi-authors',)}")
