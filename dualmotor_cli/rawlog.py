"""Raw logs: the rack's I/O in the raw units of thesis table 2.1, one row per 1 ms sample.

A raw log is what a PLC on the real test rack can record (the TwinCAT variables of table 2.1), so the
identification experiments of :mod:`dualmotor_cli.identify` run the same analysis on a recording of the real
rack and on a log the simulator writes.  Format (CSV with a header row, any column order):

=================  ======  ====================================================================
column             type    meaning
=================  ======  ====================================================================
``t_ms``           int     sample time [ms]; consecutive rows differ by exactly 1 (h = 1 ms)
``cart_ticks``     UDINT   linear encoder, 1.953727e-5 mm per tick, 0 .. 2^32-1 (wraps)
``motor1_ticks``   DINT    motor 1 encoder, 3.131442945e-4 mm of rack travel per tick
``motor2_ticks``   DINT    motor 2 encoder
``tau_m1_meas``    INT     measured torque of motor 1 [permille of u_max = 316.92 mNm]
``tau_m2_meas``    INT     measured torque of motor 2
``tau_m1_ref``     INT     torque reference sent to motor 1 [permille]
``tau_m2_ref``     INT     torque reference sent to motor 2
=================  ======  ====================================================================

Optional columns (controller signals a PLC can log too; real numbers): ``tau_totref`` (τ_totref [permille]),
``tau_ref`` (the velocity PI's output τ_ref [permille], used by ``identify dynamic``), ``v_traj_mm_s``,
``p_traj_mm``, ``a_traj_mm_s2`` (the trajectory), ``f_ext_n`` (the external force, simulated logs only).  Any
other column is carried along and ignored.

Validation (:func:`validate_raw_log`) rejects, with a one-line :class:`RawLogError` naming the file, the column
and the first offending row: a missing column, an empty or non-numeric cell, a non-integer value in an integer
column (ticks or permille given as millimetres or newton-metres, time in seconds), a value outside its I/O
type, a torque beyond the ±1000 permille limit, a time step other than 1 ms (a gap or a repeated sample), and
a log shorter than the experiment needs.

Positions: the linear encoder is read as a signed tick difference from the first sample (wrap-safe, as the PLC
computes it); the global position (``p_globtraj`` of eq. 4.10) is the first reading taken as a signed 32-bit
number plus that difference.  Motor encoders are unwrapped the same way.
"""

from __future__ import annotations

import math
import os
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pandas as pd

from .config import ConfigError
from .constants import (
    DINT_MAX,
    DINT_MIN,
    INT_MAX,
    INT_MIN,
    LIN_ENCODER_MM_PER_TICK,
    MOTOR_ENCODER_MM_PER_TICK,
    SAMPLE_TIME_S,
    TORQUE_LIMIT_PERMILLE,
    UDINT_MODULUS,
)
from .fileio import atomic_write_csv

__all__ = [
    "INT_COLUMNS",
    "OPTIONAL_COLUMNS",
    "REQUIRED_COLUMNS",
    "RawLogError",
    "RawSignals",
    "raw_log_from_timeseries",
    "read_raw_log",
    "signals",
    "validate_raw_log",
    "write_raw_log",
]

#: Column -> (I/O type, min, max) of the required columns (table 2.1).
REQUIRED_COLUMNS: dict[str, tuple[str, int, int]] = {
    "t_ms": ("int", -(2**62), 2**62),
    "cart_ticks": ("UDINT", 0, UDINT_MODULUS - 1),
    "motor1_ticks": ("DINT", DINT_MIN, DINT_MAX),
    "motor2_ticks": ("DINT", DINT_MIN, DINT_MAX),
    "tau_m1_meas": ("INT", INT_MIN, INT_MAX),
    "tau_m2_meas": ("INT", INT_MIN, INT_MAX),
    "tau_m1_ref": ("INT", INT_MIN, INT_MAX),
    "tau_m2_ref": ("INT", INT_MIN, INT_MAX),
}
INT_COLUMNS = tuple(REQUIRED_COLUMNS)
TORQUE_COLUMNS = ("tau_m1_meas", "tau_m2_meas", "tau_m1_ref", "tau_m2_ref")
#: Optional real-valued columns and their units.
OPTIONAL_COLUMNS: dict[str, str] = {
    "tau_totref": "permille",
    "tau_ref": "permille",
    "v_traj_mm_s": "mm/s",
    "p_traj_mm": "mm",
    "a_traj_mm_s2": "mm/s^2",
    "f_ext_n": "N",
}
#: Fewest samples any analysis accepts (0.1 s); each experiment asks for more where it needs more.
MIN_SAMPLES = 100


