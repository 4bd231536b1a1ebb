"""The lugre friction feed-forward (``controller.feedforward_structure=lugre``, control/feedforward.py).

Closed forms of LuGre (Canudas de Wit et al. 1995) in its elasto-plastic form (Dupont et al. 2002) with eq. 4.7 as
the steady curve, and what it does in the loop on the default rack, whose bristles it models.
"""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest

from dualmotor_cli import run as runner
from dualmotor_cli.constants import N_PER_PERMILLE
from dualmotor_cli.control import ControllerParams, controller_numeric
from dualmotor_cli.control.feedforward import friction_magnitude_permille, lugre_ff_step, lugre_ff_viscous_permille
from dualmotor_cli.control.params import lugre_ff_numeric

H = 1e-3


def _cn(**kw):
    return controller_numeric(replace(ControllerParams(), **kw))


def _drive(cn, v_mm_s, z=0.0):
    """The feed-forward along a speed profile: (deflection, τ_fric) after each sample."""
    zs, taus = [], []
    for v in v_mm_s:
        z, tau = lugre_ff_step(z, v, cn, H)
        zs.append(z)
        taus.append(tau)
    return np.array(zs), np.array(taus)


def test_the_bristles_are_in_the_controllers_units_both_motors_carrying_tau_totref():
    c = ControllerParams()
    lg = lugre_ff_numeric(c)
    s0 = c.lugre_ff_stiffness_n_per_um * 1e3 / (2 * N_PER_PERMILLE)  # permille of τ_totref per mm
    assert lg["lg_s0"] == pytest.approx(s0, rel=1e-15)
    assert lg["lg_s1"] == pytest.approx(2 * c.lugre_ff_damping_ratio * math.sqrt(s0 * c.dynamic_b[2]), rel=1e-15)
    assert lg["lg_zba"] == pytest.approx(c.lugre_ff_elastic_fraction * c.friction_poly2_permille[2] / s0, rel=1e-15)
    # eq. 4.7's rest friction, 66.8 permille of τ_totref = 51.8 N, deflects 1.479 N/um bristles by 35.0 um
    rest_n = 2 * N_PER_PERMILLE * friction_magnitude_permille(0.0, controller_numeric(c))
    assert friction_magnitude_permille(0.0, controller_numeric(c)) / s0 * 1e3 == pytest.approx(
        rest_n / c.lugre_ff_stiffness_n_per_um, rel=1e-12
    )
    assert rest_n / c.lugre_ff_stiffness_n_per_um == pytest.approx(35.0, abs=0.1)


@pytest.mark.parametrize("v", [0.3, 2.0, 4.0, 20.0, 150.0, -1.0, -80.0])
def test_steady_sliding_gives_eq_4_7_exactly(v):
    """At a constant speed the bristles settle at g / σ_0 and the feed-forward is mag_fric(|v|) sign v."""
    cn = _cn(feedforward_structure="lugre")
    z, tau = _drive(cn, np.full(3000, v))  # >= 30 relaxation times (σ_0 |v| h / g >= 0.011 a sample)
    assert tau[-1] == pytest.approx(math.copysign(friction_magnitude_permille(abs(v), cn), v), rel=1e-9)
    g = friction_magnitude_permille(abs(v), cn) - lugre_ff_viscous_permille(abs(v), cn)
    assert abs(z[-1]) == pytest.approx(g / cn.lg_s0, rel=1e-9)


def test_below_the_elastic_limit_it_is_a_spring_and_a_damper():
    """From rest, while |z| < z_ba: z is the trajectory's travel, τ = σ_0 Δp + σ_1 v + the viscous term."""
    cn = _cn(feedforward_structure="lugre")
    v = np.linspace(0.0, 0.5, 60)
    z, tau = _drive(cn, v)
    assert z[-1] < cn.lg_zba
    p = np.cumsum(v) * H
    np.testing.assert_allclose(z, p, rtol=1e-12, atol=1e-15)
    want = cn.lg_s0 * p + cn.lg_s1 * v + np.array([lugre_ff_viscous_permille(x, cn) for x in v])
    np.testing.assert_allclose(tau, want, rtol=1e-10, atol=1e-12)


def test_it_holds_at_rest_and_unloads_elastically_on_a_reversal():
    cn = _cn(feedforward_structure="lugre")
    z, _ = _drive(cn, np.full(5000, 10.0))
    z_ss = z[-1]
    z_rest, tau_rest = lugre_ff_step(z_ss, 0.0, cn, H)
    assert z_rest == z_ss and tau_rest == pytest.approx(cn.lg_s0 * z_ss)  # the bristles hold their load
    # back: elastic (α = 0 while sign z ≠ sign v), the force falls by σ_0 per mm of travel (plus damping)
    z_back, tau_back = lugre_ff_step(z_ss, -1.0, cn, H)
    assert z_back == pytest.approx(z_ss - 1.0 * H, rel=1e-14)
    assert tau_back == pytest.approx(cn.lg_s0 * z_back - cn.lg_s1 * 1.0 - lugre_ff_viscous_permille(1.0, cn), rel=1e-12)


