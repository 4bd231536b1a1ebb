"""The pre-sliding stiffness σ_0 from a slow torque ramp below breakaway, on the simulated rack."""

from __future__ import annotations

import dataclasses
import json

import numpy as np
import pytest
from typer.testing import CliRunner

from dualmotor_cli.cli.identify import app
from dualmotor_cli.identify import IdentificationError
from dualmotor_cli.identify.presliding import (
    chain_stiffness_n_per_um,
    identify_presliding,
    plastic_excess_um,
    sigma0_from_chain_n_per_um,
    simulate_presliding_log,
)
from dualmotor_cli.identify.profile import rack_profile
from dualmotor_cli.logs import write_raw_log

#: experiments/uncertainty.yaml's σ_0 range [N/um] (log-uniform): its ends and points between, a decade in three
SIGMA0_RANGE = (1.0, 2.154, 4.642, 10.0, 21.54, 46.42, 100.0)


def _sigma0(rack, sigma0, **kw):
    r = dataclasses.replace(rack, friction_presliding_stiffness_n_per_um=sigma0, **kw)
    return r, identify_presliding(simulate_presliding_log(r), rack=r)


def test_the_default_rack_gives_its_sigma0_back_and_a_profile_takes_it(rack):
    res = identify_presliding(simulate_presliding_log(rack), rack=rack)
    v = res.values
    assert v["presliding_stiffness_n_per_um"] == pytest.approx(rack.friction_presliding_stiffness_n_per_um, rel=0.05)
    assert v["presliding_ramps"] == 6 and not res.warnings  # three cycles up and down, elastic throughout
    assert v["presliding_peak_force_n"] < 0.5 * rack.friction_coulomb_n  # below the smallest elastic limit
    prof = rack_profile({"presliding": res}, rack)["friction_presliding_stiffness_n_per_um"]
    assert prof.identified and prof.value == pytest.approx(v["presliding_stiffness_n_per_um"], rel=1e-3)


@pytest.mark.slow
@pytest.mark.parametrize("zeta", [0.1, 2.0])  # the bristle damping's range: the lag must not bias the slope
def test_sigma0_within_15_pct_across_the_uncertainty_range(rack, zeta):
    for sigma0 in SIGMA0_RANGE:
        _, res = _sigma0(rack, sigma0, friction_presliding_damping_ratio=zeta)
        assert res.values["presliding_stiffness_n_per_um"] == pytest.approx(sigma0, rel=0.15), sigma0


@pytest.mark.parametrize(
    "sigma0, zeta",
    [
        (1.468, 1.306),
        (10.0, 2.0),  # the quick loop: the default and a stiff end; the rest in the full suite
        *(
            pytest.param(*p, marks=pytest.mark.slow)
            for p in ((1.0, 0.5), (1.0, 2.0), (1.468, 0.1), (3.0, 0.5), (10.0, 1.306))
        ),
    ],
)
def test_the_damping_ratio_comes_back_within_15_pct_where_the_ramps_resolve_it(rack, sigma0, zeta):
    """The ramps' intercepts lag by σ_1 Ḟ / S² up and lead by as much down; less the drives' lag (delay, held
    sample, current loop) that is the bristles' damping (2026-12-22: -3.8 to +4.7 % over these points)."""
    r, res = _sigma0(rack, sigma0, friction_presliding_damping_ratio=zeta)
    assert res.values["presliding_damping_ratio"] == pytest.approx(zeta, rel=0.15)
    prof = rack_profile({"presliding": res}, r)["friction_presliding_damping_ratio"]
    assert prof.identified and prof.value == pytest.approx(res.values["presliding_damping_ratio"], rel=1e-3)


@pytest.mark.parametrize(
    "sigma0, zeta",
    [(100.0, 1.306), *(pytest.param(*p, marks=pytest.mark.slow) for p in ((30.0, 2.0), (10.0, 0.1)))],
)
def test_a_damping_below_the_ramps_resolution_is_not_reported_and_warned_about(rack, sigma0, zeta):
    """Stiff bristles: the lag σ_1 Ḟ / S² is a fraction of a tick (0.02 at σ_0 = 100 N/um), or the drives' own lag
    is most of it: no value."""
    r, res = _sigma0(rack, sigma0, friction_presliding_damping_ratio=zeta)
    assert res.values["presliding_damping_ratio"] is None
    assert any("damping ratio is not identified" in w for w in res.warnings)
    assert not rack_profile({"presliding": res}, r)["friction_presliding_damping_ratio"].identified


