"""Figures of a run's time series.

Figures are built on :class:`matplotlib.figure.Figure` directly (no pyplot, no global state, no GUI
backend), so this module is safe in worker processes and headless CI.  Saving renders with the Agg canvas.
"""

from __future__ import annotations

import os
from pathlib import Path

import pandas as pd
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

from dualmotor_cli.fileio import atomic_savefig
from dualmotor_cli.metrics import require_columns

__all__ = ["FIGURE_RUN_COLUMNS", "SETTLING_BAND_UM", "figure_run", "save_figure"]

#: Settling band drawn around zero error [um] (1e-4 mm, thesis section 6.2).
SETTLING_BAND_UM = 0.1

#: Columns :func:`figure_run` reads.
FIGURE_RUN_COLUMNS: tuple[str, ...] = (
    "t_s",
    "p_error_mm",
    "tau_m1_cmd_permille",
    "tau_m2_cmd_permille",
    "tau_totref_permille",
    "enc_diff_m1_um",
    "enc_diff_m2_um",
)


def figure_run(ts: pd.DataFrame, title: str) -> Figure:
    """Three stacked panels over ``t_s`` of one run.

    1. position error ``p_error_mm`` in um with the ±0.1 um settling band shaded;
    2. commanded torques ``tau_m1_cmd_permille``, ``tau_m2_cmd_permille`` and ``tau_totref_permille``
       (dashed) in permille;
    3. encoder differences ``enc_diff_m1_um``, ``enc_diff_m2_um`` in um.

    Raises ValueError for an empty frame and KeyError naming a missing column.
    """
    require_columns(ts, FIGURE_RUN_COLUMNS)
    t = ts["t_s"].to_numpy(dtype=float)

    fig = Figure(figsize=(10.0, 8.0), layout="tight")
    FigureCanvasAgg(fig)
    ax_err, ax_tau, ax_enc = fig.subplots(3, 1, sharex=True)
    fig.suptitle(title)

    ax_err.axhspan(-SETTLING_BAND_UM, SETTLING_BAND_UM, color="tab:green", alpha=0.2, lw=0, label="±0.1 µm band")
    ax_err.plot(t, ts["p_error_mm"].to_numpy(dtype=float) * 1e3, color="tab:blue", lw=1.0, label="p_error")
    ax_err.set_ylabel("position error [µm]")

    ax_tau.plot(t, ts["tau_m1_cmd_permille"].to_numpy(dtype=float), lw=1.0, label="τ_m1 cmd")
    ax_tau.plot(t, ts["tau_m2_cmd_permille"].to_numpy(dtype=float), lw=1.0, label="τ_m2 cmd")
    ax_tau.plot(t, ts["tau_totref_permille"].to_numpy(dtype=float), "k--", lw=1.0, alpha=0.7, label="τ_totref")
    ax_tau.set_ylabel("torque [‰]")

    ax_enc.plot(t, ts["enc_diff_m1_um"].to_numpy(dtype=float), lw=1.0, label="motor 1")
    ax_enc.plot(t, ts["enc_diff_m2_um"].to_numpy(dtype=float), lw=1.0, label="motor 2")
    ax_enc.set_ylabel("encoder difference [µm]")
    ax_enc.set_xlabel("time t [s]")

    for ax in (ax_err, ax_tau, ax_enc):
        ax.grid(True, alpha=0.3)
        ax.legend(loc="upper right", fontsize="small")
    return fig


def save_figure(fig: Figure, path: str | os.PathLike[str]) -> Path:
    """Write ``fig`` to ``path`` atomically; the format follows the suffix (``.png`` if none).

    Delegates to :func:`dualmotor_cli.fileio.atomic_savefig`: the figure is rendered to a temporary file in
    the target directory, which then replaces ``path`` with :func:`os.replace`, so a reader never sees a
    half-written file.  Parent directories are created.  Returns the path written.
    """
    path = Path(path)
    atomic_savefig(path, fig, format=path.suffix.lstrip(".").lower() or "png")
    return path
