"""load_results on an ensemble sweep's directory: the drawn keys are pooled, each run knows its member."""

from __future__ import annotations

import csv

import yaml

from dualmotor_cli.chapter6.load import POOLED_KEYS, load_results


def test_ensemble_keys_of_sweep_yaml_are_pooled_and_runs_carry_their_member(tmp_path):
    (tmp_path / "sweep.yaml").write_text(
        yaml.safe_dump(
            {
                "name": "e",
                "experiments": ["step"],
                "repetition_key": "scenario.seed",
                "ensemble": {
                    "members": 2,
                    "seed": 0,
                    "sampler": "sobol",
                    "parameters": {
                        "rack.mesh_damping_ratio": {"dist": "uniform", "low": 0.2, "high": 1.0},
                        "rack.motor1_mass_kg": {
                            "dist": "uniform",
                            "low": 5.0,
                            "high": 15.0,
                            "derived": {"rack.cart_mass_kg": {"scale": -2.0, "offset": 383.0}},
                        },
                    },
                },
            }
        )
    )
    cols = ["experiment", "strategy", "lambda", "sign", "initial_sign", "repetition", "overrides", "member",
            "rack.mesh_damping_ratio", "status", "run_dir", "iae_mm_s"]  # fmt: skip
    with open(tmp_path / "summary.csv", "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(cols)
        for m, zeta in ((0, 0.3), (1, 0.8)):
            w.writerow(["step", "none", "none", "", "", 0, "", m, zeta, "ok", "", 0.001 * (m + 1)])
        w.writerow(["step", "none", "none", "", "", 0, "", "", "", "failed", "", ""])
    res = load_results(tmp_path)
    assert res.pooled_keys[: len(POOLED_KEYS)] == POOLED_KEYS
    assert {"rack.mesh_damping_ratio", "rack.motor1_mass_kg", "rack.cart_mass_kg"} <= set(res.pooled_keys)
    assert [r.member for r in res.runs] == [0, 1]
    assert len(res.failed) == 1


def test_without_an_ensemble_members_are_none_and_nothing_more_is_pooled(tmp_path):
    with open(tmp_path / "summary.csv", "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(["experiment", "strategy", "lambda", "sign", "initial_sign", "repetition", "overrides", "status"])
        w.writerow(["step", "none", "none", "", "", 0, "", "ok"])
    res = load_results(tmp_path)
    assert res.pooled_keys == POOLED_KEYS and [r.member for r in res.runs] == [None]
