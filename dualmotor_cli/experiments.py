"""The experiment registry: one record per experiment, read by the CLI, sweeps, the suite and the report.

An experiment is a YAML file ``experiments/<name>.yaml`` composed on top of the base files (:data:`BASE_FILES`).
Any such file is an experiment; no code names it.  The records below add what a YAML file cannot say by itself:
which section of the chapter-6 report analyses it, which thesis figures it mirrors, and the commands that add its
runs to a results directory.  An experiment found only as a file gets a plain record whose one-line doc is the
first comment line of its YAML.

Report sections are named as ``"module:function"`` strings and imported only when a report is built, so listing
or running experiments never imports matplotlib.
"""

from __future__ import annotations

import os
from dataclasses import dataclass, replace
from pathlib import Path

__all__ = ["BASE_FILES", "BUILTIN", "Experiment", "experiments_dir", "get", "names", "registry"]

#: Files under ``experiments/`` every run starts from, in this order; the experiment's own file comes after.
BASE_FILES = ("rack.yaml", "controller.yaml", "strategy.yaml", "scenario.yaml", "simulation.yaml")


@dataclass(frozen=True)
class Experiment:
    """One experiment: its YAML, its one-line doc, its report section and how to add its runs.

    Attributes
    ----------
    name : str
        ``dualmotor run NAME``; the YAML is ``<experiments dir>/NAME.yaml``.
    doc : str
        One line for ``--help`` and ``dualmotor list experiments``.
    path : Path or None
        The YAML file (None for a built-in record whose file is not in the experiments directory).
    report_section : str or None
        ``"module:function"`` that adds the experiment's section to the chapter-6 report (None: listed under
        "other experiments").
    thesis_figures : tuple of str
        Thesis figures the experiment mirrors (e.g. ``("6.2", "6.3")``).
    hint : str
        Commands that add the runs its report section needs to a results directory: one shell command per
        line, ``DIR`` standing for that directory (the report substitutes it).
    """

    name: str
    doc: str
    path: Path | None = None
    report_section: str | None = None
    thesis_figures: tuple[str, ...] = ()
    hint: str = ""


