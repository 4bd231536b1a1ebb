"""Disturbance scenarios: the external force on the cart (thesis section 6.2 and its outlook, section 8.1).

A scenario is a force that is applied at ``t_on_s``, held, and removed at ``t_off_s``.  Two profiles:

- ``trapezoid`` (default): edges of ``rise_s``/``fall_s`` (zero is a true step), linear ramps or raised-cosine
  (smooth) ramps, and the full force held in between.  The thesis's hand-hung weight evidently came on over a
  fraction of a second (see ``docs/chapter6.md``), so the edge time is a parameter.  A slow linear ramp with
  ``t_off_s: null`` is the stiffness experiment's load.
- ``half_sine``: ``F sin(π (t - t_on) / (t_off - t_on))`` between ``t_on_s`` and ``t_off_s`` (a smooth,
  repeatable pulse, section 8.1); ``rise_s``/``fall_s`` are not used.

**Direction relative to motor 2** (the thesis's cases sign(τ_m2(0)) = ±sign(F_D), section 6.2).  With
``force_sign_relative_to_motor2: same`` or ``opposite`` the sign of ``force_n`` is ignored and the force is given
the sign (or the opposite sign) of motor 2's torque command at the instant the force starts, found by simulating
the run up to ``t_on_s`` first (the run is causal, so that prefix is the run's own).  This makes the cases
meaningful for every strategy: after a positive step motor 2 holds about -143 permille under the thesis's
sign_trqctrl/av (it opposes the motion) but about +70 permille without compensation (the friction feed-forward
and the integral that both motors hold at rest).  ``auto`` (the default) takes the case from the active
strategy's ``initial_sign`` if it has one set to same/opposite, else the force keeps the sign of ``force_n``.

**Repetitions** (the thesis repeated each weight case three times, with poor repeatability).  With ``seed`` set,
the start and end times are shifted by independent uniform draws in ±``timing_jitter_s`` and the edge times are
scaled by 1 + draws in ±``rise_jitter_fraction``: repetition k is ``--set scenario.seed=k``.  The draws are made by
:func:`effective_scenario`; ``seed: null`` means no jitter.  The configuration keeps the nominal values; the
effective ones are reported in the run's metrics (``scenario_*``).

**Open-loop torques** (section ``open_loop``, :class:`OpenLoopParams`; ``kind: none`` by default).  An
identification experiment drives the motors with torque references of its own instead of the controller's:
``torque_ramp`` is the presliding experiment's slow ramp below breakaway (:func:`open_loop_torque_permille`; the
analysis is :mod:`dualmotor_cli.identify.presliding`).
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

import numpy as np

from .defaults import from_yaml, param

PROFILES = ("trapezoid", "half_sine")
RELATIVE = ("auto", "none", "same", "opposite")
OPEN_LOOP_KINDS = ("none", "torque_ramp")


@dataclass(frozen=True)
@from_yaml("scenario")
class ScenarioParams:
    """External force profile on the cart."""

    force_n: float = param("N", "force while applied (signed; 0: no disturbance)")
    t_on_s: float = param("s", "time the force starts to come on", min=0)
    t_off_s: float | None = param("s", "time the force starts to go off (null: held to the end)", min=0)
    rise_s: float = param("s", "edge time when applied (0: a true step)", min=0)
    fall_s: float = param("s", "edge time when removed (0: a true step)", min=0)
    edge: str = param("", "edge shape: linear ramp or raised cosine", choices=("linear", "cosine"))
    profile: str = param(
        "", "trapezoid (edges rise_s/fall_s, held between) or half_sine (t_on..t_off)", choices=PROFILES
    )
    force_sign_relative_to_motor2: str = param(
        "",
        "same/opposite: the force gets the sign (or the opposite sign) of motor 2's torque at t_on (thesis 6.2: "
        "sign(τ_m2(0)) = ±sign(F_D)); none: the sign of force_n; auto: the active strategy's initial_sign if "
        "same/opposite, else none",
        choices=RELATIVE,
    )
    seed: int | None = param("", "repetition seed of the timing and rise-time jitter (null: no jitter)", min=0)
    timing_jitter_s: float = param("s", "t_on_s and t_off_s each shifted by a uniform draw in ±this", min=0)
    rise_jitter_fraction: float = param(
        "", "rise_s and fall_s each scaled by 1 + a uniform draw in ±this (a true step stays one)", min=0, lt=1
    )

    def __post_init__(self):
        if self.t_off_s is not None and self.t_off_s < self.t_on_s + self.rise_s:
            raise ValueError("t_off_s must be at or after t_on_s + rise_s (the force must finish coming on)")
        if self.profile == "half_sine" and (self.t_off_s is None or self.t_off_s <= self.t_on_s):
            raise ValueError("profile half_sine needs t_off_s after t_on_s (the pulse lasts t_on_s..t_off_s)")


def effective_scenario(sc: ScenarioParams) -> ScenarioParams:
    """The scenario with its repetition jitter applied (``sc`` itself when ``seed`` is null or no jitter is set).

    Draws, in this order, from ``numpy.random.default_rng(seed)``: the shifts of ``t_on_s`` and ``t_off_s``
    (uniform in ±``timing_jitter_s``), then the factors of ``rise_s`` and ``fall_s`` (1 + uniform in
    ±``rise_jitter_fraction``).  Times are clipped at 0, ``t_off_s`` at ``t_on_s + rise_s`` so the force still finishes
    coming on before it goes off.  The result has ``seed: null``, so applying this twice jitters once.
    """
    if sc.seed is None or (sc.timing_jitter_s == 0 and sc.rise_jitter_fraction == 0):
        return sc
    rng = np.random.default_rng(sc.seed)
    d_on, d_off = rng.uniform(-1.0, 1.0, 2) * sc.timing_jitter_s
    g_rise, g_fall = 1.0 + rng.uniform(-1.0, 1.0, 2) * sc.rise_jitter_fraction
    t_on = max(0.0, sc.t_on_s + float(d_on))
    rise = sc.rise_s * float(g_rise)
    fall = sc.fall_s * float(g_fall)
    t_off = None
    if sc.t_off_s is not None:
        t_off = max(t_on + rise, sc.t_off_s + float(d_off))
        if sc.profile == "half_sine":
            t_off = max(t_off, t_on + 1e-3)
    return dataclasses.replace(sc, t_on_s=t_on, t_off_s=t_off, rise_s=rise, fall_s=fall, seed=None)


def _edge(u: np.ndarray, shape: str) -> np.ndarray:
    u = np.clip(u, 0.0, 1.0)
    if shape == "cosine":
        return 0.5 - 0.5 * np.cos(math.pi * u)
    return u


def force_profile_n(t_s: np.ndarray, sc: ScenarioParams) -> np.ndarray:
    """External force [N] at the sample times ``t_s`` for scenario ``sc`` (held over each 1 ms sample).

    The jitter is not applied here: pass :func:`effective_scenario` ``(sc)`` for a repetition.

    Parameters
    ----------
    t_s : array
        Sample times [s].
    sc : ScenarioParams

    Returns
    -------
    array
        Force [N]; exactly 0 before ``t_on_s`` and after the fall (or the half-sine) has ended.
    """
    t = np.asarray(t_s, dtype=float)
    if sc.force_n == 0.0:
        return np.zeros_like(t)
    if sc.profile == "half_sine":
        span = sc.t_off_s - sc.t_on_s
        inside = (t >= sc.t_on_s) & (t < sc.t_off_s)
        return np.where(inside, sc.force_n * np.sin(math.pi * np.clip((t - sc.t_on_s) / span, 0.0, 1.0)), 0.0)
    on = np.where(t >= sc.t_on_s, 1.0, 0.0) if sc.rise_s == 0 else _edge((t - sc.t_on_s) / sc.rise_s, sc.edge)
    if sc.t_off_s is not None:
        if sc.fall_s == 0:
            on = np.where(t >= sc.t_off_s, 0.0, on)
        else:
            on = on * (1.0 - _edge((t - sc.t_off_s) / sc.fall_s, sc.edge))
    return sc.force_n * on


def force_sign(sc: ScenarioParams) -> float:
    """Sign of the scenario's disturbance (+1, -1, or 0 without one), given to strategies."""
    return float(np.sign(sc.force_n))


