"""Every identification on logs with the defects of a real recording still meets its calibration tolerance."""

from __future__ import annotations

import numpy as np
import pytest

from dualmotor_cli import run as runner
from dualmotor_cli.identify import EXPERIMENTS, analyse, pipeline, simulate_log, targets
from dualmotor_cli.identify.noise import add_recording_defects
from dualmotor_cli.logs import RawLogError, check_raw_log, validate_raw_log

CLOSED_LOOP = ("friction", "dynamic")  # the controller passes encoder noise on to its torque references


class _Clean(dict):
    def __missing__(self, name):
        self[name] = simulate_log(name, self.cfg.rack, self.cfg.controller)
        return self[name]


@pytest.fixture(scope="module")
def clean():
    """Each experiment's clean log on the default rack, simulated when first asked for."""
    logs = _Clean()
    logs.cfg = runner.resolve("step")
    return logs.cfg, logs


def test_a_noisy_top_speed_log_still_meets_its_tolerance(clean):
    """The fast loop's representative of the test below (the shortest log)."""
    cfg, logs = clean
    log, _ = check_raw_log(add_recording_defects(logs["top-speed"], 7), repair=True)
    res = analyse("top-speed", log, controller=cfg.controller)
    checks = [
        c for c in targets.calibration_checks(pipeline.identified_values({"top-speed": res})) if c["pass"] is not None
    ]
    assert checks and all(c["pass"] for c in checks)


def test_the_defects_are_what_a_real_recording_has(clean):
    _, logs = clean
    log = logs["top-speed"]
    noisy = add_recording_defects(log, 3, lost_samples=4, repeated_samples=2)
    assert len(noisy) == len(log) - 4 + 2
    with pytest.raises(RawLogError, match="--repair"):
        validate_raw_log(noisy)
    fixed, info = check_raw_log(noisy, repair=True)
    assert sorted(r.kind for r in info.repairs) == ["missing"] * 4 + ["repeated"] * 2
    assert len(fixed) == len(log)
    jitter = fixed["motor1_ticks"].to_numpy() - log["motor1_ticks"].to_numpy()
    assert 0 < np.abs(jitter).max() <= 2 + 2  # ±2 ticks, interpolated neighbours of a lost frame add at most 2
    tau = fixed["tau_m1_meas"].to_numpy() - log["tau_m1_meas"].to_numpy()
    assert np.abs(tau).max() <= 6 and np.abs(fixed["tau_m1_meas"]).max() > 1000  # beyond the limit near full torque
    assert any("beyond ±1000" in w for w in info.warnings)
    np.testing.assert_array_equal(fixed["tau_m1_ref"], log["tau_m1_ref"])  # open loop: what the PLC sent


@pytest.mark.slow
@pytest.mark.parametrize("seed", [0, 1])
@pytest.mark.parametrize("experiment", EXPERIMENTS)
def test_each_identification_meets_its_calibration_tolerance_on_a_noisy_log(clean, experiment, seed):
    cfg, logs = clean
    noisy = add_recording_defects(logs[experiment], seed, closed_loop=experiment in CLOSED_LOOP)
    log, info = check_raw_log(noisy, repair=True)
    assert len(info.repairs) == 6
    res = analyse(experiment, log, controller=cfg.controller)
    identified = pipeline.identified_values({experiment: res})
    checks = [c for c in targets.calibration_checks(identified, rack=cfg.rack) if c["pass"] is not None]
    assert checks and all(c["pass"] for c in checks), checks
    # and the noise moved the result by little against the clean log's (well inside the tolerance)
    ref = pipeline.identified_values({experiment: analyse(experiment, logs[experiment], controller=cfg.controller)})
    for c in checks:
        clean_row = next(r for r in targets.calibration_checks(ref, rack=cfg.rack) if r["quantity"] == c["quantity"])
        assert abs(c["deviation_pct"] - clean_row["deviation_pct"]) < 0.25 * c["tolerance_pct"], (c, clean_row)
