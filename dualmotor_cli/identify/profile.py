"""A rack profile and the controller's feed-forward from identified values: a twin of the rack that was logged.

``identify all --from-logs DIR --write-rack experiments/racks/NAME.yaml --write-controller FILE`` turns the
identification of a rack's logs into YAML that composes like any configuration file (``--rack NAME``, or
``--config FILE``).  Each value carries a comment saying where it came from -- the experiment, its log file --
and every parameter the experiments cannot determine keeps the value of the base configuration (the resolved
``experiments/rack.yaml``), with a comment saying so.  The inverse of the identification, parameter by
parameter (``k_f`` = 0.388 N per permille on one motor, :data:`~dualmotor_cli.constants.N_PER_PERMILLE`):

- gaps: ``gap_motor{1,2}_um`` are the identified Δp (the estimate includes the mesh compression under the drag
  force, ~0.5 µm on the default rack);
- friction: the rack's steady friction F(v) = F_C + (F_S - F_C) exp(-v/v_S) + F_v v + F_q v² (docs/rack-model.md)
  fitted by least squares to the friction experiment's stationary points, F = 2 k_f |τ| (both motors drive);
  F_S is the breakaway of the static-friction experiment (section 4.4, k_f τ_m1/fric with motor 2 dragged)
  when that log is there, else it is fitted with the rest;
- masses: b3 = M / (2 k_f 1000) (eq. 4.12) gives the total moving mass M -- b3 of the sliding samples, which the
  start-of-motion transients do not bias (:mod:`.dynamic`); the motors' reflected masses cannot be told from the
  cart's by these experiments and keep the base values, the cart takes the rest;
- pre-sliding: σ_0 of the presliding experiment (:mod:`.presliding`), from the chain stiffness with the base rail
  fraction and mesh stiffness, the bristles' damping ratio from the ramps' lag where they resolve it, and their
  elastic fraction from the ramp past the elastic limit (with the base breakaway and Coulomb forces);
- top speed: the back-EMF limit ``no_load_speed_mm_s`` v_0 from the balance 2 k_f u_max (1 - v/v_0) = F(v) at
  the identified top speed with the profile's friction (the measured torque at top speed gives a cross-check).

The controller file holds the identified friction model (eq. 4.7) and b (eq. 4.12) as the feed-forward, and the
identified single-motor static friction as τ_trqctrl of every strategy that has one (the thesis's choice,
section 5.1), and what contact keeping knows of the rack: the identified gaps and b_3 as its observer's inertia.
:func:`kept_defaults` lists what the files leave at the defaults for want of a log.
"""

from __future__ import annotations

import dataclasses
import datetime as _dt
import math
import os
import tempfile
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import yaml

from ..constants import N_PER_PERMILLE
from ..rack.params import RackParams
from .common import Identification

__all__ = [
    "ProfileValue",
    "controller_profile",
    "controller_yaml",
    "fit_rack_friction",
    "kept_defaults",
    "rack_profile",
    "rack_yaml",
    "write_profiles",
]

#: What each experiment determines in the rack profile, and the thesis section it follows.
EXPERIMENT_SECTIONS = {
    "backlash": "backlash experiment (section 2.3, fig. 2.4)",
    "friction": "friction experiment (section 4.3, eq. 4.7)",
    "static-friction": "static-friction experiment (section 4.4)",
    "dynamic": "dynamic experiment (eqs. 4.10-4.12)",
    "top-speed": "top-speed experiment (section 2.2)",
    "presliding": "presliding experiment (LuGre's σ_0, beyond the thesis)",
}


@dataclass(frozen=True)
class ProfileValue:
    """A parameter of the profile: its value, whether it was identified, and the comment written beside it."""

    value: object
    identified: bool
    comment: str


def _src(results: Mapping[str, Identification], exp: str) -> str:
    return f"{EXPERIMENT_SECTIONS[exp]}, {results[exp].source}"


def _stribeck_force_n(p: Mapping, v_mm_s):
    v = np.abs(np.asarray(v_mm_s, dtype=float))
    return (
        p["friction_coulomb_n"]
        + (p["friction_breakaway_n"] - p["friction_coulomb_n"]) * np.exp(-v / p["friction_stribeck_velocity_mm_s"])
        + p["friction_viscous_n_per_mm_s"] * v
        + p["friction_quadratic_n_per_mm2_s2"] * v * v
    )


