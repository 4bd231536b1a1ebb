"""One run simulated in memory: the trajectory sampled, the force's sign found, the core's arrays packed
(:func:`prepare_run`), the numba core run and its metrics computed (:func:`simulate_run`).
"""

from __future__ import annotations

import functools
from pathlib import Path
from typing import TYPE_CHECKING

from ..control.params import controller_numeric
from ..rack.params import rack_numeric

# numpy, pandas, the trajectories, scenarios, metrics, strategies and the numba core (sim) are imported where a
# run needs them: resolving a configuration (``dualmotor list parameters rack``, the CLI's option checks) must
# not pay for them (numpy alone takes 0.2 s to import, numba with scipy a second).
if TYPE_CHECKING:
    import numpy as np
    import pandas as pd

    from ..sim import PreparedRun, Record
    from ..trajectories import TrajectorySpec
from ..analysis.run_metrics import ForceInfo, analysis_metrics
from .config import RunConfig


def end_of_motion_warning(cfg: RunConfig) -> str | None:
    """A one-line warning if the run ends before its trajectory does (the metrics then describe a motion cut
    short: no settling, a large final error), else None."""
    from ..scenarios import open_loop_duration_s
    from ..trajectories import trajectory_end_s

    open_s = None if cfg.open_loop is None else open_loop_duration_s(cfg.open_loop)
    if open_s is not None and cfg.simulation.duration_s < open_s:
        return (f"the run ends before its open-loop torques do: simulation.duration_s = "
                f"{cfg.simulation.duration_s:g} s, the {cfg.open_loop.kind} profile lasts {open_s:.6g} s")  # fmt: skip
    end_s = trajectory_end_s(cfg.trajectory)
    if end_s is not None and cfg.simulation.duration_s < end_s:
        return (
            f"the run ends mid-motion: simulation.duration_s = {cfg.simulation.duration_s:g} s, but the "
            f"{cfg.trajectory.kind} trajectory ends at {end_s:.6g} s"
        )
    return None


#: Rack lengths in um that no real rack has below this many um: a value under it was most likely typed in mm.
IMPLAUSIBLE_BELOW_UM = {"gap_motor1_um": 1.0, "gap_motor2_um": 1.0}


def unit_warnings(cfg: RunConfig) -> list[str]:
    """One line per rack length far below any real one (a gap of 0.0002 um: ``0.2e-3`` mm typed into a um key)."""
    out = []
    for key, low in IMPLAUSIBLE_BELOW_UM.items():
        value = getattr(cfg.rack, key, None)
        if value is not None and 0 < value < low:
            out.append(
                f"rack.{key} = {value:g} um is far below any real backlash (tens to hundreds of um): typed in mm "
                "or m? The key is in um (a 0.2 mm gap is 200)"
            )
    return out


def trajectory_array(samples) -> np.ndarray:
    """(N, 5) array p, v, a, j, s_traj for the core; undefined jerk (NaN) becomes 0 (unused by the loop)."""
    import numpy as np

    j = np.nan_to_num(samples.j_mm_s3, nan=0.0)
    return np.column_stack([samples.p_mm, samples.v_mm_s, samples.a_mm_s2, j, samples.s_mm])


def _prepare_core(cfg: RunConfig, traj: np.ndarray, f_ext: np.ndarray) -> PreparedRun:
    from ..scenarios import force_sign, open_loop_torque_permille
    from ..sim import prepare
    from ..strategies import get_strategy

    over = None if cfg.open_loop is None else open_loop_torque_permille(cfg.open_loop, traj.shape[0])
    return prepare(
        rack_numeric(cfg.rack),
        controller_numeric(cfg.controller),
        get_strategy(cfg.strategy.name),
        cfg.strategy.params,
        traj,
        f_ext_n=f_ext,
        tau_override_permille=over,
        substeps=cfg.simulation.substeps,
        f_sign=force_sign(cfg.scenario),
    )


@functools.lru_cache(maxsize=16)
def _sampled(spec: TrajectorySpec, duration_s: float):
    """The sampled trajectory and its core array: the runs of a sweep mostly share one (0.5 ms a run saved).

    Shared, so never written to: the core only reads its trajectory and force arrays.
    """
    from ..trajectories import sample_trajectory

    samples = sample_trajectory(spec, duration_s)
    return samples, trajectory_array(samples)


