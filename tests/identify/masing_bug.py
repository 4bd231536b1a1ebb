"""The marker for a known core bug the identification tests run into (imported by the test modules).

``MASING_BUG``: the elasto-plastic LuGre of ``rack/friction.py`` keeps α = 0 ("elastic reloading towards the
last turning point", Masing's rule) even when the bristles have reached the sliding deflection of the current
speed, z_lim = g(|v|)/σ0 < z_peak (the turning point was set at a lower speed, where the Stribeck level g was
higher).  ``lugre_z_update`` then clamps z at z_lim every substep while ``lugre_force_n`` still uses ż = v, so
the body gets a spurious damping force σ1·v (~95 N on a motor at 8 mm/s) until it reverses.  Hard velocity steps
trigger it; the friction experiment then measures 170-1000 permille instead of ~51.  The tests that depend on it
are marked xfail while the probe below finds the bug, and run normally once it is fixed (docs/identification.md
has the three-line fix).  NB: numba's cache of ``sim.simulate_core`` is keyed on sim.py only; after editing
friction.py clear ``dualmotor_cli/__pycache__`` or the core keeps the old friction code.
"""

from __future__ import annotations

import pytest

from dualmotor_cli.rack.params import RackParams, rack_numeric


def core_has_masing_reload_bug() -> bool:
    """True if lugre_alpha treats bristles at the sliding deflection of the current speed as elastic."""
    from dualmotor_cli.rack.friction import lugre_alpha, stribeck_n

    rp = rack_numeric(RackParams())
    v = 0.05  # m/s: well above the Stribeck velocity, g close to F_C
    z_lim = stribeck_n(v, rp.f_break, rp.f_coulomb, rp.v_stribeck) / rp.sigma0
    z_peak = rp.f_break / rp.sigma0  # a turning point left at breakaway
    alpha, _ = lugre_alpha(v, z_lim, z_peak, rp)
    return alpha == 0.0


MASING_BUG = pytest.mark.xfail(
    core_has_masing_reload_bug(),
    reason="core bug: LuGre Masing reload clamps z below z_peak with α = 0, spurious σ1·v damping (masing_bug.py)",
    strict=True,
)

#: For tests where the bug triggers by chance (the trajectories' transients), not by construction: not strict.
MASING_BUG_MAY_TRIGGER = pytest.mark.xfail(
    core_has_masing_reload_bug(),
    reason="core bug (masing_bug.py) may trigger in these transients and corrupt the run",
    strict=False,
)