def fit_rack_friction(v_mm_s, force_n, breakaway_n: float | None = None) -> tuple[dict, float]:
    """Least-squares fit of the rack's steady friction curve to stationary points (relative residuals).

    Parameters
    ----------
    v_mm_s, force_n : arrays
        Speeds and total friction forces of the stationary points.
    breakaway_n : float, optional
        F_S, if measured separately (held fixed); else fitted.

    Returns
    -------
    (dict, float)
        The ``friction_*`` rack parameters and the largest relative deviation of the fit from the points.
    """
    from scipy.optimize import least_squares

    v = np.abs(np.asarray(v_mm_s, dtype=float))
    f = np.abs(np.asarray(force_n, dtype=float))
    order = np.argsort(v)
    v, f = v[order], f[order]
    fast = v >= np.median(v)
    # start: a parabola through the fast points (Coulomb, viscous, quadratic), the slowest point as F_S
    q, lin, c = np.polyfit(v[fast], f[fast], 2) if fast.sum() >= 3 else (0.0, 0.0, float(np.min(f)))
    fs0 = float(f[0]) if breakaway_n is None else float(breakaway_n)
    x0 = [max(c, 1e-3), 2.0, lin, q] + ([max(fs0, c)] if breakaway_n is None else [])
    lb = [0.0, 1e-3, -np.inf, -np.inf] + ([0.0] if breakaway_n is None else [])

    def params(x):
        fs = x[4] if breakaway_n is None else breakaway_n
        return {
            "friction_breakaway_n": float(fs),
            "friction_coulomb_n": float(x[0]),
            "friction_stribeck_velocity_mm_s": float(x[1]),
            "friction_viscous_n_per_mm_s": float(x[2]),
            "friction_quadratic_n_per_mm2_s2": float(x[3]),
        }

    res = least_squares(lambda x: _stribeck_force_n(params(x), v) / f - 1.0, x0, bounds=(lb, np.inf))
    out = params(res.x)
    if out["friction_breakaway_n"] < out["friction_coulomb_n"]:  # a rising low-speed end: no Stribeck dip
        out["friction_breakaway_n"] = out["friction_coulomb_n"]
    return out, float(np.max(np.abs(res.fun)))


def _g(x: float, digits: int = 6) -> float:
    return float(f"{x:.{digits}g}")