def _prepare(cfg: RunConfig) -> tuple[PreparedRun, ForceInfo]:
    import numpy as np

    from ..scenarios import effective_scenario, force_profile_n, relative_case, with_force_sign
    from ..sim import COLUMNS, run_prepared

    samples, traj = _sampled(cfg.trajectory, cfg.simulation.duration_s)
    sc = effective_scenario(cfg.scenario)
    case = relative_case(sc, cfg.strategy.params) if sc.force_n != 0 else "none"
    info = ForceInfo(sc, case)
    k_on = int(np.searchsorted(samples.t_s, sc.t_on_s - 1e-9))
    if case in ("same", "opposite") and k_on < len(samples.t_s):  # (a force after the run's end acts on nothing)
        # Motor 2's torque at the force's start decides its sign: simulate the (force-free, causal) prefix.
        out = run_prepared(_prepare_core(cfg, traj[: k_on + 1], np.zeros(k_on + 1)))
        tau1 = float(out[k_on, COLUMNS.index("tau_m1_cmd_permille")])
        tau2 = float(out[k_on, COLUMNS.index("tau_m2_cmd_permille")])
        if tau2 == 0.0:
            raise ValueError(
                f"scenario.force_sign_relative_to_motor2={case}: motor 2 holds no torque at t_on_s={sc.t_on_s:g} s, "
                "so sign(τ_m2(0)) is undefined (start with a step, or give force_n its sign and set 'none')"
            )
        sign = np.sign(tau2) * (1.0 if case == "same" else -1.0)
        info = ForceInfo(with_force_sign(sc, sign), case, tau1, tau2)
    return _prepare_core(cfg, traj, force_profile_n(samples.t_s, info.scenario)), info


def prepare_run(cfg: RunConfig) -> PreparedRun:
    """Turn a resolved configuration into the packed arrays of the simulation core.

    The scenario's repetition jitter is applied and, for ``force_sign_relative_to_motor2: same|opposite``, the
    force's sign is found by simulating the run up to ``t_on_s`` first.
    """
    return _prepare(cfg)[0]


def simulate_record(cfg: RunConfig) -> tuple[Record, dict]:
    """:func:`simulate_run` with the time series as the core's record by column name (:class:`sim.Record
    <dualmotor_cli.sim.Record>`), which needs no pandas: what ``dualmotor run`` and a sweep's runs use."""
    from ..analysis.metrics import compute_metrics
    from ..sim import Record, run_prepared
    from ..trajectories import trajectory_end_s

    prepared, info = _prepare(cfg)
    ts = Record(run_prepared(prepared))  # the record, not a copy
    metrics = compute_metrics(
        ts,
        trajectory_end_s=trajectory_end_s(cfg.trajectory),
        settling_band_mm=cfg.analysis.settling_band_mm,
        delta_v_mm_s=cfg.trajectory.delta_v_mm_s,
    )
    metrics.update(analysis_metrics(ts, cfg, info))
    return ts, metrics


def simulate_run(cfg: RunConfig) -> tuple[pd.DataFrame, dict]:
    """Simulate a resolved run in memory; returns the time series and its metrics.

    The metrics are :func:`metrics.compute_metrics` plus :func:`analysis_metrics` (the chapter-6 ones).

    Raises
    ------
    SimulationDiverged
        If the integration produced NaN or a runaway state.
    """
    ts, metrics = simulate_record(cfg)
    return ts.to_frame(), metrics


class RunResult:
    """What a run produced: its configuration, time series, metrics and (if written) its directory.

    The time series may be given as a DataFrame or as the core's :class:`~dualmotor_cli.sim.Record`;
    ``timeseries`` is always a DataFrame (made from the record when first asked for), ``record`` what was given
    (read by column name: the run's files and figure, without pandas).
    """

    __slots__ = ("config", "record", "metrics", "path", "_frame")

    def __init__(self, config: RunConfig, timeseries, metrics: dict, path: Path | None = None):
        self.config, self.record, self.metrics, self.path = config, timeseries, metrics, path
        self._frame = None if hasattr(timeseries, "to_frame") else timeseries

    @property
    def timeseries(self) -> pd.DataFrame:
        if self._frame is None:
            self._frame = self.record.to_frame()
        return self._frame

    def __repr__(self) -> str:
        return f"RunResult({self.config.experiment!r}, path={self.path!r})"
