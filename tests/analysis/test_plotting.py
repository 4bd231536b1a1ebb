"""Figures: the run figure's panels, its settling band, the envelope decimation and atomic saving."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest
from matplotlib.figure import Figure

from dualmotor_cli.analysis.plotting import FIGURE_RUN_COLUMNS, MAX_POINTS, envelope, figure_run, save_figure


def _frame(n: int = 500) -> pd.DataFrame:
    t = np.arange(n) * 1e-3
    p_traj = 100.0 * np.minimum(t / 0.3, 1.0)
    p_error = 1e-3 * np.exp(-t / 0.1)
    return pd.DataFrame(
        {
            "t_s": t,
            "p_traj_mm": p_traj,
            "p_mm": p_traj - p_error,
            "p_error_mm": p_error,
            "tau_m1_cmd_permille": np.round(100 * np.sin(10 * t)),
            "tau_m2_cmd_permille": np.full(n, -50.0),
            "tau_totref_permille": 100 * np.sin(10 * t) - 50,
            "enc_diff_m1_um": 20 * np.tanh(t),
            "enc_diff_m2_um": -20 * np.tanh(t),
            "f_ext_n": np.where(t >= 0.2, 140.0, 0.0),
        }
    )


def _line(ax, label):
    (line,) = [ln for ln in ax.get_lines() if ln.get_label() == label]
    return line


def test_figure_run_has_shared_panels_with_units():
    fig = figure_run(_frame(), "test run")
    assert isinstance(fig, Figure)
    axes = fig.get_axes()
    assert len(axes) == 6  # no λ/sign or gap columns in this frame: those panels are left out
    assert all(axes[0].get_shared_x_axes().joined(axes[0], ax) for ax in axes)
    for ax in axes:
        assert "[" in ax.get_ylabel() and ax.get_legend() is not None
    assert "[s]" in axes[-1].get_xlabel()
    ax_p, ax_err, ax_zoom, ax_tau, _, ax_f = axes
    # p against p_traj, in mm
    assert _line(ax_p, "p_traj").get_ydata()[-1] == pytest.approx(100.0)
    assert _line(ax_p, "p").get_ydata()[0] == pytest.approx(-1e-3)
    # error in um; three torque traces; the external force in N
    assert _line(ax_err, "p_error").get_ydata()[0] == pytest.approx(1.0)
    assert len(ax_tau.get_lines()) == 3
    assert _line(ax_f, "F_ext").get_ydata().max() == pytest.approx(140.0)
    # the standstill zoom spans the error of the last quarter (after the ramp ends at 0.3 s), not the peak
    lo, hi = ax_zoom.get_ylim()
    tail = 1e3 * 1e-3 * np.exp(-np.arange(375, 500) * 1e-3 / 0.1)
    assert lo <= tail.min() and hi >= tail.max() and hi < 0.1


@pytest.mark.slow
def test_the_backlash_panels_and_no_force_panel_without_a_force():
    df = _frame()
    t = df["t_s"].to_numpy()
    df["f_ext_n"] = 0.0
    df["v_traj_mm_s"] = np.where(t < 0.3, 100.0 / 0.3, 0.0)
    df["lambda"] = np.where(t < 0.3, 0.0, 1.0)
    df["sign_trqctrl"] = np.where(t < 0.3, 0.0, -1.0)
    df["contact_m1"] = np.where(t < 0.2, 1.0, -1.0)
    df["gap_pos_m1_um"] = np.where(t < 0.2, 128.0, -129.0)
    df["contact_m2"] = 0.0
    df["gap_pos_m2_um"] = 0.0
    axes = figure_run(df, "backlash").get_axes()
    labels = [ax.get_ylabel() for ax in axes]
    assert len(axes) == 7 and not any("force" in y for y in labels)  # 8 panels with a force
    (ax_switch,) = [ax for ax in axes if "sign_trqctrl" in ax.get_ylabel()]
    assert _line(ax_switch, "λ").get_ydata()[-1] == 1.0 and _line(ax_switch, "sign_trqctrl").get_ydata()[-1] == -1.0
    (ax_gap,) = [ax for ax in axes if "gap" in ax.get_ylabel()]
    flanks = sorted(ln.get_ydata()[0] for ln in ax_gap.get_lines() if ln.get_linestyle() == ":")
    assert flanks == [-129.0, 128.0]  # pinion 1's two flanks; pinion 2 never touched one
    assert "time t [s]" in axes[-1].get_xlabel()


def test_the_title_names_strategy_lambda_sign_initial_sign_and_rack():
    from dualmotor_cli import run
    from dualmotor_cli.analysis.plotting import run_figure_title

    cfg = run.resolve("weight", sets=["strategy.name=thesis", "strategy.thesis.switching=s",
                                          "strategy.thesis.initial_sign=opposite"])  # fmt: skip
    title = run_figure_title(cfg.experiment, cfg.strategy.name, cfg)
    assert title.startswith("weight: λ_s, sign/av (thesis), sign(τ_m2(0)) = -sign(F_D); rack: gaps ")
    assert f"{cfg.rack.gap_motor1_um:g}/{cfg.rack.gap_motor2_um:g} µm" in title
    assert run_figure_title("step", "none") == "step (none)"


@pytest.mark.parametrize("band_mm", [1e-4, 5e-3])
def test_settling_band_is_the_one_passed_in(band_mm):
    ax_err = figure_run(_frame(), "band", settling_band_mm=band_mm).get_axes()[1]
    (span,) = ax_err.patches
    # a Rectangle in data coordinates in y: ±band in um
    y0, y1 = span.get_y(), span.get_y() + span.get_height()
    assert y0 == pytest.approx(-band_mm * 1e3) and y1 == pytest.approx(band_mm * 1e3)
    assert f"{band_mm * 1e3:g} µm" in span.get_label()


@pytest.mark.parametrize("band_mm", [0.0, -1e-4, float("nan")])
def test_settling_band_must_be_positive(band_mm):
    with pytest.raises(ValueError, match="settling_band_mm"):
        figure_run(_frame(), "x", settling_band_mm=band_mm)


def test_figure_run_missing_column():
    with pytest.raises(KeyError, match="f_ext_n"):
        figure_run(_frame().drop(columns=["f_ext_n"]), "x")


def test_long_traces_are_decimated_to_their_envelope():
    n = 10_001
    fig = figure_run(_frame(n), "long")
    for ax in fig.get_axes():
        for line in ax.get_lines():
            assert len(line.get_xdata()) <= MAX_POINTS + MAX_POINTS // 2


def test_envelope_keeps_every_extreme_in_time_order():
    rng = np.random.default_rng(3)
    t = np.arange(10_007) * 1e-3
    y = np.cumsum(rng.normal(size=t.size))
    y[4321] = 1e3  # a one-sample spike that every-k-th subsampling would drop
    te, ye = envelope(t, y, max_points=200)
    assert len(te) <= 200 + 10_007 // 100  # 100 buckets x 2, plus the remainder
    assert ye.max() == 1e3 and ye.min() == y.min()
    assert np.all(np.diff(te) >= 0)
    # every point is a sample of the trace
    idx = np.round(te / 1e-3).astype(int)
    np.testing.assert_array_equal(y[idx], ye)
    # and every bucket's extremes are kept
    k = int(np.ceil(t.size / 100))
    for j in range(t.size // k):
        sel = (idx >= j * k) & (idx < (j + 1) * k)
        bucket = y[j * k : (j + 1) * k]
        assert ye[sel].max() == bucket.max() and ye[sel].min() == bucket.min()


def test_envelope_leaves_short_traces_alone():
    t, y = np.arange(5.0), np.array([3.0, 1.0, 4.0, 1.0, 5.0])
    te, ye = envelope(t, y)
    np.testing.assert_array_equal(te, t)
    np.testing.assert_array_equal(ye, y)


@pytest.mark.slow
def test_save_figure_writes_png_atomically(tmp_path):
    fig = figure_run(_frame(), "save")
    out = tmp_path / "sub" / "run.png"
    assert save_figure(fig, out) == out
    data = out.read_bytes()
    assert data[:8] == b"\x89PNG\r\n\x1a\n" and len(data) > 1000
    # 10 in wide at 100 dpi, 1.75 in per panel (6 here) and 0.9 in for the title and the time axis
    assert int.from_bytes(data[16:20], "big") == 1000 and int.from_bytes(data[20:24], "big") == 1140
    # overwriting works and leaves no temp files behind
    save_figure(fig, out)
    assert sorted(p.name for p in out.parent.iterdir()) == ["run.png"]


def test_save_figure_failure_leaves_no_temp(tmp_path):
    fig = figure_run(_frame(), "bad")
    with pytest.raises(ValueError):
        save_figure(fig, tmp_path / "run.notaformat")
    assert list(tmp_path.iterdir()) == []


def test_every_listed_column_is_required():
    for col in FIGURE_RUN_COLUMNS:
        with pytest.raises(KeyError, match=col):
            figure_run(_frame().drop(columns=[col]), "x")


@pytest.mark.slow
def test_save_figure_without_suffix_is_png(tmp_path):
    out = save_figure(figure_run(_frame(), "nosuffix"), tmp_path / "figure")
    assert out.read_bytes()[:4] == b"\x89PNG"
    assert [p.name for p in tmp_path.iterdir()] == ["figure"]