@pytest.mark.parametrize(
    "sigma0, kappa",
    [
        (1.468, 0.7015),
        (100.0, 0.5),  # the quick loop: the default and the stiff end; the rest in the full suite
        *(pytest.param(*p, marks=pytest.mark.slow) for p in ((1.0, 0.5), (1.468, 0.9), (10.0, 0.5), (10.0, 0.9))),
    ],
)
def test_the_elastic_fraction_comes_back_from_the_ramp_past_the_elastic_limit(rack, sigma0, kappa):
    """The virgin loading curve leaves the elastic line where the bristles start to flow (z_ba = κ F_C / σ_0): the
    excess that fits it gives κ (2026-12-22: within 0.0-2.7 % up to σ_0 = 10 N/um, -5.6 % at 100)."""
    r, res = _sigma0(rack, sigma0, friction_presliding_elastic_fraction=kappa)
    v = res.values
    assert v["presliding_elastic_fraction"] == pytest.approx(kappa, rel=0.1)
    assert v["presliding_ramps"] == 6 and v["presliding_peak_force_n"] < 0.5 * r.friction_coulomb_n
    assert r.friction_coulomb_n < v["presliding_limit_force_n"] < r.friction_breakaway_n
    prof = rack_profile({"presliding": res}, r)["friction_presliding_elastic_fraction"]
    assert prof.identified and prof.value == pytest.approx(v["presliding_elastic_fraction"], rel=1e-3)


def test_the_plastic_excess_is_zero_on_the_elastic_line_and_grows_to_breakaway():
    f = np.linspace(0.0, 55.0, 2000)
    e = plastic_excess_um(f, 0.7, 1.468, 55.5, 37.0)
    assert np.all(e[f <= 0.7 * 37.0] == 0.0)  # elastic below κ F_C
    assert np.all(np.diff(e) >= 0.0) and e[-1] > 10 * e[np.searchsorted(f, 45.0)] > 0  # diverges towards F_S


def test_without_the_limit_ramp_or_when_it_stays_elastic_the_fraction_is_not_reported(rack):
    res = identify_presliding(simulate_presliding_log(rack, limit_peak_permille=None), rack=rack)
    assert res.values["presliding_elastic_fraction"] is None and not res.warnings
    # at σ_0 = 100 N/um and κ = 0.9 the excess at 44 N is about one tick: too little to fit, and said so
    _, stiff = _sigma0(rack, 100.0, friction_presliding_elastic_fraction=0.9)
    assert stiff.values["presliding_elastic_fraction"] is None
    assert any("stays on the elastic line" in w for w in stiff.warnings)
    assert stiff.values["presliding_stiffness_n_per_um"] == pytest.approx(100.0, rel=0.15)  # σ_0 still


def test_a_limit_ramp_that_slides_the_cart_keeps_sigma0_and_says_so(rack):
    # 2 x 75 permille x 0.388 N = 58 N > the 55.5 N breakaway, on the last ramp only
    res = identify_presliding(simulate_presliding_log(rack, limit_peak_permille=75.0), rack=rack)
    assert res.values["presliding_elastic_fraction"] is None
    assert any("slid" in w and "elastic fraction is not identified" in w for w in res.warnings)
    assert res.values["presliding_stiffness_n_per_um"] == pytest.approx(
        rack.friction_presliding_stiffness_n_per_um, rel=0.05
    )


def test_the_chain_stiffness_is_the_closed_form_of_the_meshes_in_series(rack):
    # a soft mesh and 20 % of the friction on the motors: the motors' bristles behind the meshes stiffen what the
    # cart's encoder sees by f_c f_m σ_0 / k_m = 0.8 x 0.1 x 100 / 10 = 80 %
    r, res = _sigma0(rack, 100.0, friction_rail_fraction=0.8, mesh_stiffness_n_per_um=10.0)
    chain = res.values["presliding_chain_stiffness_n_per_um"]
    assert chain == pytest.approx(chain_stiffness_n_per_um(100.0, 0.1, 10.0), rel=0.08)
    assert chain > 1.6 * 100.0
    assert res.values["presliding_stiffness_n_per_um"] == pytest.approx(100.0, rel=0.15)
    assert any("stiffen the chain" in w for w in res.warnings)


def test_sigma0_from_the_chain_inverts_the_closed_form():
    for sigma0 in SIGMA0_RANGE:
        for fm, km in ((0.0, 22.87), (0.00745, 22.87), (0.1, 10.0)):
            s = chain_stiffness_n_per_um(sigma0, fm, km)
            assert sigma0_from_chain_n_per_um(s, fm, km) == pytest.approx(sigma0, rel=1e-12)


def test_a_ramp_across_breakaway_and_a_log_without_a_ramp_are_refused(rack):
    # 2 x 75 permille x 0.388 N = 58 N > the 55.5 N breakaway: the cart slides
    with pytest.raises(IdentificationError, match="slid at t = .* crossed breakaway"):
        identify_presliding(simulate_presliding_log(rack, peak_permille=75.0), rack=rack)
    flat = simulate_presliding_log(rack, cycles=0)  # preload up and down only: 4 permille, no ramp to fit
    with pytest.raises(IdentificationError, match="no slow ramp"):
        identify_presliding(flat, rack=rack)
    one = simulate_presliding_log(rack).assign(tau_m2_ref=0)
    with pytest.raises(IdentificationError, match="references differ"):
        identify_presliding(one, rack=rack)


