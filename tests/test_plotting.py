"""Figures: structure and atomic saving."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest
from matplotlib.figure import Figure

from dualmotor_cli.plotting import FIGURE_RUN_COLUMNS, figure_run, save_figure


def _frame(n: int = 500) -> pd.DataFrame:
    t = np.arange(n) * 1e-3
    return pd.DataFrame(
        {
            "t_s": t,
            "p_error_mm": 1e-3 * np.exp(-t / 0.1),
            "tau_m1_cmd_permille": np.round(100 * np.sin(10 * t)),
            "tau_m2_cmd_permille": np.full(n, -50.0),
            "tau_totref_permille": 100 * np.sin(10 * t) - 50,
            "enc_diff_m1_um": 20 * np.tanh(t),
            "enc_diff_m2_um": -20 * np.tanh(t),
        }
    )


def test_figure_run_has_three_shared_axes():
    fig = figure_run(_frame(), "test run")
    assert isinstance(fig, Figure)
    axes = fig.get_axes()
    assert len(axes) == 3
    assert axes[0].get_shared_x_axes().joined(axes[0], axes[2])
    for ax in axes:
        assert ax.get_ylabel()
        assert ax.get_legend() is not None
    assert "[s]" in axes[2].get_xlabel()
    assert len(axes[1].get_lines()) == 3
    # error plotted in um
    assert axes[0].get_lines()[0].get_ydata()[0] == pytest.approx(1.0)


def test_figure_run_missing_column():
    with pytest.raises(KeyError, match="enc_diff_m2_um"):
        figure_run(_frame().drop(columns=["enc_diff_m2_um"]), "x")


@pytest.mark.slow
def test_save_figure_writes_png_atomically(tmp_path):
    fig = figure_run(_frame(), "save")
    out = tmp_path / "sub" / "run.png"
    assert save_figure(fig, out) == out
    data = out.read_bytes()
    assert data[:8] == b"\x89PNG\r\n\x1a\n" and len(data) > 1000
    # overwriting works and leaves no temp files behind
    save_figure(fig, out)
    assert sorted(p.name for p in out.parent.iterdir()) == ["run.png"]


def test_save_figure_failure_leaves_no_temp(tmp_path):
    fig = figure_run(_frame(), "bad")
    with pytest.raises(ValueError):
        save_figure(fig, tmp_path / "run.notaformat")
    assert list(tmp_path.iterdir()) == []


def test_columns_constant():
    assert "p_error_mm" in FIGURE_RUN_COLUMNS


@pytest.mark.slow
def test_save_figure_without_suffix_is_png(tmp_path):
    out = save_figure(figure_run(_frame(), "nosuffix"), tmp_path / "figure")
    assert out.read_bytes()[:4] == b"\x89PNG"
    assert [p.name for p in tmp_path.iterdir()] == ["figure"]