def relative_case(sc: ScenarioParams, strategy_params) -> str:
    """``same``, ``opposite`` or ``none``: how the force's sign is set (resolves ``auto``, see module doc)."""
    mode = sc.force_sign_relative_to_motor2
    if mode == "auto":
        init = getattr(strategy_params, "initial_sign", "none")
        mode = init if init in ("same", "opposite") else "none"
    return mode


def with_force_sign(sc: ScenarioParams, sign: float) -> ScenarioParams:
    """``sc`` with ``force_n`` given the sign ``sign`` (+1 or -1)."""
    return dataclasses.replace(sc, force_n=math.copysign(abs(sc.force_n), sign))


@dataclass(frozen=True)
@from_yaml("open_loop")
class OpenLoopParams:
    """Torque references that replace the controller's (an identification experiment run open loop)."""

    kind: str = param("", "none: the controller drives; torque_ramp: the presliding ramp", choices=OPEN_LOOP_KINDS)
    preload_permille: float = param("permille", "each motor's torque the ramp starts and ends at (flanks closed)",
                                    min=0, max=1000)  # fmt: skip
    peak_permille: float = param("permille", "each motor's torque at the top of a ramp", min=0, max=1000)
    ramp_s: float = param("s", "time from preload to peak (and back)", gt=0)
    hold_s: float = param("s", "hold at the peak and at the preload", min=0)
    cycles: int = param("", "ramps up and down", min=0, max=1000)
    limit_peak_permille: float | None = param(
        "permille", "each motor's torque at the top of a last, slower-rising ramp past the bristles' elastic limit "
        "(null, or not above peak_permille: none)", min=0, max=1000, default=None,
    )  # fmt: skip
    sign: int = param("", "direction the motors push (the default rack's pinions start on the +1 flanks)",
                      choices=(-1, 1))  # fmt: skip

    def __post_init__(self):
        if self.peak_permille < self.preload_permille:
            raise ValueError("peak_permille must be at least preload_permille (the ramp rises from the preload)")


