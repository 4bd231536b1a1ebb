"""The identification pipeline: run the experiments -> analyse -> check against the targets -> report.

Two sources of logs, one path after that:

- **the simulated rack** (:func:`identify_simulated`, ``dualmotor identify all``): each experiment runs on the
  rack of the configuration and its raw log is analysed as a real rack's would be; the dynamic experiment feeds
  the friction model just identified forward, as the thesis did (section 4.3).  The values are checked against
  ``calibration_targets`` of ``reference/thesis_values.yaml`` -- the thesis's values and our tolerances, the
  pass thresholds of the behaviour targets too; none lives in code -- and the behaviour targets of chapter 6 are
  measured on the same rack;
- **logs of a rack** (:func:`identify_logs`, ``identify all --from-logs DIR``): one log per experiment, named
  after it (``backlash*.csv``, ...), raw or TwinCAT Scope exports; the values are compared with the thesis's
  (another rack: a comparison, not a pass/fail) and can become a rack profile and the controller's
  feed-forward (:mod:`.profile`).

The checks are in :mod:`.targets`, the report and the directory written in :mod:`.document`.
"""

from __future__ import annotations

import os
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path

from ..control.params import ControllerParams
from ..rack.params import RackParams
from . import backlash, dynamic, friction, presliding, static_friction, top_speed
from .common import Identification, IdentificationError
from .names import EXPERIMENTS
from .targets import Behaviour, behaviour_targets, calibration_checks

__all__ = [
    "BEHAVIOUR_STEP",
    "SIMULATED_STEPS",
    "AllResult",
    "analyse",
    "analyse_logs",
    "find_logs",
    "identified_values",
    "identify_logs",
    "identify_simulated",
    "read_logs",
    "run_all",
    "simulate_log",
    "unmatched_logs",
]

#: The step after the experiments: the behaviour targets' runs (step, limit cycles, weight, convergence).
BEHAVIOUR_STEP = "behaviour"
#: What :func:`identify_simulated` runs, in order (its ``on_step`` names each as it starts).
SIMULATED_STEPS = (*EXPERIMENTS, BEHAVIOUR_STEP)


def simulate_log(
    experiment: str,
    rack: RackParams | None = None,
    controller: ControllerParams | None = None,
    *,
    substeps: int = 20,
    quick: bool = False,
    friction_model: dict | None = None,
):
    """The raw log of one experiment on the simulated rack (``quick``: shorter, for tests)."""
    rack = rack or RackParams()
    controller = controller or ControllerParams()
    if experiment == "backlash":
        return backlash.simulate_backlash_log(rack, controller, periods=2 if quick else 3, substeps=substeps)
    if experiment == "friction":
        speeds = (0.5, 1.0, 2.0, 3.0, 4.0, 6.0, 10.0, 20.0, 50.0, 100.0, 150.0, 200.0) if quick else None
        kw = {"speeds_mm_s": speeds, "hold_s": 1.2} if quick else {}
        return friction.simulate_friction_log(rack, controller, substeps=substeps, **kw)
    if experiment == "static-friction":
        return static_friction.simulate_static_friction_log(
            rack, controller, repetitions=3 if quick else 5, substeps=substeps
        )
    if experiment == "dynamic":
        return dynamic.simulate_dynamic_log(rack, controller, friction=friction_model, substeps=substeps)
    if experiment == "top-speed":
        return top_speed.simulate_top_speed_log(rack, controller, substeps=substeps)
    if experiment == "presliding":
        kw = {"cycles": 2} if quick else {}
        return presliding.simulate_presliding_log(rack, controller, substeps=substeps, **kw)
    raise ValueError(f"unknown experiment {experiment!r}; known: {', '.join(EXPERIMENTS)}")


#: Suffixes of the log files ``identify all --from-logs`` looks at.
LOG_SUFFIXES = (".csv", ".txt", ".tsv")