class RawLogError(ConfigError):
    """A raw log that cannot be used: one line naming the file, the column and what is wrong (exit code 2)."""


def _err(message: str, column: str | None, source: str | os.PathLike | None) -> RawLogError:
    return RawLogError(message, key=column, source=None if source is None else os.fspath(source))


def _row(i: int) -> str:
    """Data row number as in a spreadsheet: the header is line 1, the first sample line 2."""
    return f"line {i + 2}"


def validate_raw_log(
    df: pd.DataFrame, source: str | os.PathLike | None = None, *, min_samples: int = MIN_SAMPLES
) -> pd.DataFrame:
    """Check a raw log and return it with int64 required columns and float optional columns.

    Raises
    ------
    RawLogError
        See the module docstring for what is checked.
    """
    missing = [c for c in REQUIRED_COLUMNS if c not in df.columns]
    if missing:
        raise _err(
            f"missing column{'s' if len(missing) > 1 else ''} {', '.join(missing)} "
            f"(a raw log needs {', '.join(REQUIRED_COLUMNS)})",
            None,
            source,
        )
    if len(df) < min_samples:
        raise _err(
            f"too short: {len(df)} samples ({len(df) * SAMPLE_TIME_S:.3f} s), this analysis needs at least "
            f"{min_samples} ({min_samples * SAMPLE_TIME_S:.3f} s)",
            None,
            source,
        )
    out = df.copy()
    for col, (typ, lo, hi) in REQUIRED_COLUMNS.items():
        raw = df[col]
        num = pd.to_numeric(raw, errors="coerce")
        bad = num.isna().to_numpy()
        if bad.any():
            i = int(np.argmax(bad))
            raise _err(f"empty or non-numeric value {raw.iloc[i]!r} at {_row(i)}", col, source)
        vals = num.to_numpy(dtype=float)
        frac = vals != np.round(vals)
        if frac.any():
            i = int(np.argmax(frac))
            hint = {
                "t_ms": "time must be whole milliseconds (seconds given?)",
                "cart_ticks": "positions must be encoder ticks (millimetres given?)",
                "motor1_ticks": "positions must be encoder ticks (millimetres given?)",
                "motor2_ticks": "positions must be encoder ticks (millimetres given?)",
            }.get(col, "torques must be INT permille of u_max (N m or a fraction given?)")
            raise _err(f"non-integer value {vals[i]!r} at {_row(i)}: {typ} expected; {hint}", col, source)
        outside = (vals < lo) | (vals > hi)
        if outside.any():
            i = int(np.argmax(outside))
            raise _err(f"value {vals[i]:.0f} at {_row(i)} is outside the {typ} range {lo}..{hi}", col, source)
        if col in TORQUE_COLUMNS:
            over = np.abs(vals) > TORQUE_LIMIT_PERMILLE
            if over.any():
                i = int(np.argmax(over))
                raise _err(
                    f"torque {vals[i]:.0f} at {_row(i)} exceeds the ±{TORQUE_LIMIT_PERMILLE} permille limit "
                    "(wrong unit? torques are permille of u_max = 316.92 mNm)",
                    col,
                    source,
                )
        out[col] = vals.astype(np.int64)
    t = out["t_ms"].to_numpy()
    dt = np.diff(t)
    if (dt != 1).any():
        i = int(np.argmax(dt != 1))
        what = "a gap" if dt[i] > 1 else ("a repeated sample" if dt[i] == 0 else "time running backwards")
        raise _err(
            f"time must advance by exactly 1 ms per row: {_row(i)} has t_ms {t[i]}, {_row(i + 1)} has "
            f"{t[i + 1]} ({what})",
            "t_ms",
            source,
        )
    for col in OPTIONAL_COLUMNS:
        if col in df.columns:
            num = pd.to_numeric(df[col], errors="coerce").to_numpy(dtype=float)
            bad = ~np.isfinite(num)
            if bad.any():
                i = int(np.argmax(bad))
                raise _err(f"empty or non-numeric value {df[col].iloc[i]!r} at {_row(i)}", col, source)
            out[col] = num
    return out.reset_index(drop=True)