def rack_profile(results: Mapping[str, Identification], base: RackParams | None = None) -> dict[str, ProfileValue]:
    """Every rack parameter: identified where an experiment determines it, else the base value (commented).

    Parameters
    ----------
    results : mapping
        Experiment -> identification, any subset of :data:`~dualmotor_cli.identify.names.EXPERIMENTS`.
    base : RackParams
        The rack whose values are kept where nothing was identified (the resolved configuration's).
    """
    base = base or RackParams()
    out: dict[str, ProfileValue] = {}
    kf = N_PER_PERMILLE
    if "backlash" in results:
        v = results["backlash"].values
        for i in (1, 2):
            out[f"gap_motor{i}_um"] = ProfileValue(
                _g(v[f"gap_motor{i}_um"]), True,
                f"{_src(results, 'backlash')}; includes the mesh compression under the drag force",
            )  # fmt: skip
    breakaway = None
    if "static-friction" in results:
        v = results["static-friction"].values
        each = np.asarray(v["static_friction_each_permille"], dtype=float)
        dragged = np.array([d is True for d in v.get("static_friction_motor2_dragged", [None] * each.size)])
        if dragged.any():
            breakaway = kf * float(np.mean(each[dragged]))
            how = f"k_f x {np.mean(each[dragged]):.1f} permille, the ramps that dragged motor 2 (the whole rack)"
        else:  # only rail and motor 1 broke away: scale by their share
            share = base.friction_rail_fraction + 0.5 * (1.0 - base.friction_rail_fraction)
            breakaway = kf * float(np.mean(each)) / share
            how = (f"k_f x {np.mean(each):.1f} permille / {share:g} (motor 2 was never dragged: rail and motor 1 "
                   "only, with the base rail fraction)")  # fmt: skip
        out["friction_breakaway_n"] = ProfileValue(_g(breakaway), True, f"{_src(results, 'static-friction')}: {how}")
    if "friction" in results:
        pts = results["friction"].tables["stationary_points"]
        pts = pts[pts["used_in_fit"] > 0] if "used_in_fit" in pts else pts
        fit, dev = fit_rack_friction(pts["v_mm_s"], 2.0 * kf * pts["tau_permille"], breakaway)
        src = _src(results, "friction")
        how = f"F(v) fitted to {len(pts)} stationary points, largest deviation {100 * dev:.2f} %"
        for key, val in fit.items():
            if key == "friction_breakaway_n" and breakaway is not None:
                continue
            out[key] = ProfileValue(_g(val), True, f"{src}: {how}")
    if "dynamic" in results:
        dv = results["dynamic"].values
        b3 = float(dv.get("b_sliding", dv["b"])[2])  # the sliding samples' fit: unbiased by start-of-motion
        mass = b3 * 2.0 * kf * 1000.0
        m1, m2 = base.motor1_mass_kg, base.motor2_mass_kg
        cart = mass - m1 - m2
        src = _src(results, "dynamic")
        if cart < 0.5 * mass:  # the base motor masses do not fit this total: keep the base proportions
            scale = mass / (base.cart_mass_kg + m1 + m2)
            cart, m1, m2 = base.cart_mass_kg * scale, m1 * scale, m2 * scale
            note = "the base split scaled to the total"
            for i, m in ((1, m1), (2, m2)):
                out[f"motor{i}_mass_kg"] = ProfileValue(_g(m), True, f"{src}: total {mass:.1f} kg, {note}")
        else:
            note = "the total minus the motors' reflected masses (kept at the base values)"
        which = "b3 of the sliding samples" if "b_sliding" in dv else "b3"
        out["cart_mass_kg"] = ProfileValue(_g(cart), True, f"{src}: {which} = {b3:.5g} gives {mass:.1f} kg in all, "
                                           f"{note}")  # fmt: skip
    if "top-speed" in results:
        v = results["top-speed"].values
        v_top = float(v["top_speed_mm_s"])
        merged = {k: (out[k].value if k in out else getattr(base, k)) for k in (
            "friction_breakaway_n", "friction_coulomb_n", "friction_stribeck_velocity_mm_s",
            "friction_viscous_n_per_mm_s", "friction_quadratic_n_per_mm2_s2")}  # fmt: skip
        drive = 2.0 * kf * base.torque_limit_permille
        frac = float(_stribeck_force_n(merged, v_top)) / drive
        tau = float(v.get("top_speed_tau_meas_permille", math.nan))
        cross = v_top / (1.0 - tau / base.torque_limit_permille) if 0 < tau < base.torque_limit_permille else math.nan
        if 0.0 < frac < 1.0:
            out["no_load_speed_mm_s"] = ProfileValue(
                _g(v_top / (1.0 - frac)), True,
                f"{_src(results, 'top-speed')}: {v_top:.1f} mm/s where both drives balance the friction; the measured "
                f"torque at top speed ({tau:.0f} permille) gives {cross:.1f}",
            )  # fmt: skip
    if "presliding" in results:
        v = results["presliding"].values
        out["friction_presliding_stiffness_n_per_um"] = ProfileValue(
            _g(v["presliding_stiffness_n_per_um"], 4), True,
            f"{_src(results, 'presliding')}: chain stiffness {v['presliding_chain_stiffness_n_per_um']:.4g} N/um "
            f"less the motors' bristles behind {v['presliding_series_stiffness_n_per_um']:.4g} N/um of mesh (and "
            f"gearbox), rail fraction {v['presliding_rail_fraction']:g}",
        )  # fmt: skip
        src = _src(results, "presliding")
        optional = (
            ("friction_presliding_damping_ratio", "presliding_damping_ratio",
             lambda: f"{src}: the ramps' lag, σ_1 = {v['presliding_damping_n_s_per_um']:.4g} N s/um less the drives' "
                     "lag, on the configuration's masses"),
            ("friction_presliding_elastic_fraction", "presliding_elastic_fraction",
             lambda: f"{src}: where the ramp to {v['presliding_limit_force_n']:.3g} N leaves the elastic line, with "
                     "the base breakaway and Coulomb forces"),
        )  # fmt: skip
        for key, name, comment in optional:  # each only where the log resolves it
            if v.get(name) is not None:
                out[key] = ProfileValue(_g(v[name], 4), True, comment())
    for f in dataclasses.fields(RackParams):
        if f.name not in out:
            out[f.name] = ProfileValue(getattr(base, f.name), False, _default_comment(f.name, results))
    return {f.name: out[f.name] for f in dataclasses.fields(RackParams)}


def _default_comment(name: str, results: Mapping) -> str:
    needs = {
        "gap_motor1_um": "backlash", "gap_motor2_um": "backlash", "cart_mass_kg": "dynamic",
        "friction_breakaway_n": "static-friction", "friction_coulomb_n": "friction",
        "friction_stribeck_velocity_mm_s": "friction", "friction_viscous_n_per_mm_s": "friction",
        "friction_quadratic_n_per_mm2_s2": "friction", "no_load_speed_mm_s": "top-speed",
        "friction_presliding_stiffness_n_per_um": "presliding",
    }  # fmt: skip
    if name in needs and needs[name] not in results:
        return f"base value: no {needs[name]} log"
    return "base value: the identification experiments do not determine it"


