"""Disturbance scenarios: the external force on the cart (thesis section 6.2 and its outlook, section 8.1).

A scenario is a force that is applied at ``t_on_s``, held, and removed at ``t_off_s``.  Its edges take
``rise_s``/``fall_s``: zero is a true step; the thesis's hand-hung weight evidently came on over a fraction of a
second (see docs), so the edge time is a parameter.  Edges are linear ramps or raised-cosine (smooth) ramps.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np


def _f(default, unit, doc, **bounds):
    return field(default=default, metadata={"unit": unit, "doc": doc, **bounds})


@dataclass(frozen=True)
class ScenarioParams:
    """External force profile on the cart."""

    force_n: float = _f(0.0, "N", "force while applied (signed; 0: no disturbance)")
    t_on_s: float = _f(1.0, "s", "time the force starts to come on", min=0)
    t_off_s: float | None = _f(None, "s", "time the force starts to go off (null: held to the end)", min=0)
    rise_s: float = _f(0.0, "s", "edge time when applied (0: a true step)", min=0)
    fall_s: float = _f(0.0, "s", "edge time when removed (0: a true step)", min=0)
    edge: str = _f("cosine", "", "edge shape: linear ramp or raised cosine", choices=("linear", "cosine"))

    def __post_init__(self):
        if self.t_off_s is not None and self.t_off_s < self.t_on_s + self.rise_s:
            raise ValueError("t_off_s must be at or after t_on_s + rise_s (the force must finish coming on)")


def _edge(u: np.ndarray, shape: str) -> np.ndarray:
    u = np.clip(u, 0.0, 1.0)
    if shape == "cosine":
        return 0.5 - 0.5 * np.cos(math.pi * u)
    return u


def force_profile_n(t_s: np.ndarray, sc: ScenarioParams) -> np.ndarray:
    """External force [N] at the sample times ``t_s`` for scenario ``sc`` (held over each 1 ms sample).

    Parameters
    ----------
    t_s : array
        Sample times [s].
    sc : ScenarioParams

    Returns
    -------
    array
        Force [N]; exactly 0 before ``t_on_s`` and after the fall has ended.
    """
    t = np.asarray(t_s, dtype=float)
    if sc.force_n == 0.0:
        return np.zeros_like(t)
    on = np.where(t >= sc.t_on_s, 1.0, 0.0) if sc.rise_s == 0 else _edge((t - sc.t_on_s) / sc.rise_s, sc.edge)
    if sc.t_off_s is not None:
        if sc.fall_s == 0:
            on = np.where(t >= sc.t_off_s, 0.0, on)
        else:
            on = on * (1.0 - _edge((t - sc.t_off_s) / sc.fall_s, sc.edge))
    return sc.force_n * on


def force_sign(sc: ScenarioParams) -> float:
    """Sign of the scenario's disturbance (+1, -1, or 0 without one), given to strategies."""
    return float(np.sign(sc.force_n))