def read_raw_log(path: str | os.PathLike, *, min_samples: int = MIN_SAMPLES) -> pd.DataFrame:
    """Read and validate a raw-log CSV (see the module docstring).

    Raises
    ------
    RawLogError
        The file is missing, unreadable, not CSV, or fails :func:`validate_raw_log`.
    """
    p = Path(path)
    if not p.is_file():
        raise _err("no such file", None, p)
    try:
        df = pd.read_csv(p, dtype=str, keep_default_na=False, skipinitialspace=True)
    except (OSError, UnicodeDecodeError, pd.errors.ParserError, pd.errors.EmptyDataError) as exc:
        raise _err(f"not a readable CSV file: {exc}", None, p) from None
    df.columns = [str(c).strip() for c in df.columns]
    df = df.replace("", np.nan)
    return validate_raw_log(df, p, min_samples=min_samples)


def write_raw_log(log: pd.DataFrame, path: str | os.PathLike) -> Path:
    """Write a raw log atomically: integer columns as integers, optional columns at full precision."""
    cols = [c for c in REQUIRED_COLUMNS] + [c for c in log.columns if c not in REQUIRED_COLUMNS]
    out = log[cols].copy()
    for c in REQUIRED_COLUMNS:
        out[c] = out[c].astype(np.int64)
    atomic_write_csv(path, out)
    return Path(path)


# ------------------------------------------------------------------------------ from the simulator


def _floor_ticks(x_m: float, scale_m: float) -> int:
    return int(math.floor(x_m / scale_m))


def _wrap_dint(t: np.ndarray) -> np.ndarray:
    return (t + 2**31) % 2**32 - 2**31


def raw_log_from_timeseries(ts: pd.DataFrame, rack=None, *, extras: bool = True) -> pd.DataFrame:
    """Turn a simulated time series (columns of :data:`dualmotor_cli.sim.COLUMNS`) into a raw log.

    The simulator records positions relative to the start; the raw readings are reconstructed exactly as the
    core's sensors produce them: ``p_mm`` is a whole number of linear-encoder ticks from the start, the start
    reading is that of the global start position ``rack.start_position_mm``, and each motor's start reading
    that of its pinion touching its initial flank (``rack.initial_flank_m*`` times half the gap).  With
    ``rack.quantization_enabled = false`` the positions are rounded to the nearest tick.

    Parameters
    ----------
    ts : DataFrame
        A time series of :func:`dualmotor_cli.sim.simulate`.
    rack : RackParams, optional
        The rack it was simulated with (default: the default rack).
    extras : bool
        Also write the optional controller columns (``tau_totref``, ``tau_ref``, trajectory, ``f_ext_n``).
    """
    from .rack.params import RackParams

    rack = rack or RackParams()
    s_lin = LIN_ENCODER_MM_PER_TICK * 1e-3
    s_mot = MOTOR_ENCODER_MM_PER_TICK * 1e-3
    start_m = rack.start_position_mm * 1e-3
    lin0 = _floor_ticks(start_m, s_lin) % UDINT_MODULUS
    if rack.backlash_enabled:
        # the same arithmetic as rack_numeric + the core, so a flank exactly on a tick floors the same way
        x0 = (
            float(rack.initial_flank_m1) * (0.5 * rack.gap_motor1_um * 1e-6),
            float(rack.initial_flank_m2) * (0.5 * rack.gap_motor2_um * 1e-6),
        )
    else:
        x0 = (0.0, 0.0)
    mot0 = [_floor_ticks(x + start_m, s_mot) for x in x0]
    mot0 = [int(_wrap_dint(np.array([m]))[0]) for m in mot0]
    p_mm = ts["p_mm"].to_numpy(dtype=float)
    d_lin = np.rint(p_mm / LIN_ENCODER_MM_PER_TICK).astype(np.int64)
    out = {
        "t_ms": np.rint(ts["t_s"].to_numpy(dtype=float) * 1e3).astype(np.int64),
        "cart_ticks": (lin0 + d_lin) % UDINT_MODULUS,
    }
    for i, m0 in zip((1, 2), mot0, strict=True):
        m_mm = ts[f"enc_diff_m{i}_um"].to_numpy(dtype=float) * 1e-3 + p_mm
        out[f"motor{i}_ticks"] = _wrap_dint(m0 + np.rint(m_mm / MOTOR_ENCODER_MM_PER_TICK).astype(np.int64))
    for i in (1, 2):
        out[f"tau_m{i}_meas"] = np.rint(ts[f"tau_m{i}_meas_permille"].to_numpy(dtype=float)).astype(np.int64)
    for i in (1, 2):
        out[f"tau_m{i}_ref"] = np.rint(ts[f"tau_m{i}_cmd_permille"].to_numpy(dtype=float)).astype(np.int64)
    if extras:
        for col, src in (
            ("tau_totref", "tau_totref_permille"),
            ("tau_ref", "tau_ref_permille"),
            ("v_traj_mm_s", "v_traj_mm_s"),
            ("p_traj_mm", "p_traj_mm"),
            ("a_traj_mm_s2", "a_traj_mm_s2"),
            ("f_ext_n", "f_ext_n"),
        ):
            out[col] = ts[src].to_numpy(dtype=float)
    return pd.DataFrame(out)


