"""The all-effects-off rack under the chapter-4 controller is a linear discrete-time system.

With rigid meshes, no friction, an ideal current loop, no torque-speed limit and no quantisation, the rack is
one mass M = m_cart + m_1 + m_2 driven by F = N_PER_PERMILLE (τ_1 + τ_2) + F_ext, and every controller
equation of chapter 4 is linear.  This module writes that loop down independently of ``sim.py``'s code, as
an explicit state-space recursion x(k+1) = A x(k) + B u(k) built from the thesis equations and the order of
events in ``sim.py``'s docstring, and checks the simulator against it sample by sample.

State (at the start of sample k, before the sensors are read):

    x(k)      cart position [m]                  (rack, exact zero-order-hold discretisation over h)
    v(k)      cart speed [m/s]
    p(k-1)    previous measured position [mm]    (eq. 4.1, p(-1) = p(0) so v_uflt(0) = 0)
    v_flt(k-1) previous filtered velocity [mm/s] (eq. 4.2, v_flt(-1) = 0)
    I(k)      integral part of the velocity PI [permille] (eq. 4.3, forward Euler, updated after use)
    q_1..q_d  torque commands of the last d samples [permille] (transport delay, q_j = τ_totref(k-j))

Input u(k) = [p_traj, v_traj, a_traj, F_ext, 1] (the constant 1 carries b1 times the start position of
eq. 4.10's global trajectory position).
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
import scipy.linalg as sla

from dualmotor_cli.constants import N_PER_PERMILLE, SAMPLE_TIME_S
from dualmotor_cli.control import ControllerParams, controller_numeric
from dualmotor_cli.rack import RackParams, rack_numeric
from dualmotor_cli.sim import simulate
from dualmotor_cli.strategies import get_strategy

#: Whole closed-loop runs: in the slow suite (the quick loop is pytest -m "not slow").
pytestmark = pytest.mark.slow

H = SAMPLE_TIME_S
N_U = 5  # p_traj, v_traj, a_traj, f_ext, 1
COMPARED = ("p_mm", "tau_totref_permille", "v_flt_mm_s")
REL_TOL = 1e-9


#: Every switch that makes the rack nonlinear, off (torque INT rounding has its own switch where it exists).
_OFF = {
    "backlash_enabled": False,
    "friction_enabled": False,
    "current_loop_enabled": False,
    "speed_limit_enabled": False,
    "quantization_enabled": False,
}
if "torque_quantization_enabled" in {f.name for f in dataclasses.fields(RackParams)}:
    _OFF["torque_quantization_enabled"] = False


def _linear_rack(delay: int, start_mm: float = 0.0) -> RackParams:
    return RackParams(**_OFF, command_delay_samples=delay, start_position_mm=start_mm)


def _controller(dyn: bool, variant: str = "plain", beta_v: float = 1.0) -> ControllerParams:
    return ControllerParams(
        friction_ff_enabled=False,
        dynamic_ff_enabled=dyn,
        pi_variant=variant,
        beta_v=beta_v,
        k_p_per_s=60.0,
        k_v_permille_per_mm_s=37.5,
        k_iv_permille_per_mm=275.0,
        k_iv_slope_permille_s_per_mm2=0.575,  # table 4.2's schedule (used by gain_scheduled only)
        k_iv_offset_permille_per_mm=38.5,
    )


class LinearLoop:
    """The closed loop as explicit matrices; ``k_iv`` may be changed per sample (gain scheduling)."""

    def __init__(self, rack: RackParams, ctrl: ControllerParams):
        self.d = rack.command_delay_samples
        self.m_tot = rack.cart_mass_kg + rack.motor1_mass_kg + rack.motor2_mass_kg
        self.start_mm = rack.start_position_mm
        self.k_p = ctrl.k_p_per_s
        self.k_v = ctrl.k_v_permille_per_mm_s
        self.beta = ctrl.beta_v if ctrl.pi_variant == "reference_weight" else 1.0
        self.alpha = np.exp(-ctrl.velocity_filter_omega_rad_s * H)
        self.b = np.array(ctrl.dynamic_b) if ctrl.dynamic_ff_enabled else np.zeros(3)
        self.nx = 5 + self.d
        # exact zero-order hold of  d/dt [x, v] = [[0, 1], [0, 0]] [x, v] + [0, 1/M] F
        ac = np.array([[0.0, 1.0], [0.0, 0.0]])
        bc = np.array([[0.0], [1.0 / self.m_tot]])
        big = np.zeros((3, 3))
        big[:2, :2] = ac
        big[:2, 2:] = bc
        e = sla.expm(big * H)
        self.ad, self.bd = e[:2, :2], e[:2, 2]
        self._rows()

    # indices into z = [state; input]
    X, V, PPREV, VFPREV, I = range(5)

    def _u(self, j: int) -> int:
        return self.nx + j

    def _rows(self) -> None:
        nz = self.nx + N_U
        r = {}
        r["p"] = np.zeros(nz)
        r["p"][self.X] = 1e3  # mm, relative to the start
        # eq. 4.1 and 4.2: v_flt = α v_flt(k-1) + (1-α) (p - p(k-1)) / h
        r["vflt"] = np.zeros(nz)
        r["vflt"][self.VFPREV] = self.alpha
        r["vflt"] += (1.0 - self.alpha) / H * r["p"]
        r["vflt"][self.PPREV] -= (1.0 - self.alpha) / H
        # eq. 4.5 with v_traj fed forward
        r["vtot"] = np.zeros(nz)
        r["vtot"][self._u(0)] = self.k_p
        r["vtot"] -= self.k_p * r["p"]
        r["vtot"][self._u(1)] += 1.0
        r["ev"] = r["vtot"] - r["vflt"]
        # eqs. 4.3/4.4 and 4.10 (global trajectory position = p_traj + start)
        r["tau"] = self.k_v * (self.beta * r["vtot"] - r["vflt"])
        r["tau"][self.I] += 1.0
        r["tau"][self._u(0)] += self.b[0]
        r["tau"][self._u(4)] += self.b[0] * self.start_mm
        r["tau"][self._u(1)] += self.b[1]
        r["tau"][self._u(2)] += self.b[2]
        # torque reaching both drives
        if self.d == 0:
            r["applied"] = r["tau"].copy()
        else:
            r["applied"] = np.zeros(nz)
            r["applied"][5 + self.d - 1] = 1.0
        r["force"] = 2.0 * N_PER_PERMILLE * r["applied"]
        r["force"][self._u(3)] += 1.0
        self.r = r

    def matrices(self, k_iv: float) -> tuple[np.ndarray, np.ndarray]:
        r = self.r
        nz = self.nx + N_U
        g = np.zeros((self.nx, nz))
        g[self.X, self.X] = self.ad[0, 0]
        g[self.X, self.V] = self.ad[0, 1]
        g[self.V, self.V] = self.ad[1, 1]
        g[self.X] += self.bd[0] * r["force"]
        g[self.V] += self.bd[1] * r["force"]
        g[self.PPREV] = r["p"]
        g[self.VFPREV] = r["vflt"]
        g[self.I] = r["ev"] * (k_iv * H)
        g[self.I, self.I] += 1.0
        if self.d > 0:
            g[5] = r["tau"]
            for j in range(1, self.d):
                g[5 + j, 5 + j - 1] = 1.0
        return g[:, : self.nx], g[:, self.nx :]

    def outputs(self, x: np.ndarray, u: np.ndarray) -> dict[str, float]:
        z = np.concatenate([x, u])
        return {name: float(row @ z) for name, row in self.r.items()}

    def run(self, u: np.ndarray, k_iv_of_vtot) -> dict[str, np.ndarray]:
        """Iterate the recursion; ``k_iv_of_vtot(v_totref)`` gives the integral gain of each sample."""
        x = np.zeros(self.nx)
        rec = {"p_mm": [], "tau_totref_permille": [], "v_flt_mm_s": [], "v_totref_mm_s": []}
        for k in range(u.shape[0]):
            y = self.outputs(x, u[k])
            rec["p_mm"].append(y["p"])
            rec["tau_totref_permille"].append(y["tau"])
            rec["v_flt_mm_s"].append(y["vflt"])
            rec["v_totref_mm_s"].append(y["vtot"])
            a, b = self.matrices(k_iv_of_vtot(y["vtot"]))
            x = a @ x + b @ u[k]
        return {key: np.array(val) for key, val in rec.items()}


def _cosine_inputs(n: int, amp_mm: float = 20.0, period_s: float = 2.0, f_step_n: float = 60.0, t_step_s=1.2):
    t = np.arange(n) * H
    w = 2.0 * np.pi / period_s
    p = amp_mm * (1.0 - np.cos(w * t))
    v = amp_mm * w * np.sin(w * t)
    a = amp_mm * w**2 * np.cos(w * t)
    j = -amp_mm * w**3 * np.sin(w * t)
    traj = np.column_stack([p, v, a, j, np.zeros(n)])
    f_ext = np.where(t >= t_step_s, f_step_n, 0.0)
    u = np.column_stack([p, v, a, f_ext, np.ones(n)])
    return traj, f_ext, u


def _sim(rack: RackParams, ctrl: ControllerParams, traj, f_ext):
    strategy = get_strategy("none")
    return simulate(rack_numeric(rack), controller_numeric(ctrl), strategy, strategy.params_cls(), traj, f_ext_n=f_ext)


def _assert_agrees(df, ref, what: str) -> None:
    for col in COMPARED:
        sim_col = df[col].to_numpy()
        scale = np.max(np.abs(ref[col]))
        err = np.max(np.abs(sim_col - ref[col]))
        assert err <= REL_TOL * scale, f"{what}: {col} differs by {err:.3e} (scale {scale:.3e})"


N_COS = 3000  # 3 s: one and a half periods of the cosine, the force step at 1.2 s

CASES = [
    # (delay, dynamic feed-forward, start position)
    (0, True, 0.0),
    (0, False, 0.0),
    (1, True, 150.0),
    (1, False, 0.0),
]


@pytest.fixture(scope="module")
def cosine_runs():
    traj, f_ext, u = _cosine_inputs(N_COS)
    runs = {}
    for delay, dyn, start in CASES:
        rack, ctrl = _linear_rack(delay, start), _controller(dyn)
        runs[(delay, dyn, start)] = (_sim(rack, ctrl, traj, f_ext), rack, ctrl, u)
    return runs


@pytest.mark.parametrize("case", CASES, ids=lambda c: f"delay{c[0]}-dyn{int(c[1])}-start{c[2]:g}")
def test_simulator_matches_state_space_recursion(cosine_runs, case):
    df, rack, ctrl, u = cosine_runs[case]
    # precondition: the linear regime (no saturation, so anti-windup never acts)
    assert np.max(np.abs(df["tau_totref_permille"])) < 0.5 * ctrl.torque_limit_permille
    loop = LinearLoop(rack, ctrl)
    a, b = loop.matrices(ctrl.k_iv_permille_per_mm)
    # the linear recursion with fixed matrices
    x = np.zeros(loop.nx)
    ref = {c: np.empty(N_COS) for c in COMPARED}
    for k in range(N_COS):
        y = loop.outputs(x, u[k])
        ref["p_mm"][k], ref["tau_totref_permille"][k], ref["v_flt_mm_s"][k] = y["p"], y["tau"], y["vflt"]
        x = a @ x + b @ u[k]
    _assert_agrees(df, ref, str(case))
    # and the run is not trivial: the cart follows the 40 mm stroke, the force step shows in the torque
    assert np.max(df["p_mm"]) > 39.0
    t = df["t_s"].to_numpy()
    assert abs(df["tau_totref_permille"][t > 2.9].mean()) > 30.0


def test_dynamic_feedforward_reduces_tracking_error(cosine_runs):
    """b3 a_traj is close to M a / (2 N_PER_PERMILLE): the feed-forward must cut the error before the force step."""
    for delay in (0, 1):
        start = 150.0 if delay == 1 else 0.0
        err_on = cosine_runs[(delay, True, start)][0]["p_error_mm"].to_numpy()[:1100]
        err_off = cosine_runs[(delay, False, 0.0)][0]["p_error_mm"].to_numpy()[:1100]
        assert np.max(np.abs(err_on)) < 0.5 * np.max(np.abs(err_off))


@pytest.mark.parametrize("delay", [0, 1, 3])
@pytest.mark.parametrize("variant", ["plain", "reference_weight"])
def test_thesis_tuning_is_stable(delay, variant):
    loop = LinearLoop(_linear_rack(delay), _controller(True, variant, 0.65))
    a, _ = loop.matrices(275.0)
    rho = np.max(np.abs(np.linalg.eigvals(a)))
    assert rho < 1.0
    # the plant alone (double integrator) sits on the unit circle: the loop is what makes it stable
    assert np.allclose(np.abs(np.linalg.eigvals(loop.ad)), 1.0)


def test_external_force_step_has_zero_steady_state_error():
    rack, ctrl = _linear_rack(1), _controller(True)
    loop = LinearLoop(rack, ctrl)
    a, b = loop.matrices(ctrl.k_iv_permille_per_mm)
    rho = np.max(np.abs(np.linalg.eigvals(a)))
    n = 2500
    assert rho ** (n - 100) < 1e-6  # long enough for the slowest mode to die out
    f = 80.0
    traj = np.zeros((n, 5))
    f_ext = np.where(np.arange(n) >= 100, f, 0.0)
    df = _sim(rack, ctrl, traj, f_ext)
    p = df["p_mm"].to_numpy()
    peak = np.max(np.abs(p))
    assert peak > 1e-3  # the force does push the cart away at first ...
    assert abs(p[-1]) < 1e-5 * peak  # ... and the integral action brings it back exactly
    tau_ss = -f / (2.0 * N_PER_PERMILLE)
    assert df["tau_totref_permille"].iloc[-1] == pytest.approx(tau_ss, rel=1e-5)
    # the recursion's static gain says the same: (I - A)^-1 B maps a constant force to p = 0
    x_ss = np.linalg.solve(np.eye(loop.nx) - a, b @ np.array([0.0, 0.0, 0.0, f, 1.0]))
    y = loop.outputs(x_ss, np.array([0.0, 0.0, 0.0, f, 1.0]))
    assert abs(y["p"]) < 1e-9
    assert y["tau"] == pytest.approx(tau_ss, rel=1e-9)


def test_reference_weight_matches_recursion():
    traj, f_ext, u = _cosine_inputs(2000, t_step_s=1.0)
    rack, ctrl = _linear_rack(1), _controller(True, "reference_weight", 0.65)
    df = _sim(rack, ctrl, traj, f_ext)
    loop = LinearLoop(rack, ctrl)
    assert loop.beta == 0.65
    ref = loop.run(u, lambda v: ctrl.k_iv_permille_per_mm)
    _assert_agrees(df, ref, "reference_weight")
    # the weight changes the response: the plain loop's recursion would not match
    plain = LinearLoop(rack, _controller(True)).run(u, lambda v: ctrl.k_iv_permille_per_mm)
    assert np.max(np.abs(plain["tau_totref_permille"] - df["tau_totref_permille"].to_numpy())) > 1.0


def test_gain_scheduled_matches_time_varying_recursion():
    traj, f_ext, u = _cosine_inputs(2000, t_step_s=1.0)
    rack = _linear_rack(1)
    ctrl = _controller(False, "gain_scheduled")
    df = _sim(rack, ctrl, traj, f_ext)
    loop = LinearLoop(rack, ctrl)
    ref = loop.run(u, lambda v: 0.575 * abs(v) + 38.5)  # table 4.2
    assert np.max(np.abs(df["tau_totref_permille"])) < 0.5 * ctrl.torque_limit_permille
    _assert_agrees(df, ref, "gain_scheduled")
    assert np.allclose(df["v_totref_mm_s"].to_numpy(), ref["v_totref_mm_s"], rtol=0, atol=1e-9 * 70)
    # a constant K_iv (the schedule's value at rest) gives a measurably different run
    const = loop.run(u, lambda v: 38.5)
    assert np.max(np.abs(const["p_mm"] - df["p_mm"].to_numpy())) > 1e-4