def find_logs(directory: str | os.PathLike) -> dict[str, Path]:
    """The log of each experiment in a directory: a file whose name starts with the experiment's name.

    Raises
    ------
    IdentificationError
        Not a directory, two logs for one experiment, or no log at all.
    """
    d = Path(directory)
    if not d.is_dir():
        raise IdentificationError("no such directory", None, d)
    found: dict[str, Path] = {}
    for p in sorted(d.iterdir()):
        if not p.is_file() or p.suffix.lower() not in LOG_SUFFIXES:
            continue
        # the longest experiment name that starts the file name ("static-friction" before "friction")
        exp = next((e for e in sorted(EXPERIMENTS, key=len, reverse=True) if p.name.startswith(e)), None)
        if exp is None:
            continue
        if exp in found:
            raise IdentificationError(f"two logs of the {exp} experiment: {found[exp].name} and {p.name}; keep one",
                                      None, d)  # fmt: skip
        found[exp] = p
    if not found:
        raise IdentificationError(
            f"no logs: name each log after its experiment ({', '.join(e + '*.csv' for e in EXPERIMENTS)})", None, d
        )
    return {e: found[e] for e in EXPERIMENTS if e in found}


def unmatched_logs(directory: str | os.PathLike) -> list[str]:
    """What :func:`find_logs` leaves out, one line each: every file it cannot match to an experiment (with the
    name it probably meant) and every experiment without a log (so its values stay the defaults)."""
    d = Path(directory)
    try:
        found = find_logs(d)
    except IdentificationError:
        found = {}
    used = {p.name for p in found.values()}
    notes = []
    for p in sorted(d.iterdir()) if d.is_dir() else []:
        if not p.is_file() or p.name in used or p.name.startswith("."):
            continue
        norm = p.name.lower().replace("_", "-").replace(" ", "-")
        meant = next((e for e in sorted(EXPERIMENTS, key=len, reverse=True) if norm.startswith(e)), None)
        hint = f" (rename it {meant}{p.suffix} to use it as the {meant} log)" if meant and meant not in found else ""
        notes.append(f"{p}: matches no experiment, not read{hint}")
    for e in EXPERIMENTS:
        if e not in found:
            notes.append(f"no {e} log in {d} (a file named {e}*.csv): its values are not identified")
    return notes


def read_logs(directory, *, log_format: str = "auto", channels=None, repair: bool = False) -> dict:
    """``{experiment: (log, LogInfo)}`` of the logs in a directory (:func:`find_logs`, :func:`.logs.read_log`)."""
    from ..logs import read_log

    return {
        exp: read_log(path, log_format=log_format, channels=channels, repair=repair)
        for exp, path in find_logs(directory).items()
    }


def analyse(
    experiment: str,
    log,
    *,
    controller: ControllerParams | None = None,
    source: str = "simulated rack",
    log_info: Mapping | None = None,
    rack: RackParams | None = None,
) -> Identification:
    """Run one experiment's analysis on a validated raw log; ``log_info`` (how it was read) is kept with it.

    ``rack`` is the configuration's: the presliding analysis takes the rail fraction and mesh stiffness from it.
    """
    if experiment == "backlash":
        res = backlash.identify_backlash(log, source=source)
    elif experiment == "friction":
        res = friction.identify_friction(log, source=source)
    elif experiment == "static-friction":
        res = static_friction.identify_static_friction(log, source=source)
    elif experiment == "dynamic":
        res = dynamic.identify_dynamic(log, controller=controller, source=source)
    elif experiment == "top-speed":
        res = top_speed.identify_top_speed(log, source=source)
    elif experiment == "presliding":
        res = presliding.identify_presliding(log, rack=rack, source=source)
    else:
        raise ValueError(f"unknown experiment {experiment!r}; known: {', '.join(EXPERIMENTS)}")
    if log_info is not None:
        res.log_info = dict(log_info)
    return res


def run_all(
    rack: RackParams | None = None,
    controller: ControllerParams | None = None,
    *,
    substeps: int = 20,
    quick: bool = False,
    on_step: Callable[[str], None] | None = None,
) -> dict[str, Identification]:
    """All the experiments on the simulated rack; the dynamic one feeds the identified friction model forward,
    as the thesis did (section 4.3).  ``on_step(name)`` is called as each experiment starts (progress)."""
    rack = rack or RackParams()
    controller = controller or ControllerParams()
    results: dict[str, Identification] = {}
    for exp in EXPERIMENTS:
        if on_step is not None:
            on_step(exp)
        fm = None
        if exp == "dynamic":
            fm = {k: results["friction"].values[k] for k in friction.THESIS_FRICTION}
        log = simulate_log(exp, rack, controller, substeps=substeps, quick=quick, friction_model=fm)
        results[exp] = analyse(exp, log, controller=controller, rack=rack)
    return results