# ---------------------------------------------------------------------------- signals in thesis units


@dataclass(frozen=True)
class RawSignals:
    """A raw log in thesis units (mm, mm/s, permille), as the controller of chapter 4 sees it.

    Attributes
    ----------
    t_s : sample times from the first sample [s]
    p_mm : cart position relative to the first sample (eq. 4.1's p) [mm]
    p_global_mm : global cart position (the first reading as a signed 32-bit count plus p) [mm]
    m1_mm, m2_mm : motor positions relative to the first sample [mm of rack travel]
    enc_diff_m1_um, enc_diff_m2_um : motor encoder minus linear encoder, zero at the first sample [um]
    v_uflt_mm_s : eq. 4.1 backward difference (0 at the first sample) [mm/s]
    tau_m1_ref, tau_m2_ref, tau_m1_meas, tau_m2_meas : torques [permille]
    """

    t_s: np.ndarray
    p_mm: np.ndarray
    p_global_mm: np.ndarray
    m1_mm: np.ndarray
    m2_mm: np.ndarray
    enc_diff_m1_um: np.ndarray
    enc_diff_m2_um: np.ndarray
    v_uflt_mm_s: np.ndarray
    tau_m1_ref: np.ndarray
    tau_m2_ref: np.ndarray
    tau_m1_meas: np.ndarray
    tau_m2_meas: np.ndarray

    def __len__(self) -> int:
        return len(self.t_s)


def _unwrap(ticks: np.ndarray, modulus: int) -> np.ndarray:
    """Signed tick count from the first sample; each step taken as the shortest way round the modulus."""
    d = np.diff(ticks.astype(np.int64)) % modulus
    d = np.where(d >= modulus // 2, d - modulus, d)
    return np.concatenate([[0], np.cumsum(d)])


def signals(log: pd.DataFrame) -> RawSignals:
    """Convert a validated raw log to thesis units (see :class:`RawSignals`)."""
    t_ms = log["t_ms"].to_numpy(dtype=np.int64)
    cart = log["cart_ticks"].to_numpy(dtype=np.int64)
    d_lin = _unwrap(cart, UDINT_MODULUS)
    c0 = int(cart[0])
    c0 = c0 - UDINT_MODULUS if c0 >= UDINT_MODULUS // 2 else c0
    p = d_lin * LIN_ENCODER_MM_PER_TICK
    m = [_unwrap(log[f"motor{i}_ticks"].to_numpy(dtype=np.int64), 2**32) * MOTOR_ENCODER_MM_PER_TICK for i in (1, 2)]
    v = np.concatenate([[0.0], np.diff(p) / SAMPLE_TIME_S])
    return RawSignals(
        t_s=(t_ms - t_ms[0]) * SAMPLE_TIME_S,
        p_mm=p,
        p_global_mm=(c0 + d_lin) * LIN_ENCODER_MM_PER_TICK,
        m1_mm=m[0],
        m2_mm=m[1],
        enc_diff_m1_um=(m[0] - p) * 1e3,
        enc_diff_m2_um=(m[1] - p) * 1e3,
        v_uflt_mm_s=v,
        tau_m1_ref=log["tau_m1_ref"].to_numpy(dtype=float),
        tau_m2_ref=log["tau_m2_ref"].to_numpy(dtype=float),
        tau_m1_meas=log["tau_m1_meas"].to_numpy(dtype=float),
        tau_m2_meas=log["tau_m2_meas"].to_numpy(dtype=float),
    )