def _yaml_scalar(v) -> str:
    if isinstance(v, tuple):
        v = list(v)
    return yaml.safe_dump(v, default_flow_style=True, width=10_000).strip().removesuffix("...").strip()


def _header(lines: list[str], title: str, results: Mapping[str, Identification], command: str, use: str) -> None:
    now = _dt.datetime.now().astimezone().isoformat(timespec="seconds")
    lines += [f"# {title}", f"# Written {now} by: {command}", "# Logs:"]
    for exp in EXPERIMENT_SECTIONS:
        if exp in results:
            info = results[exp].log_info or {}
            fmt = info.get("format", "raw")
            rep = f", {len(info.get('repairs', []))} repaired" if info.get("repairs") else ""
            lines.append(f"#   {exp}: {results[exp].source} ({fmt}, {info.get('samples', len(results[exp].log))} "
                         f"samples{rep})")  # fmt: skip
        else:
            lines.append(f"#   {exp}: none")
    lines.append(f"# Use: {use}")


def rack_yaml(profile: Mapping[str, ProfileValue], results: Mapping[str, Identification], *, command: str = "",
              use: str = "") -> str:  # fmt: skip
    """The rack profile as commented YAML (``rack:`` section): identified values first, then the base ones."""
    lines: list[str] = []
    _header(lines, "Rack profile identified from logs of a rack (dualmotor identify all --from-logs)", results,
            command, use)  # fmt: skip
    lines += [
        "# 'identified' values come from the logs; 'base value' keeps the configuration's value (experiments/",
        "# rack.yaml) where these experiments cannot determine the parameter.",
        "rack:",
    ]
    width = max(len(k) + len(_yaml_scalar(v.value)) for k, v in profile.items()) + 5
    for group, identified in (("identified", True), ("not identified: base values", False)):
        lines.append(f"  # --- {group}")
        for key, pv in profile.items():
            if pv.identified == identified:
                text = f"  {key}: {_yaml_scalar(pv.value)}"
                tag = "identified: " if identified else ""
                lines.append(f"{text.ljust(width)} # {tag}{pv.comment}")
    return "\n".join(lines) + "\n"


def controller_profile(results: Mapping[str, Identification]) -> dict[str, dict[str, ProfileValue]]:
    """``{"controller": {...}, "strategy.<name>": {...}}``: the identified feed-forward and τ_trqctrl."""
    from ..strategies import REGISTRY
    from ..strategies.base import param_index

    ctrl: dict[str, ProfileValue] = {}
    if "friction" in results:
        v = results["friction"].values
        src = _src(results, "friction")
        ctrl["friction_poly1_permille"] = ProfileValue([_g(x) for x in v["friction_poly1"]], True, src)
        ctrl["friction_poly2_permille"] = ProfileValue([_g(x) for x in v["friction_poly2"]], True, src)
        ctrl["friction_breakpoint_mm_s"] = ProfileValue(_g(v["friction_breakpoint_mm_s"]), True, src)
    if "dynamic" in results:
        ctrl["dynamic_b"] = ProfileValue([_g(x) for x in results["dynamic"].values["b"]], True,
                                         _src(results, "dynamic"))  # fmt: skip
    out: dict[str, dict[str, ProfileValue]] = {"controller": ctrl}
    # what a strategy knows of the rack: τ_trqctrl (static friction), the gaps and the observer's b_3 (contact
    # keeping's); a strategy gets each that it declares
    known: dict[str, ProfileValue] = {}
    if "static-friction" in results:
        tau = _g(results["static-friction"].values["static_friction_permille"], 4)
        src = f"{_src(results, 'static-friction')}: the single-motor static friction (eq. 5.1, section 5.1)"
        known["tau_trqctrl_permille"] = ProfileValue(tau, True, src)
    if "backlash" in results:
        v = results["backlash"].values
        for i in (1, 2):
            known[f"gap_motor{i}_um"] = ProfileValue(_g(v[f"gap_motor{i}_um"]), True,
                                                     f"{_src(results, 'backlash')}: Δp_{i} (section 2.3)")  # fmt: skip
    if "dynamic" in results:
        b3 = _g(results["dynamic"].values["b"][2])
        src = f"{_src(results, 'dynamic')}: b_3 (eq. 4.12)"
        known["observer_inertia_permille_per_mm_s2"] = ProfileValue(b3, True, src)
    for name, strat in REGISTRY.items():
        mine = {k: pv for k, pv in known.items() if k in param_index(strat.params_cls)}
        if mine:
            out[f"strategy.{name}"] = mine
    return out