def open_loop_torque_permille(op: OpenLoopParams, n: int | None = None) -> np.ndarray | None:
    """(N, 2) torque references of an open-loop experiment (None for ``kind: none``), 1 ms samples.

    ``torque_ramp``: both motors alike, 0 for 0.5 s, up to the preload over 1 s, held 1 s, ``cycles`` x (up to
    the peak over ``ramp_s``, held ``hold_s``, down to the preload, held), then, if ``limit_peak_permille`` is above
    the peak, once up to it and back at the cycles' rate (:func:`limit_ramp_s`), held as they are, down to 0 over
    1 s, 0 for 0.5 s; the sign ``sign``.  With ``n`` the array has ``n`` rows: cut, or held at 0 after the
    profile's end.
    """
    if op.kind == "none":
        return None
    h = 1e-3

    def ramp(a, b, t_s):
        k = int(round(t_s / h))
        return a + (b - a) * np.arange(1, k + 1) / k

    def hold(v, t_s):
        return np.full(int(round(t_s / h)), float(v))

    pre, peak = float(op.preload_permille), float(op.peak_permille)
    parts = [hold(0.0, 0.5), ramp(0.0, pre, 1.0), hold(pre, 1.0)]
    for _ in range(op.cycles):
        parts += [ramp(pre, peak, op.ramp_s), hold(peak, op.hold_s), ramp(peak, pre, op.ramp_s), hold(pre, op.hold_s)]
    t_lim = limit_ramp_s(op)
    if t_lim:
        top = float(op.limit_peak_permille)
        parts += [ramp(pre, top, t_lim), hold(top, op.hold_s), ramp(top, pre, t_lim), hold(pre, op.hold_s)]
    parts += [ramp(pre, 0.0, 1.0), hold(0.0, 0.5)]
    tau = float(op.sign) * np.concatenate(parts)
    if n is not None:
        tau = np.concatenate([tau[:n], np.zeros(max(n - tau.size, 0))])
    return np.column_stack([tau, tau])


def limit_ramp_s(op: OpenLoopParams) -> float:
    """How long the ramp past the elastic limit rises [s]: the cycles' rate (peak - preload) / ramp_s, so it is as
    quasi-static as they are; 0 when there is none (``limit_peak_permille`` null or not above the peak, or no
    cycles: the analysis tells the elastic ramps from it by their lower top)."""
    if op.limit_peak_permille is None or op.limit_peak_permille <= op.peak_permille or op.cycles == 0:
        return 0.0
    rate = (op.peak_permille - op.preload_permille) / op.ramp_s
    if rate <= 0.0:
        return op.ramp_s
    return round((op.limit_peak_permille - op.preload_permille) / rate, 3)


def open_loop_duration_s(op: OpenLoopParams) -> float | None:
    """How long :func:`open_loop_torque_permille`'s profile lasts [s] (None for ``kind: none``)."""
    if op.kind == "none":
        return None
    t_lim = limit_ramp_s(op)
    return 4.0 + op.cycles * 2.0 * (op.ramp_s + op.hold_s) + (2.0 * (t_lim + op.hold_s) if t_lim else 0.0)
