"""The seam where a compensation strategy decides the motors' torques.

Every sample the controller fills a signal vector ``sig`` (indices below) and calls the strategy's step
function ``step(sig, prm, mem) -> (tau_m1, tau_m2)`` [permille, before INT conversion].  ``prm`` holds the
strategy's parameters as floats, ``mem`` its persistent state; by convention ``mem[MEM_LAMBDA]`` and
``mem[MEM_SIGN]`` hold the switching variable λ and sign_trqctrl so they are recorded for every strategy.
The control loop does not know which strategy runs: the step function is an argument of the numba core.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, fields

import numpy as np

# --- signal vector indices (filled by the controller each sample) -------------------------------------------
SIG_TAU_TOTREF = 0  # τ_totref = τ_ref + τ_ff [permille]
SIG_TAU_P = 1  # proportional part of the velocity PI [permille]
SIG_TAU_I = 2  # integral part [permille]
SIG_TAU_FF = 3  # τ_ff = τ_fric + τ_dyn [permille]
SIG_V_TRAJ = 4  # v_traj [mm/s]
SIG_A_TRAJ = 5  # a_traj [mm/s^2]
SIG_P_ERROR = 6  # p_traj - p [mm]
SIG_E_S = 7  # e_s = s_traj - p [mm]
SIG_V_FLT = 8  # filtered velocity [mm/s]
SIG_V_TOTREF = 9  # total velocity reference [mm/s]
SIG_K = 10  # sample index
SIG_F_SIGN = 11  # sign of the disturbance force scenario (+1/-1, 0 if none), for --initial-sign
SIG_DELTA1 = 12  # δ_1 of the friction sign (eq. 4.8) [mm]
SIG_DELTA2 = 13  # δ_2 [mm]
N_SIG = 16

MEM_LAMBDA = 0
MEM_SIGN = 1
N_MEM = 8


@dataclass(frozen=True)
class Strategy:
    """A registered strategy: its numba step function, its parameter dataclass, and how to pack them."""

    name: str
    step: Callable
    params_cls: type
    doc: str
    source: str = ""

    def params_array(self, params) -> np.ndarray:
        """Parameters as the float vector ``prm`` (fields in declaration order, choices mapped to indices)."""
        out = []
        for f in fields(params):
            v = getattr(params, f.name)
            choices = f.metadata.get("choices")
            if isinstance(v, str):
                out.append(float(tuple(choices).index(v)))
            else:
                out.append(float(v))
        return np.array(out if out else [0.0], dtype=np.float64)

    def initial_memory(self) -> np.ndarray:
        return np.zeros(N_MEM, dtype=np.float64)