#: What the controller file holds, by the log it needs: (experiment, what stays the default without it).
CONTROLLER_NEEDS = (
    ("friction", "the friction feed-forward (eq. 4.7)"),
    ("dynamic", "the dynamic feed-forward b (eq. 4.12) and contact keeping's observer b_3"),
    ("static-friction", "τ_trqctrl of every strategy that has one"),
    ("backlash", "contact keeping's gaps"),
)


def kept_defaults(results: Mapping[str, Identification], base: RackParams | None = None) -> dict[str, list[str]]:
    """``{"rack": [...], "controller": [...]}``: what the written profiles leave at the defaults (not identified
    from these logs), so the terminal can say so (a missing log is otherwise silent)."""
    # the rack parameters a missing log would have identified (the others no log determines: the file says so)
    rack = [k for k, pv in rack_profile(results, base).items() if pv.comment.startswith("base value: no ")]
    controller = [what for exp, what in CONTROLLER_NEEDS if exp not in results]
    return {"rack": rack, "controller": controller}


def controller_yaml(profile: Mapping[str, Mapping[str, ProfileValue]], results: Mapping[str, Identification], *,
                    command: str = "", use: str = "") -> str:  # fmt: skip
    """The controller's identified feed-forward as commented YAML (``controller:`` and ``strategy:`` sections)."""
    lines: list[str] = []
    _header(lines, "Controller feed-forward identified from logs of a rack (dualmotor identify all --from-logs)",
            results, command, use)  # fmt: skip
    ctrl = profile.get("controller", {})
    lines.append("controller:" if ctrl else "# controller: nothing identified (no friction or dynamic log)")
    for missing, keys in (("friction", "friction model (eq. 4.7)"), ("dynamic", "b (eq. 4.12)")):
        if missing not in results:
            lines.append(f"  # {keys}: not identified (no {missing} log): the preset's stays")
    for key, pv in ctrl.items():
        lines.append(f"  {key}: {_yaml_scalar(pv.value)}  # identified: {pv.comment}")
    strategies = {k.split(".", 1)[1]: v for k, v in profile.items() if k.startswith("strategy.")}
    if strategies:
        lines.append("strategy:")
        for name, keys in strategies.items():
            lines.append(f"  {name}:")
            for key, pv in keys.items():
                lines.append(f"    {key}: {_yaml_scalar(pv.value)}  # identified: {pv.comment}")
    return "\n".join(lines) + "\n"


def write_profiles(
    results: Mapping[str, Identification],
    base: RackParams,
    *,
    rack_path: str | os.PathLike | None = None,
    controller_path: str | os.PathLike | None = None,
    command: str = "",
    exp_dir: str | os.PathLike | None = None,
) -> dict[str, Path]:
    """Write the rack profile and/or the controller file; both are composed onto the configuration first (as
    ``--config`` files of ``step``) so that what is written loads, then each is renamed into place.

    Raises
    ------
    ConfigError
        A profile that would not validate; nothing is written then.
    """
    from .. import run as runner

    texts: dict[str, tuple[Path, str]] = {}
    if rack_path is not None:
        rp = Path(rack_path)
        use = f"dualmotor run step --config {rp}"
        if rp.parent.name == "racks":
            use = f"dualmotor run step --rack {rp.stem}  (or --config {rp})"
        texts["rack"] = (rp, rack_yaml(rack_profile(results, base), results, command=command, use=use))
    if controller_path is not None:
        cp = Path(controller_path)
        text = controller_yaml(controller_profile(results), results, command=command,
                               use=f"dualmotor run step --config {cp}")  # fmt: skip
        texts["controller"] = (cp, text)
    tmp: dict[str, Path] = {}
    try:
        for key, (path, text) in texts.items():
            path.parent.mkdir(parents=True, exist_ok=True)
            fd, name = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp.yaml")
            with os.fdopen(fd, "w", encoding="utf-8") as f:
                f.write(text)
            tmp[key] = Path(name)
        runner.resolve("step", list(tmp.values()), exp_dir=exp_dir)  # the files load as a configuration
        for key, (path, _) in texts.items():
            os.replace(tmp.pop(key), path)
    finally:
        for leftover in tmp.values():
            leftover.unlink(missing_ok=True)
    return {key: path for key, (path, _) in texts.items()}
