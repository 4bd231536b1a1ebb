"""The outlook study (studies/outlook.py): what the lugre feed-forward's controller knows of each member."""

from __future__ import annotations

import pytest

from dualmotor_cli.studies.outlook import BRISTLE_KEYS, STRUCTURES, _dirname, member_bristles
from dualmotor_cli.studies.tune.study import ensemble_members


def _sets(member):
    return dict(s.split("=", 1) for s in member)


def test_identified_bristles_are_what_identify_presliding_measures_on_each_member():
    members = ensemble_members(3, seed=7)
    got = member_bristles("lugre ff (identified)", members)
    for m, g in zip(members, got, strict=True):
        assert g[: len(m)] == m  # the member's rack is untouched
        drawn, given = _sets(m), _sets(g[len(m) :])
        s0 = float(drawn["rack.friction_presliding_stiffness_n_per_um"])
        assert float(given["controller.lugre_ff_stiffness_n_per_um"]) == pytest.approx(s0, rel=0.02)
        for key in ("damping_ratio", "elastic_fraction"):  # each where the experiment resolves it
            if f"controller.lugre_ff_{key}" in given:
                want = float(drawn[f"rack.friction_presliding_{key}"])
                assert float(given[f"controller.lugre_ff_{key}"]) == pytest.approx(want, rel=0.15), key


def test_own_bristles_copy_the_drawn_values_and_other_structures_are_left_alone():
    members = ensemble_members(2, seed=7)
    own = member_bristles("lugre ff (own bristles)", members)
    for m, g in zip(members, own, strict=True):
        drawn, given = _sets(m), _sets(g[len(m) :])
        assert given == {ctrl: drawn[rack] for rack, ctrl in BRISTLE_KEYS.items()}
    assert member_bristles("lugre ff", members) == members
    assert member_bristles("pi", members) == members


def test_every_structure_has_its_own_results_directory():
    names = [_dirname(s) for s in STRUCTURES]
    assert len(set(names)) == len(names)
    assert _dirname("λ_s + handover") == "ls-handover"  # the directories of earlier studies resume
