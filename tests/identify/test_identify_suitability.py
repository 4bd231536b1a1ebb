"""Every identification refuses a log that cannot identify what it asks for, and says what log it needs."""

from __future__ import annotations

import re

import numpy as np
import pytest

from dualmotor_cli import run as runner
from dualmotor_cli.identify import EXPERIMENTS, IdentificationError, analyse, simulate_log
from dualmotor_cli.identify.dynamic import b3_from_mass
from dualmotor_cli.logs import raw_log_from_timeseries

NEEDS = {
    "backlash": "needs both torque references at zero",
    "friction": "needs velocity steps",
    "static-friction": "needs motor 2's reference at zero",
    "dynamic": "the dynamic feed-forward off",
    "top-speed": "needs both torque references at the same full torque",
    "presliding": "needs both torque references equal, ramped slowly",
}


class _Logs(dict):
    """Each experiment's log on the default rack, simulated when first asked for (and `run step --raw-log`'s)."""

    def __missing__(self, name):
        if name == "run-step":
            run = runner.resolve("step")
            ts, _ = runner.simulate_run(run)
            log = raw_log_from_timeseries(ts, run.rack)
        else:
            log = simulate_log(name, self.cfg.rack, self.cfg.controller)
        self[name] = log
        return log


@pytest.fixture(scope="module")
def logs():
    cfg = runner.resolve("step")
    out = _Logs()
    out.cfg = cfg
    return cfg, out


@pytest.mark.slow
@pytest.mark.parametrize("log_of", [*EXPERIMENTS, "run-step"])
@pytest.mark.parametrize("experiment", EXPERIMENTS)
def test_a_log_of_another_experiment_is_refused_with_what_the_experiment_needs(logs, experiment, log_of):
    cfg, all_logs = logs
    if log_of == experiment:
        res = analyse(experiment, all_logs[log_of], controller=cfg.controller)
        assert [w for w in res.warnings if "torque scatter" not in w] == []  # the rattle at -10 mm/s: see friction
        return
    with pytest.raises(IdentificationError) as info:
        analyse(experiment, all_logs[log_of], controller=cfg.controller)
    assert NEEDS[experiment] in str(info.value)


def test_dynamic_on_the_backlash_log_is_refused_instead_of_a_negative_mass(logs):
    """Before: b = [-2254, -37.6, -0.976], R^2 0.999998, exit 0."""
    cfg, all_logs = logs
    with pytest.raises(IdentificationError, match="both torque references are zero in 100 %"):
        analyse("dynamic", all_logs["backlash"], controller=cfg.controller)


def test_dynamic_on_a_run_log_names_the_dynamic_feedforward_and_the_remedy_works(logs, rack):
    """Before: b3 = 0.0026 with R^2 0.30 (tau_ref holds no inertia while tau_dyn is fed forward)."""
    cfg, all_logs = logs
    with pytest.raises(IdentificationError) as info:
        analyse("dynamic", all_logs["run-step"], controller=cfg.controller)
    msg = str(info.value)
    assert "dynamic feed-forward was on" in msg and "drop the tau_ref column" in msg
    assert re.search(r"b3 = 0\.(49|50|51)\d", msg)  # the fed-forward b3: 0.51 identified, 0.493 the thesis's
    bare = all_logs["run-step"].drop(columns=["tau_ref", "tau_totref"])
    b3 = analyse("dynamic", bare, controller=cfg.controller).values["b"][2]
    mass = rack.cart_mass_kg + rack.motor1_mass_kg + rack.motor2_mass_kg
    assert b3 == pytest.approx(b3_from_mass(mass), rel=0.03)


def test_dynamic_refuses_a_negative_mass_and_a_poor_fit(logs):
    cfg, all_logs = logs
    log = all_logs["dynamic"]
    bare = log.drop(columns=["tau_ref", "tau_totref"])
    flipped = bare.assign(tau_m1_ref=-bare["tau_m1_ref"], tau_m2_ref=-bare["tau_m2_ref"])
    with pytest.raises(IdentificationError, match="negative mass"):
        analyse("dynamic", flipped, controller=cfg.controller)
    rng = np.random.default_rng(0)
    cols = ["tau_m1_ref", "tau_m2_ref", "tau_ref", "tau_totref"]
    shuffled = log.copy()
    shuffled[cols] = log[cols].to_numpy()[rng.permutation(len(log))]  # the torques no longer follow the motion
    with pytest.raises(IdentificationError, match=r"R\^2|negative mass|moving mass"):
        analyse("dynamic", shuffled, controller=cfg.controller)


def test_friction_refuses_motors_that_brake(logs):
    cfg, all_logs = logs
    log = all_logs["friction"]
    braking = log.assign(tau_m1_ref=-log["tau_m1_ref"], tau_m2_ref=-log["tau_m2_ref"])
    with pytest.raises(IdentificationError, match="opposes the motion"):
        analyse("friction", braking)


def test_static_friction_warns_about_a_spread_and_a_fast_ramp(rack):
    from dualmotor_cli.identify.static_friction import identify_static_friction, simulate_static_friction_log

    res = identify_static_friction(simulate_static_friction_log(rack, repetitions=2, ramp_permille_s=200.0))
    assert any("faster than 100 permille/s" in w for w in res.warnings)
    assert res.values["static_friction_permille"] > 144.0  # the lag the warning is about