def test_the_deflection_never_exceeds_the_sliding_deflection_and_the_update_is_stable():
    """Backward Euler: a fast trajectory (r = σ_0 |v| h / g >> 1) relaxes monotonically, never past z_ss."""
    cn = _cn(feedforward_structure="lugre")
    v = np.concatenate([np.linspace(0, 250, 300), np.full(300, 250.0), np.linspace(250, -250, 400)])
    z, tau = _drive(cn, v)
    g = [friction_magnitude_permille(abs(x), cn) - lugre_ff_viscous_permille(abs(x), cn) for x in v]
    assert np.all(np.abs(z) <= max(g) / cn.lg_s0 * (1 + 1e-12))
    # |dz/dt| <= |v|: the force is bounded by the bristles' load, their damping at the speed, and the viscous term
    bound = max(g) + cn.lg_s1 * 250.0 + lugre_ff_viscous_permille(250.0, cn)
    assert np.all(np.isfinite(tau)) and np.max(np.abs(tau)) <= bound * (1 + 1e-12)


def _run(exp, *sets):
    return runner.simulate_run(runner.resolve(exp, sets=list(sets)))[1]


@pytest.mark.slow
def test_on_the_default_rack_it_takes_over_most_of_the_launch_torque():
    """The feed-forward knows the default rack's bristles (σ_0, ζ and κ identified on it): the regulator's
    launch work falls to a third of what eqs. 4.7/4.12 leave it (13.5 -> 4.5 permille RMS on the step, 28.5 -> 9.3
    on the cosine, 2026-12-22), and the cosine's peak error by 4x (eq. 4.7's instant break-away force overshoots)."""
    for exp, launch, peak in (("step", 0.4, 1.0), ("cosine", 0.4, 0.3)):
        thesis = _run(exp)
        lugre = _run(exp, "controller.feedforward_structure=lugre")
        key = "launch_regulator_torque_rms_permille"
        assert lugre[key] <= launch * thesis[key], (exp, lugre[key], thesis[key])
        assert lugre["max_abs_error_mm"] <= peak * thesis["max_abs_error_mm"] * 1.02, exp


@pytest.mark.parametrize(
    "setting",
    [
        "controller.lugre_ff_stiffness_n_per_um=0",
        "controller.lugre_ff_damping_ratio=-0.1",
        "controller.lugre_ff_elastic_fraction=1",
    ],
)
def test_bad_bristles_are_one_line_exit_2_nothing_written(tmp_path, setting):
    from typer.testing import CliRunner

    from dualmotor_cli.cli import app

    res = CliRunner().invoke(app, ["run", "step", "--set", setting, "--out", str(tmp_path / "out")])
    key = setting.split("=")[0]
    assert res.exit_code == 2, res.output
    assert res.output.count("\n") == 1 and key in res.output
    assert not (tmp_path / "out").exists() or not any((tmp_path / "out").iterdir())


def test_the_core_reads_the_feed_forward_that_prepare_computes_from_the_trajectory_alone():
    """τ_fric of a lugre run is the trajectory's, ahead by the preview, and zero in the column otherwise."""
    from dualmotor_cli.sim import TRAJ_LUGRE

    for lead in (0, 3):
        cfg = runner.resolve(
            "step",
            sets=["controller.feedforward_structure=lugre", f"controller.feedforward_preview_samples={lead}",
                  "simulation.duration_s=2"],
        )  # fmt: skip
        p = runner.prepare_run(cfg)
        v = p.traj[:, 1]
        _, want = _drive(p.controller, [v[min(k + lead, v.size - 1)] for k in range(v.size)])
        # (the loop is compiled with fastmath on its own: the same to rounding as the step called sample by sample)
        np.testing.assert_allclose(p.traj[:, TRAJ_LUGRE], want, rtol=1e-12, atol=1e-12)
        ts, _ = runner.simulate_run(cfg)
        np.testing.assert_array_equal(ts["tau_fric_permille"].to_numpy(), p.traj[:, TRAJ_LUGRE])
    thesis = runner.prepare_run(runner.resolve("step", sets=["simulation.duration_s=2"]))
    assert not thesis.traj[:, TRAJ_LUGRE].any()