def analyse_logs(
    logs: Mapping, controller: ControllerParams | None = None, rack: RackParams | None = None
) -> dict[str, Identification]:
    """Each log of :func:`read_logs` analysed; ``controller`` is the one that recorded them (its friction model
    is subtracted from a dynamic log without ``tau_ref``), ``rack`` the configuration's (:func:`analyse`)."""
    return {
        exp: analyse(exp, log, controller=controller, source=info.source, log_info=info.summary(), rack=rack)
        for exp, (log, info) in logs.items()
    }


def identified_values(results: Mapping[str, Identification]) -> dict:
    """The flat set of identified values (``identified.json``) from whichever experiments are present."""
    out: dict = {}
    keys = {
        "backlash": ("gap_motor1_um", "gap_motor2_um", "alpha_motor1_deg", "alpha_motor2_deg"),
        "friction": ("friction_poly1", "friction_poly2", "friction_breakpoint_mm_s"),
        "static-friction": ("static_friction_permille",),
        "dynamic": ("b",),
        "top-speed": ("top_speed_mm_s",),
        "presliding": (
            "presliding_stiffness_n_per_um",
            "presliding_chain_stiffness_n_per_um",
            "presliding_damping_ratio",
            "presliding_elastic_fraction",
        ),
    }
    for exp, names in keys.items():
        if exp in results:
            for k in names:
                out[k] = results[exp].values[k]
    return out


@dataclass
class AllResult:
    """What the pipeline produced: the identifications, the values, the checks, the behaviour targets.

    ``mode`` is ``simulated`` (checked against the calibration targets: :attr:`all_pass` decides the exit code;
    the behaviour targets are reported beside them) or ``logs`` (another rack: the checks are a comparison with
    the thesis, never a failure).
    """

    results: dict[str, Identification]
    identified: dict
    checks: list[dict]
    behaviour: list[Behaviour] = field(default_factory=list)
    behaviour_runs: dict = field(default_factory=dict)
    command: str = ""
    mode: str = "simulated"
    source: str = "the simulated rack"
    profiles: dict[str, Path] = field(default_factory=dict)

    @property
    def all_pass(self) -> bool:
        return all(r["pass"] is not False for r in self.checks)


def identify_simulated(
    config_files: Sequence = (),
    sets: Sequence[str] = (),
    *,
    exp_dir=None,
    quick: bool = False,
    behaviour: bool = True,
    command: str = "",
    on_step: Callable[[str], None] | None = None,
) -> AllResult:
    """The pipeline on the simulated rack of the configuration: experiments, analysis, checks, behaviour.

    ``on_step(name)`` is called as each of the :data:`SIMULATED_STEPS` starts (a progress display).
    """
    from .. import run as runner

    cfg = runner.resolve("step", config_files, list(sets), exp_dir=exp_dir)
    results = run_all(cfg.rack, cfg.controller, substeps=cfg.simulation.substeps, quick=quick, on_step=on_step)
    identified = identified_values(results)
    checks = calibration_checks(identified, rack=cfg.rack)
    if behaviour and on_step is not None:
        on_step(BEHAVIOUR_STEP)
    beh, runs = behaviour_targets(config_files, sets, exp_dir=exp_dir) if behaviour else ([], {})
    return AllResult(results, identified, checks, beh, runs, command=command)


def identify_logs(
    directory,
    config_files: Sequence = (),
    sets: Sequence[str] = (),
    *,
    exp_dir=None,
    log_format: str = "auto",
    channels=None,
    repair: bool = False,
    write_rack=None,
    write_controller=None,
    command: str = "",
) -> AllResult:
    """The pipeline on the logs of a rack (:func:`find_logs`): read, analyse, compare; optionally write the rack
    profile and the controller's feed-forward (:func:`dualmotor_cli.identify.profile.write_profiles`)."""
    from .. import run as runner
    from .profile import write_profiles

    cfg = runner.resolve("step", config_files, list(sets), exp_dir=exp_dir)
    results = analyse_logs(read_logs(directory, log_format=log_format, channels=channels, repair=repair),
                           cfg.controller, cfg.rack)  # fmt: skip
    identified = identified_values(results)
    checks = [{**c, "pass": None} for c in calibration_checks(identified, rack=cfg.rack)]
    res = AllResult(results, identified, checks, command=command, mode="logs", source=f"the logs in {directory}")
    if write_rack is not None or write_controller is not None:
        res.profiles = write_profiles(results, cfg.rack, rack_path=write_rack, controller_path=write_controller,
                                      command=command, exp_dir=exp_dir)  # fmt: skip
    return res