#: What the built-in experiments add to their YAML, in the report's order (thesis chapter 6, then section 8.1).
BUILTIN: tuple[Experiment, ...] = (
    Experiment(
        "limit-cycle",
        "p_ref = 0 held after a short push (figure 6.1); --lambda v --sign av: full torque control.",
        thesis_figures=("6.1",),
        report_section="dualmotor_cli.chapter6.sections:limit_cycle",
        hint=("dualmotor run limit-cycle --out DIR\ndualmotor run limit-cycle --lambda v --sign av --out DIR"),
    ),
    Experiment(
        "step",
        "Finite-jerk step of figure 6.2 (j 300, a 200, v 200 mm/s, 300 mm).",
        thesis_figures=("6.2", "6.3"),
        report_section="dualmotor_cli.chapter6.sections:step",
        hint=(
            "dualmotor run step --lambda none --out DIR\n"
            "dualmotor run step --lambda v --sign av --out DIR\n"
            "dualmotor run step --lambda s --sign av --out DIR\n"
            "dualmotor run step --lambda s --sign s --out DIR"
        ),
    ),
    Experiment("step-infinite-jerk", "Infinite-jerk step (eqs. 3.1-3.9) with the figure 6.2 limits."),
    Experiment(
        "cosine",
        "Cosine trajectory of figure 6.4 (A = 90 mm, T = 3 s).",
        thesis_figures=("6.4", "6.5"),
        report_section="dualmotor_cli.chapter6.sections:cosine",
        hint=(
            "dualmotor run cosine --lambda none --out DIR\n"
            "dualmotor run cosine --lambda v --sign av --out DIR\n"
            "dualmotor run cosine --lambda s --sign av --out DIR\n"
            "dualmotor run cosine --lambda s --sign s --out DIR"
        ),
    ),
    Experiment(
        "weight",
        "140 N weight applied and removed after a step (figures 6.6-6.15); cases: --initial-sign same|opposite; "
        "repetition k: --set scenario.seed=k.",
        thesis_figures=("6.6", "6.7", "6.8", "6.9", "6.10", "6.11", "6.12", "6.13", "6.14", "6.15"),
        report_section="dualmotor_cli.chapter6.sections_disturbance:weight",
        hint=(
            "dualmotor run weight --lambda none "
            "--set scenario.force_sign_relative_to_motor2=same --out DIR\n"
            "dualmotor run weight --lambda none "
            "--set scenario.force_sign_relative_to_motor2=opposite --out DIR\n"
            "dualmotor run weight --lambda v --sign av "
            "--set scenario.force_sign_relative_to_motor2=same --out DIR\n"
            "dualmotor run weight --lambda v --sign av "
            "--set scenario.force_sign_relative_to_motor2=opposite --out DIR\n"
            "dualmotor run weight --lambda s --sign av "
            "--set scenario.force_sign_relative_to_motor2=same --out DIR\n"
            "dualmotor run weight --lambda s --sign av "
            "--set scenario.force_sign_relative_to_motor2=opposite --out DIR\n"
            "dualmotor run weight --lambda s --sign s "
            "--set scenario.force_sign_relative_to_motor2=same --out DIR\n"
            "dualmotor run weight --lambda s --sign s "
            "--set scenario.force_sign_relative_to_motor2=opposite --out DIR"
        ),
    ),
    Experiment(
        "weight-sweep",
        "Smooth force pulse (half-sine; --set scenario.profile=trapezoid: ramps) of any magnitude "
        "(--set scenario.force_n=F), section 8.1.",
        report_section="dualmotor_cli.chapter6.sections_disturbance:weight_sweep",
        hint=(
            "dualmotor run weight-sweep --lambda none --set scenario.force_n=50 --out DIR\n"
            "dualmotor run weight-sweep --lambda none --set scenario.force_n=140 --out DIR\n"
            "dualmotor run weight-sweep --lambda v --sign av --set scenario.force_n=50 --out DIR\n"
            "dualmotor run weight-sweep --lambda v --sign av --set scenario.force_n=140 --out DIR\n"
            "dualmotor run weight-sweep --lambda s --sign av --set scenario.force_n=50 --out DIR\n"
            "dualmotor run weight-sweep --lambda s --sign av --set scenario.force_n=140 --out DIR"
        ),
    ),
    Experiment(
        "stiffness",
        "Slow force ramp at standstill: deflection against force, stiffness in N/um (section 8.1).",
        report_section="dualmotor_cli.chapter6.sections_disturbance:stiffness",
        hint=(
            "dualmotor run stiffness --lambda none --set scenario.force_sign_relative_to_motor2=opposite --out DIR\n"
            "dualmotor run stiffness --lambda s --sign av --set scenario.force_sign_relative_to_motor2=same --out DIR"
        ),
    ),
)


def experiments_dir(path: str | os.PathLike | None = None) -> Path:
    """Where the experiment YAML files are: ``path``, ``$DUALMOTOR_EXPERIMENTS``, ``./experiments`` or the package's."""
    from .config import ConfigError

    for cand in (path, os.environ.get("DUALMOTOR_EXPERIMENTS"), "experiments"):
        if cand and Path(cand).is_dir():
            return Path(cand)
    packaged = Path(__file__).resolve().parent / "_experiments"  # installed with the package (pyproject.toml)
    if packaged.is_dir():
        return packaged
    raise ConfigError(f"no experiments directory found (looked for {path or './experiments'})")


def _first_comment(path: Path) -> str:
    try:
        with open(path, encoding="utf-8") as f:
            for line in f:
                text = line.strip()
                if text.startswith("#"):
                    return text.lstrip("#").strip()
                if text:
                    break
    except (OSError, UnicodeDecodeError):
        pass
    return ""


def registry(exp_dir: str | os.PathLike | None = None) -> dict[str, Experiment]:
    """Every experiment of the experiments directory, by name: built-ins in their order, then the others sorted."""
    d = experiments_dir(exp_dir)
    files = {p.stem: p for p in sorted(d.glob("*.yaml")) if p.name not in BASE_FILES}
    out: dict[str, Experiment] = {}
    for rec in BUILTIN:
        if rec.name in files:
            out[rec.name] = replace(rec, path=files.pop(rec.name))
    for name, path in files.items():
        out[name] = Experiment(name, _first_comment(path) or f"experiment defined by {path.name}", path)
    return out


def names(exp_dir: str | os.PathLike | None = None) -> list[str]:
    """The names of :func:`registry`."""
    return list(registry(exp_dir))


def get(name: str, exp_dir: str | os.PathLike | None = None) -> Experiment:
    """The record of ``name``; a ConfigError naming the known experiments otherwise."""
    from .config import ConfigError

    reg = registry(exp_dir)
    if name not in reg:
        raise ConfigError(f"unknown experiment {name!r}; known: {', '.join(reg)}")
    return reg[name]
