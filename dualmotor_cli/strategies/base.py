"""The seam where a compensation strategy decides the motors' torques.

Every sample the controller fills a signal vector ``sig`` (indices below) and calls the strategy's step
function ``step(sig, prm, mem) -> (tau_m1, tau_m2)`` [permille, before INT conversion].  ``prm`` holds the
strategy's parameters as floats, ``mem`` its persistent state; by convention ``mem[MEM_LAMBDA]`` and
``mem[MEM_SIGN]`` hold the switching variable λ and sign_trqctrl so they are recorded for every strategy.
The control loop does not know which strategy runs: the step function is an argument of the numba core.

Conventions every strategy keeps (see ``docs/strategies.md``):

- torques are per motor in permille of u_max; ``sig[SIG_TAU_TOTREF]`` is the torque reference *each* motor
  gets without compensation, so the total demand on the cart is ``2 τ_totref``;
- ``mem[MEM_LAMBDA]`` in [0, 1] is the degree of torque control (λ of eq. 5.1; for the bias strategies the
  fraction of the nominal bias that is applied), ``mem[MEM_SIGN]`` the sign of motor 2's opposing torque
  (sign_trqctrl of eq. 5.1; for the bias strategies -1 while motor 2 pulls against motor 1), 0 when none;
- the ±torque limit is applied by the core after the step; a strategy that would saturate one motor says in
  its docstring what it does about it.
"""

from __future__ import annotations

import math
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
SIG_TAU_LIM = 14  # the drives' torque limit (rack.torque_limit_permille) [permille]
SIG_TAU_FRIC = 15  # τ_fric, the controller's friction feed-forward (eqs. 4.6-4.9) [permille]
SIG_ENC_DIFF1 = 16  # motor 1's encoder difference (motor encoder - linear encoder) since the start [mm]
SIG_ENC_DIFF2 = 17  # motor 2's [mm]
SIG_TAU1_MEAS = 18  # motor 1's measured torque (INT permille, table 2.1) [permille]
SIG_TAU2_MEAS = 19  # motor 2's [permille]
N_SIG = 24

MEM_LAMBDA = 0
MEM_SIGN = 1
N_MEM = 10


@dataclass(frozen=True)
class Strategy:
    """A registered strategy: its numba step function, its parameter dataclass, and how to pack them."""

    name: str
    step: Callable
    params_cls: type
    doc: str
    source: str = ""

    def params_array(self, params) -> np.ndarray:
        """Parameters as the float vector ``prm``.

        Fields in declaration order; a string is replaced by its index in the field's ``choices``, a bool by
        0/1, ``None`` (a "use the default from the signals" value) by NaN.
        """
        out = []
        for f in fields(params):
            v = getattr(params, f.name)
            choices = f.metadata.get("choices")
            if v is None:
                out.append(math.nan)
            elif isinstance(v, str):
                out.append(float(tuple(choices).index(v)))
            else:
                out.append(float(v))
        return np.array(out if out else [0.0], dtype=np.float64)

    def initial_memory(self) -> np.ndarray:
        return np.zeros(N_MEM, dtype=np.float64)


def param_index(params_cls: type) -> dict[str, int]:
    """Position of each parameter in ``prm`` (the step functions hard-code these; tests check them)."""
    return {f.name: i for i, f in enumerate(fields(params_cls))}