def test_creep_near_breakaway_is_a_warning(rack):
    # 2 x 60 permille = 46.6 N: beyond the elastic limit the bristles flow, the cart does not come back
    res = identify_presliding(simulate_presliding_log(rack, peak_permille=60.0), rack=rack)
    assert any("crept" in w for w in res.warnings)


@pytest.mark.parametrize("peak", [75.0, None])
def test_the_cli_refuses_in_one_line_with_exit_2_and_writes_nothing(rack, tmp_path, peak):
    log = simulate_presliding_log(rack, peak_permille=peak) if peak else simulate_presliding_log(rack, cycles=0)
    p = write_raw_log(log, tmp_path / "presliding.csv")
    out = tmp_path / "out"
    r = CliRunner().invoke(app, ["presliding", "--from-log", str(p), "--out", str(out), "--no-figures"])
    assert r.exit_code == 2, r.output
    lines = [ln for ln in r.output.splitlines() if ln.strip()]
    text = " ".join(r.output.split())
    assert len(lines) <= 3 and "Traceback" not in r.output  # one line, wrapped by the terminal at most
    assert ("crossed breakaway" in text) if peak else ("no slow ramp" in text)
    assert not out.exists()


def test_the_force_is_the_sum_of_both_references(rack):
    res = identify_presliding(simulate_presliding_log(rack), rack=rack)
    d = res.processed
    np.testing.assert_allclose(d["force_n"], 0.388 * (d["tau_m1_ref_permille"] + d["tau_m2_ref_permille"]), rtol=2e-3)


@pytest.mark.slow
def test_dualmotor_run_presliding_is_the_same_experiment_and_its_run_is_identified(tmp_path):
    from dualmotor_cli import run as runner
    from dualmotor_cli.scenarios import open_loop_duration_s, open_loop_torque_permille

    cfg = runner.resolve("presliding")
    assert cfg.open_loop.kind == "torque_ramp" and cfg.trajectory.kind == "hold"
    tau = open_loop_torque_permille(cfg.open_loop)
    assert tau.shape[0] == pytest.approx(1000 * open_loop_duration_s(cfg.open_loop))
    assert cfg.simulation.duration_s >= open_loop_duration_s(cfg.open_loop)
    assert np.max(tau) == cfg.open_loop.limit_peak_permille and np.all(tau[:, 0] == tau[:, 1])
    assert np.sum(np.isclose(tau[:, 0], cfg.open_loop.peak_permille)) >= 3 * 300  # the three cycles' holds
    # the ramp `identify presliding` simulates is the experiment's, sample for sample
    log = simulate_presliding_log(cfg.rack, cfg.controller)
    assert np.all(np.abs(log["tau_m1_ref"].to_numpy()[: len(tau)] - tau[:, 0]) <= 0.5)  # INT permille (table 2.1)
    res = runner.run_experiment("presliding", out_root=tmp_path, figure=False)
    r = CliRunner().invoke(app, ["presliding", "--from-run", str(res.path), "--out", str(tmp_path / "id"),
                                 "--no-figures"])  # fmt: skip
    assert r.exit_code == 0, r.output
    got = json.loads((tmp_path / "id" / "identified.json").read_text())
    assert got["presliding_stiffness_n_per_um"] == pytest.approx(cfg.rack.friction_presliding_stiffness_n_per_um,
                                                                 rel=0.05)  # fmt: skip


def test_runs_without_open_loop_keep_their_configuration():
    from dualmotor_cli import run as runner

    cfg = runner.resolve("step")
    assert cfg.open_loop.kind == "none" and "open_loop" not in cfg.plain()
    assert "open_loop" in runner.resolve("presliding").plain()


@pytest.mark.parametrize(
    ("key", "words"),
    [("open_loop.kind=push", "open_loop.kind: must be one of"), ("open_loop.sign=2", "open_loop.sign"),
     ("open_loop.peak_permille=2", "peak_permille must be at least preload_permille"),
     ("open_loop.limit_peak_permille=-5", "open_loop.limit_peak_permille"),
     ("open_loop.limit_peak_permille=2000", "open_loop.limit_peak_permille")],
)  # fmt: skip
def test_bad_open_loop_keys_are_one_line_and_exit_2(tmp_path, key, words):
    from dualmotor_cli.cli import app as root

    r = CliRunner().invoke(root, ["run", "presliding", "--set", key, "--out", str(tmp_path / "o")])
    assert r.exit_code == 2 and words in " ".join(r.output.split()) and not (tmp_path / "o").exists()
