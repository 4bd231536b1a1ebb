"""Calibration of the unidentified rack parameters to the thesis's calibration set (``dualmotor calibrate``).

The search (optuna, TPE by default) proposes a candidate rack inside the ranges of a calibration file
(``experiments/calibration/thesis.yaml``).  Each candidate is judged over a small ensemble around it, never on one
run: member ``m`` perturbs every parameter by the same standard-normal draw ``z[m]`` for every candidate (paired;
member 0 is the candidate itself).  The members run the calibration experiments -- limit cycles (figure 6.1), the
step (figures 6.2, 6.3) and the cosine without compensation, with their rigid twins and K_p 90 runs, the step
with table 4.4's and table 4.3's velocity loops and the velocity steps of tables 4.1-4.3 (the chapter-4 tuning
claims) -- through
:func:`dualmotor_cli.studies.sweep.engine.run_specs`, so any sweep executor works, into
``<out>/trials/<number>/`` with the ensemble layout the report reads (``member`` column, ``sweep.yaml`` with an
``ensemble:`` section).  The objective is the mean over the calibration-set claims (:mod:`.chapter6.claims`) of
the fraction of members in which each holds; the validation set is never in it.

The study lives in SQLite storage (``<out>/study.db`` unless ``storage`` says otherwise) under its name, so a
killed or interrupted calibration resumes where it stopped (Ctrl-C raises KeyboardInterrupt once the runs in
flight finish, and writes nothing more); the study records the ensemble around its candidates
(:data:`ENSEMBLE_OPTIONS`) and refuses to resume on another.  At the end the best candidates are checked, in
order, against the identification targets (``dualmotor identify all``, quick) and the first that meets every
target is written out as a rack profile with a short report (if none of them does, the best is written with a
header naming what it misses); its validation-set verdicts (cosine with compensation, weight, conclusion)
are evaluated on the same members and reported apart.

One topic in one module (over 600 lines): the calibration file, the runs of a candidate's members, the study
that asks for candidates and the rack profile and report it writes are read together, and no other study uses
any of them.
"""

from __future__ import annotations

import dataclasses
import json
import math
import os
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from ..config import ConfigError
from ..experiments import SETTINGS
from ..reference import thesis_values
from ..util import interrupt
from .resume import check_ensemble, record_ensemble
from .sweep.executors import DEFAULT_EXECUTION, Execution

__all__ = [
    "CALIBRATION_EXPERIMENTS",
    "VALIDATION_EXPERIMENTS",
    "CalibrationSpec",
    "Parameter",
    "calibrate",
    "candidate_specs",
    "default_point",
    "load_spec",
    "member_values",
    "off_the_ends",
    "start_point",
]

#: The thesis's control settings (:data:`dualmotor_cli.experiments.SETTINGS`) under the labels the sweep files
#: give them (experiments/sweeps/thesis.yaml: the summary's ``strategy`` column).
STRATEGIES: dict[str, tuple[str, ...]] = {
    "none": SETTINGS["none"].sets,
    "lambda_v-av": SETTINGS["lv_av"].sets,
    "lambda_s-av": SETTINGS["ls_av"].sets,
}

#: A run's variants: ``(dimension, label, sets)`` each; ``()`` is the experiment as it is.
Variants = tuple[tuple[str, str, tuple[str, ...]], ...]

#: The tuning claims' twins of a trajectory (no compensation): backlash off, the edge at K_p 90 and its rigid twin
#: (the blocks of experiments/sweeps/thesis-ensemble.yaml).
_TWINS: tuple[Variants, ...] = (
    (("twin", "rigid", ("rack.backlash_enabled=false",)),),
    (("twin", "K_p 90", ("controller.k_p_per_s=90",)),),
    (("twin", "K_p 90 rigid", ("controller.k_p_per_s=90", "rack.backlash_enabled=false")),),
)
#: The velocity loop's claims: the step with table 4.4, and with table 4.3's reference weight ...
_VELOCITY_LOOP: tuple[Variants, ...] = (
    (("velocity loop", "table 4.4", ("controller.preset=table_4_4",)),),
    (
        (
            "velocity loop",
            "table 4.4, β_v 0.65",
            ("controller.preset=table_4_4", "controller.pi_variant=reference_weight", "controller.beta_v=0.65"),
        ),
    ),  # fmt: skip
)
_VELOCITY = thesis_values()["claims"]["velocity"]
#: ... and velocity steps with tables 4.1-4.3 at the references of ``claims.velocity`` (thesis_values.yaml).
_VELOCITY_STEPS: tuple[Variants, ...] = tuple(
    (("table", f"table 4.{t}", (f"controller.preset=table_4_{t}",)),
     ("reference", f"{v:g} mm/s", (f"trajectory.velocity_mm_s={float(v)!r}",)))
    for t in (1, 2, 3)
    for v in (*_VELOCITY["low_references_mm_s"], *_VELOCITY["high_references_mm_s"])
)  # fmt: skip

#: What the objective runs: the calibration set's experiments, settings and variants.
CALIBRATION_EXPERIMENTS: tuple[tuple[str, tuple[str, ...], tuple[Variants, ...]], ...] = (
    ("limit-cycle", ("none", "lambda_v-av"), ((),)),
    ("step", ("none", "lambda_v-av", "lambda_s-av"), ((),)),
    ("cosine", ("none",), ((),)),
    ("step", ("none",), _TWINS + _VELOCITY_LOOP),
    ("cosine", ("none",), _TWINS),
    ("velocity-step", ("none",), _VELOCITY_STEPS),
)

#: What only the held-out report runs: the rest of the validation set's experiments.
VALIDATION_EXPERIMENTS: tuple[tuple[str, tuple[str, ...], tuple[Variants, ...]], ...] = (
    ("cosine", ("lambda_v-av", "lambda_s-av"), ((),)),
    ("weight", ("none", "lambda_v-av", "lambda_s-av"), ((),)),
)

WEIGHT_CASES = ("same", "opposite")
DEFAULT_SPEC = "calibration/thesis.yaml"


@dataclass(frozen=True)
class Parameter:
    """One fitted parameter: a configuration key (or the motor mass of the mass split) and its range.

    The *mechanism* choice (``switches:`` of the calibration file, :data:`MECHANISM`) picks at most one of the
    listed ``<effect>_enabled`` keys (the rack model runs one mechanism branch at a time): its value is 0 for
    none, i for the i-th switch, and the members around a candidate all share it.
    """

    key: str
    low: float
    high: float
    log: bool = False
    choices: tuple[str, ...] = ()

    @property
    def switch(self) -> bool:
        return bool(self.choices)

    def perturb(self, x: float, z: float, perturbation: float) -> float:
        """``x`` moved by ``z`` standard deviations of the member spread, clipped to the range."""
        if self.switch:
            return float(x)
        y = x * math.exp(perturbation * z) if self.log else x + perturbation * (self.high - self.low) * z
        return float(min(self.high, max(self.low, y)))


MOTOR_MASS = "motor_mass_kg"
MECHANISM = "mechanism"
#: Targets counted as missed when a candidate's identification cannot run at all (more than the five there are).
UNIDENTIFIABLE = 10


@dataclass(frozen=True)
class CalibrationSpec:
    """A calibration file: the parameters, the mass split, the ensemble around each candidate."""

    parameters: tuple[Parameter, ...]
    total_mass_kg: float | None = None  # with a mass split: motors get MOTOR_MASS each, the cart the rest
    members: int = 4
    perturbation: float = 0.1
    seed: int = 0
    source: str = ""
    fixed_sets: tuple[str, ...] = ()  # ``sets:``: what every candidate has (the flank law the fit is over, say)

    def config_values(self, values: Mapping[str, float]) -> dict[str, float | bool]:
        """The configuration keys and values of a parameter point (the mass split expanded to its three keys)."""
        out: dict[str, float] = {}
        for p in self.parameters:
            v = float(values[p.key])
            if p.switch:
                out.update({k: int(round(v)) == i for i, k in enumerate(p.choices, start=1)})
            elif p.key == MOTOR_MASS:
                out.update({"rack.motor1_mass_kg": v, "rack.motor2_mass_kg": v})
                out["rack.cart_mass_kg"] = float(self.total_mass_kg - 2 * v)
            else:
                out[p.key] = v
        return out

    def sets(self, values: Mapping[str, float]) -> list[str]:
        """The ``--set`` overrides of a parameter point (the file's fixed ``sets:`` first)."""
        return [*self.fixed_sets, *(f"{k}={v!r}" for k, v in self.config_values(values).items())]

    def fixed_values(self) -> dict[str, Any]:
        """The fixed ``sets:`` as configuration keys and values."""
        return {k: yaml.safe_load(v) for k, _, v in (x.partition("=") for x in self.fixed_sets)}


def _number(x: Any, where: str) -> float:
    if isinstance(x, bool) or not isinstance(x, int | float) or not math.isfinite(x):
        raise ConfigError(f"{where}: expected a finite number, got {x!r}")
    return float(x)


def _parameter(key: str, entry: Any, where: str) -> Parameter:
    if not isinstance(entry, Mapping):
        raise ConfigError(f"{where}: expected {{low, high, log}}, got {entry!r}")
    unknown = set(entry) - {"low", "high", "log"}
    if unknown:
        raise ConfigError(f"{where}.{sorted(unknown)[0]}: unknown key (known: low, high, log)")
    low, high = _number(entry.get("low"), f"{where}.low"), _number(entry.get("high"), f"{where}.high")
    log = entry.get("log", False)
    if not isinstance(log, bool):
        raise ConfigError(f"{where}.log: expected true or false, got {log!r}")
    if not low < high:
        raise ConfigError(f"{where}: low ({low:g}) must be below high ({high:g})")
    if log and low <= 0:
        raise ConfigError(f"{where}: a log range needs low > 0, got {low:g}")
    return Parameter(key, low, high, log)


def load_spec(path: str | os.PathLike | None = None, *, exp_dir: str | os.PathLike | None = None) -> CalibrationSpec:
    """Read and validate a calibration file (default ``experiments/calibration/thesis.yaml``).

    Every key must be a configuration key whose range ends are valid values of it (checked by resolving the
    step experiment with each end, the one validator of :func:`dualmotor_cli.run.config.resolve`).

    Raises
    ------
    ConfigError
        One line naming the key and the file.
    """
    from .. import experiments
    from .. import run as runner

    p = Path(path) if path is not None else experiments.experiments_dir(exp_dir) / DEFAULT_SPEC
    try:
        data = yaml.safe_load(p.read_text(encoding="utf-8"))
    except OSError as exc:
        raise ConfigError(f"{p}: cannot read the calibration file ({exc.strerror or exc})") from None
    except yaml.YAMLError as exc:
        raise ConfigError(f"{p}: not valid YAML ({' '.join(str(exc).split())})") from None
    if not isinstance(data, Mapping):
        raise ConfigError(f"{p}: expected a mapping with parameters, members, perturbation, seed")
    unknown = set(data) - {"parameters", "mass_split", "switches", "members", "perturbation", "seed", "sets"}
    if unknown:
        raise ConfigError(f"{sorted(unknown)[0]}: unknown key in {p}")
    params_in = data.get("parameters") or {}
    if not isinstance(params_in, Mapping) or not (params_in or data.get("mass_split") or data.get("switches")):
        raise ConfigError(f"parameters: expected a mapping of configuration keys to ranges in {p}")
    params = [_parameter(str(k), v, f"parameters.{k}") for k, v in params_in.items()]
    total = None
    if data.get("mass_split") is not None:
        ms = data["mass_split"]
        if not isinstance(ms, Mapping) or set(ms) != {"total_kg", MOTOR_MASS}:
            raise ConfigError(f"mass_split: expected total_kg and {MOTOR_MASS} in {p}")
        total = _number(ms["total_kg"], "mass_split.total_kg")
        mp = _parameter(MOTOR_MASS, ms[MOTOR_MASS], f"mass_split.{MOTOR_MASS}")
        if 2 * mp.high >= total:
            raise ConfigError(f"mass_split.{MOTOR_MASS}.high: two motors of {mp.high:g} kg leave no cart of {total:g}")
        params.append(mp)
    switches = data.get("switches") or []
    if not isinstance(switches, list) or not all(isinstance(k, str) for k in switches):
        raise ConfigError(f"switches: expected a list of boolean configuration keys in {p}")
    for k in switches:
        if not k.endswith("_enabled"):
            raise ConfigError(f"switches.{k}: a switch is a mechanism's <effect>_enabled key in {p}")
        if switches.count(k) > 1 or k in {q.key for q in params}:
            raise ConfigError(f"switches.{k}: listed twice in {p}")
    if switches:
        params.append(Parameter(MECHANISM, 0.0, float(len(switches)), choices=tuple(switches)))
    members = data.get("members", 4)
    if isinstance(members, bool) or not isinstance(members, int) or members < 1:
        raise ConfigError(f"members: expected an integer >= 1, got {members!r} in {p}")
    perturbation = _number(data.get("perturbation", 0.1), "perturbation")
    if perturbation < 0:
        raise ConfigError(f"perturbation: expected >= 0, got {perturbation:g} in {p}")
    seed = data.get("seed", 0)
    if isinstance(seed, bool) or not isinstance(seed, int):
        raise ConfigError(f"seed: expected an integer, got {seed!r} in {p}")
    fixed = data.get("sets") or []
    if not isinstance(fixed, list) or not all(
        isinstance(x, str) and "=" in x and "." in x.split("=")[0] for x in fixed
    ):
        raise ConfigError(f"sets: expected a list of section.key=value overrides in {p}")
    if {x.split("=")[0] for x in fixed} & {k for q in params for k in ([q.key] if q.key != MOTOR_MASS else [])}:
        raise ConfigError(f"sets: a fitted parameter cannot also be fixed in {p}")
    spec = CalibrationSpec(tuple(params), total, members, perturbation, seed, str(p), tuple(fixed))
    for k in switches:
        if not k.startswith("rack."):
            raise ConfigError(f"switches.{k}: a mechanism is a rack key (rack.<effect>_enabled) in {p}")
    for choice in range(len(switches) + 1):  # every mechanism (and none) with both ends of every range
        for end in ("low", "high"):
            point = {q.key: (float(choice) if q.switch else getattr(q, end)) for q in spec.parameters}
            try:
                runner.resolve("step", sets=spec.sets(point), exp_dir=exp_dir)
            except ConfigError as exc:
                what = f", with {switches[choice - 1]} on" if choice else ""
                raise ConfigError(f"{exc} (the {end} end of a range{what} in {p})") from None
    return spec


def default_point(spec: CalibrationSpec, *, rack: str | None = None, exp_dir=None) -> dict[str, float]:
    """The parameters' values in the rack as the YAML composes it (``rack``: a profile): the ensemble's centre
    for "the verdicts around the default rack"."""
    from ..run.config import default_rack

    r = default_rack(exp_dir, rack=rack)

    def value(p: Parameter) -> float:
        if p.switch:  # the first switch that is on (0: none)
            on = [i for i, k in enumerate(p.choices, start=1) if getattr(r, k.split(".", 1)[1])]
            return float(on[0] if on else 0)
        return float(r.motor1_mass_kg if p.key == MOTOR_MASS else getattr(r, p.key.split(".", 1)[1]))

    return {p.key: value(p) for p in spec.parameters}


def start_point(spec: CalibrationSpec, rack: str) -> dict[str, float]:
    """A rack profile's values of the fitted parameters, as a study's first candidate (``--start``).

    Raises ConfigError (one line) for an unknown profile or a value outside its parameter's range.
    """
    point = default_point(spec, rack=rack)
    for p in spec.parameters:
        if not p.switch and not p.low <= point[p.key] <= p.high:
            raise ConfigError(f"--start {rack}: {p.key} = {point[p.key]:g} lies outside [{p.low:g}, {p.high:g}]")
    return point


def off_the_ends(spec: CalibrationSpec, values: Mapping[str, float], margin: float) -> bool:
    """Whether every fitted value lies at least ``margin`` of its range (log ranges in log) from either end."""
    for p in spec.parameters:
        if p.switch or p.key not in values:
            continue
        v = float(values[p.key])
        x = (math.log(v / p.low) / math.log(p.high / p.low)) if p.log else (v - p.low) / (p.high - p.low)
        if min(x, 1.0 - x) < margin:
            return False
    return True


def member_values(spec: CalibrationSpec, candidate: Mapping[str, float], members: int | None = None) -> list[dict]:
    """The parameter values of each member around ``candidate`` (member 0 is the candidate itself).

    The draws ``z`` come from ``spec.seed`` alone, so every candidate gets the same perturbations.
    """
    n = spec.members if members is None else members
    z = np.random.default_rng(spec.seed).standard_normal((n, len(spec.parameters)))
    z[0] = 0.0
    return [
        {
            p.key: p.perturb(float(candidate[p.key]), float(z[m, j]), spec.perturbation)
            for j, p in enumerate(spec.parameters)
        }
        for m in range(n)
    ]


def candidate_specs(spec: CalibrationSpec, candidate: Mapping[str, float], experiments=CALIBRATION_EXPERIMENTS):
    """The :class:`~dualmotor_cli.studies.sweep.spec.RunSpec` of every member's runs of ``experiments``."""
    from .sweep.spec import RunSpec

    out = []
    for m, values in enumerate(member_values(spec, candidate)):
        member_sets = tuple(spec.sets(values))
        columns = (("member", m), *spec.config_values(values).items())
        for experiment, strategies, variant_list in experiments:
            cases = WEIGHT_CASES if experiment == "weight" else (None,)
            for label in strategies:
                for case in cases:
                    for extra in variant_list:
                        case_sets = (f"scenario.force_sign_relative_to_motor2={case}",) if case else ()
                        extra_sets = tuple(x for _, _, sets in extra for x in sets)
                        variants = (*((("initial_sign", case),) if case else ()), *((d, v) for d, v, _ in extra))
                        sets = (*STRATEGIES[label], *case_sets, *extra_sets, *member_sets)
                        overrides = (*extra_sets, *member_sets)
                        out.append(RunSpec(experiment, label, sets, variants, overrides, 0, (), columns))
    return out


def ensemble_yaml(spec: CalibrationSpec, candidate: Mapping[str, float]) -> dict:
    """The ``sweep.yaml`` of a candidate's members: every drawn configuration key is an ensemble parameter (the
    report and the verdicts pool them, so the members are one row and one reference context)."""
    params = {}
    for p in spec.parameters:
        if p.switch:  # the same in every member: not drawn
            continue
        keys = ["rack.motor1_mass_kg", "rack.motor2_mass_kg", "rack.cart_mass_kg"] if p.key == MOTOR_MASS else [p.key]
        for k in keys:
            dist = "lognormal" if p.log else "normal"
            params[k] = {"dist": dist, "around": float(candidate[p.key]), "spread": spec.perturbation}
    return {
        "name": "calibration candidate",
        "ensemble": {"members": spec.members, "seed": spec.seed, "sampler": "random", "parameters": params},
    }


#: What fixes a calibration's ensemble, by the study's user attribute (a resumed study must keep it).
ENSEMBLE_OPTIONS = {
    "members": "--members",
    "seed": "--seed",
    "perturbation": "perturbation (the calibration file's)",
    "spec": "--spec",
}


def ensemble_attrs(spec: CalibrationSpec) -> dict[str, Any]:
    """The study's record of the members around each candidate (:func:`.resume.check_ensemble`)."""
    return {
        "members": spec.members,
        "seed": spec.seed,
        "perturbation": spec.perturbation,
        "spec": str(Path(spec.source).resolve()) if spec.source else None,
    }


def run_candidate(
    spec: CalibrationSpec,
    candidate: Mapping[str, float],
    out_dir: Path,
    *,
    execution: Execution = DEFAULT_EXECUTION,
    experiments=CALIBRATION_EXPERIMENTS,
):
    """Run the members of ``candidate`` into ``out_dir`` and evaluate every claim: a :class:`.verdicts.Evaluation`."""
    from ..chapter6.load import load_results
    from ..chapter6.verdicts import evaluate
    from ..util.fileio import atomic_write_text
    from .sweep.engine import run_specs

    out_dir.mkdir(parents=True, exist_ok=True)
    # a candidate's runs keep no time series and always resume
    if run_specs(candidate_specs(spec, candidate, experiments), out_dir,
                 execution=dataclasses.replace(execution, timeseries="none", resume=True)).interrupted:  # fmt: skip
        raise KeyboardInterrupt  # the finished runs are kept; claims over a part of the members would mislead
    atomic_write_text(out_dir / "sweep.yaml", yaml.safe_dump(ensemble_yaml(spec, candidate), sort_keys=False))
    return evaluate(load_results(out_dir))


def claim_fractions(ev, set_name: str) -> dict[str, float | None]:
    """``{claim id: fraction of members}`` of one claim set of an evaluation."""
    return {c.claim.id: c.fraction for f in ev.findings.values() if f.set == set_name for c in f.claims}


def objective_value(fractions: Mapping[str, float | None]) -> float:
    """The mean fraction over the claims (a claim no member could check counts as 0)."""
    vals = [0.0 if f is None else f for f in fractions.values()]
    return float(np.mean(vals)) if vals else 0.0


@dataclass
class CalibrationResult:
    """What a calibration found: the study's best candidates, the chosen one and its verdicts."""

    study_name: str
    storage: str
    trials: int
    best: dict[str, float] | None
    score: float | None
    calibration: dict[str, float | None] = field(default_factory=dict)
    validation: dict[str, float | None] = field(default_factory=dict)
    identification: list[dict] = field(default_factory=list)
    identification_pass: bool | None = None
    rack_path: Path | None = None
    report_path: Path | None = None


def identification_checks(spec: CalibrationSpec, values: Mapping[str, float]) -> tuple[bool, list[dict]]:
    """Quick ``identify all`` on a candidate: (every target met, the checks).

    A rack whose identification cannot even run (its friction experiment rattles, say) misses every target: one
    check that says why, counted as :data:`UNIDENTIFIABLE` targets missed, so the search treats it as the worst
    infeasible candidate instead of stopping the study.
    """
    from ..identify.common import IdentificationError
    from ..identify.pipeline import identify_simulated

    try:
        res = identify_simulated(sets=spec.sets(values), quick=True, behaviour=False)
    except IdentificationError as exc:
        why = " ".join(str(exc).split())[:200]
        return False, [{"quantity": f"identification impossible: {why}", "identified": None,
                        "thesis": None, "pass": False, "missed": UNIDENTIFIABLE}]  # fmt: skip
    checks = [
        {"quantity": c["quantity"], "identified": c["identified"], "thesis": c["thesis"], "pass": c["pass"]}
        for c in res.checks
        if c.get("pass") is not None
    ]
    return res.all_pass, checks


def targets_missed(checks: list[dict]) -> int:
    """How many identification targets a candidate misses (an unidentifiable one: all of them)."""
    return sum(c.get("missed", 1) for c in checks if c["pass"] is False)


def calibrated_rack_yaml(
    spec: CalibrationSpec, values: Mapping[str, float], score: float, study: str, ident: list[dict] | None = None
) -> str:
    rack: dict[str, float | bool] = {}
    for key, v in {**spec.fixed_values(), **spec.config_values(values)}.items():
        if key.startswith("rack."):
            rack[key.split(".", 1)[1]] = v
    head = (
        "# Rack fitted by `dualmotor calibrate` to the calibration-set claims (docs/calibration.md)\n"
        f"# study {study!r}: mean fraction of members per calibration claim {score:.3f}; only the unidentified\n"
        "# parameters are set here, everything else is experiments/rack.yaml's.\n"
    )
    missed = [c["quantity"] for c in ident or () if c["pass"] is False]
    if missed:
        head += "# NOT an identification-keeping rack: it misses " + "; ".join(missed) + ".\n"
    return head + yaml.safe_dump({"rack": rack}, sort_keys=False)


def calibrate(
    out_dir: str | os.PathLike,
    *,
    spec: CalibrationSpec,
    trials: int = 20,
    storage: str | None = None,
    study_name: str = "calibrate",
    sampler: str = "tpe",
    execution: Execution = DEFAULT_EXECUTION,
    validate: bool = True,
    identification_tries: int = 10,
    constrain: bool = True,
    on_trial: Callable[[int, float, dict], None] | None = None,
    start: Mapping[str, float] | None = None,
    edge_margin: float = 0.0,
) -> CalibrationResult:
    """Run (or resume) the study, then write the best identification-keeping candidate (see the module doc).

    ``edge_margin``: choose only among candidates whose every value lies at least this fraction of its range from
    either end (:func:`off_the_ends`; all of them if none does).

    ``constrain``: check every trial against the identification targets (quick ``identify all``, a few seconds)
    and give TPE the number of targets missed as its constraint, so the search keeps to racks identification
    still accepts; the chosen candidate is the best feasible one.  Without it only the best
    ``identification_tries`` candidates are checked at the end.

    Writes ``<out>/study.db`` (unless ``storage``), ``<out>/trials/<n>/``, ``<out>/thesis-calibrated.yaml``,
    ``<out>/calibration.md`` and ``<out>/calibration.json``.
    """
    import optuna

    from ..util.fileio import atomic_write_json, atomic_write_text
    from .sweep.executors import make_executor

    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    url = storage or f"sqlite:///{(out / 'study.db').resolve()}"

    def constraints(trial) -> list[float]:
        return list(trial.user_attrs.get("constraint", [0.0]))

    kw = {"constraints_func": constraints} if constrain else {}

    def tpe():
        import warnings

        with warnings.catch_warnings():  # optuna 5 deprecates constraints_func for Trial.set_constraint (not in 3.x)
            warnings.simplefilter("ignore", FutureWarning)
            return optuna.samplers.TPESampler(seed=spec.seed, **kw)

    samplers = {
        "tpe": tpe,
        "random": lambda: optuna.samplers.RandomSampler(seed=spec.seed),
    }
    optuna.logging.set_verbosity(optuna.logging.WARNING)
    study = optuna.create_study(
        study_name=study_name, storage=url, direction="maximize", sampler=samplers[sampler](), load_if_exists=True
    )
    check_ensemble(study, ensemble_attrs(spec), ENSEMBLE_OPTIONS)
    record_ensemble(study, ensemble_attrs(spec))
    ex = make_executor(execution.executor, jobs=execution.jobs or os.cpu_count() or 1)
    ex.start()
    try:

        def objective(trial) -> float:
            values = {
                p.key: (
                    float(trial.suggest_categorical(p.key, list(range(len(p.choices) + 1))))
                    if p.switch
                    else trial.suggest_float(p.key, p.low, p.high, log=p.log)
                )
                for p in spec.parameters
            }
            ev = run_candidate(spec, values, out / "trials" / f"{trial.number:04d}", execution=Execution(ex))
            fr = claim_fractions(ev, "calibration")
            trial.set_user_attr("fractions", fr)
            score = objective_value(fr)
            if constrain:
                # the identification targets as a constraint the sampler sees (optuna's constraints_func):
                # <= 0 feasible; the number of targets missed otherwise
                ok, checks = identification_checks(spec, values)
                trial.set_user_attr("identification", checks)
                trial.set_user_attr("constraint", [float(targets_missed(checks))])
            if on_trial is not None:
                on_trial(trial.number, score, values)
            return score

        # ask and tell rather than study.optimize: a Ctrl-C then leaves the trial it cut off RUNNING, with no
        # traceback and no "trial failed" warning; the next session fails it and asks its parameters again
        state = optuna.trial.TrialState
        if start is not None and not study.trials:  # a new study: the given candidate first
            study.enqueue_trial(dict(start))
        for t in study.get_trials(deepcopy=False, states=(state.RUNNING,)):
            study.tell(t.number, state=state.FAIL)
            study.enqueue_trial(t.params)

        def complete_count() -> int:
            return len(study.get_trials(deepcopy=False, states=(state.COMPLETE,)))

        done = complete_count()
        while done < trials:
            interrupt.check()  # a Ctrl-C swallowed by a garbage-collector callback between trials
            trial = study.ask()
            try:
                value = objective(trial)
            except Exception:
                study.tell(trial, state=state.FAIL)
                raise
            study.tell(trial, value)
            done = complete_count()
        complete = sorted(
            (t for t in study.trials if t.state == optuna.trial.TrialState.COMPLETE), key=lambda t: -t.value
        )
        result = CalibrationResult(study_name, url, len(complete), None, None)
        # a value at its range's end is a fudge, not a fit: with edge_margin, only candidates off every end
        complete = [t for t in complete if off_the_ends(spec, t.params, edge_margin)] or complete
        feasible = [t for t in complete if t.user_attrs.get("constraint", [1.0])[0] <= 0]
        unchecked = [t for t in complete if "constraint" not in t.user_attrs]
        for t in feasible[:1] or unchecked[: max(1, identification_tries)] or complete[:1]:
            point = {k: float(v) for k, v in t.params.items()}  # the mechanism's choice as 0.0, 1.0, ...
            ok, checks = identification_checks(spec, point)
            if ok or result.best is None:
                result.best, result.score = point, float(t.value)
                result.calibration = dict(t.user_attrs.get("fractions", {}))
                result.identification, result.identification_pass = checks, ok
            if ok:
                break
        if result.best is not None and validate:
            ev = run_candidate(spec, result.best, out / "validation", execution=Execution(ex),
                               experiments=CALIBRATION_EXPERIMENTS + VALIDATION_EXPERIMENTS)  # fmt: skip
            result.validation = claim_fractions(ev, "validation")
    finally:
        ex.close()
    if result.best is not None:
        result.rack_path = out / "thesis-calibrated.yaml"
        atomic_write_text(
            result.rack_path, calibrated_rack_yaml(spec, result.best, result.score, study_name, result.identification)
        )
    result.report_path = out / "calibration.md"
    atomic_write_text(result.report_path, report_text(result, spec))
    atomic_write_json(out / "calibration.json", {
        "study": study_name, "storage": url, "trials": result.trials, "best": result.best, "score": result.score,
        "calibration": result.calibration, "validation": result.validation,
        "identification_pass": result.identification_pass, "identification": result.identification,
    })  # fmt: skip
    return result


def param_row(spec: CalibrationSpec, key: str, value: float) -> str:
    """One row of the fit's table; the mechanism choice by name."""
    p = next((q for q in spec.parameters if q.key == key), None)
    if p is not None and p.switch:
        i = int(round(value))
        return f"| {key} | {p.choices[i - 1] if i else 'none'} (its parameters below act only when it is on) |"
    return f"| {key} | {value:.4g} |"


def report_text(result: CalibrationResult, spec: CalibrationSpec) -> str:
    """The short Markdown report of a calibration: the fit, the claims (calibration, then validation apart)."""
    from ..chapter6.claims import CLAIMS

    text = {c.id: c.text for c in CLAIMS}
    lines = [
        "# Calibration to the thesis's calibration set",
        "",
        f"Study `{result.study_name}` ({result.storage}): {result.trials} complete trials; each candidate judged over "
        f"{spec.members} members (perturbation {spec.perturbation:g}, seed {spec.seed}); calibration file "
        f"`{spec.source}`.",
        "",
    ]
    if result.best is None:
        return "\n".join([*lines, "No complete trial.", ""])
    ident = {True: "meets every identification target", False: "misses an identification target", None: "unchecked"}
    lines += [
        f"Best candidate: mean fraction {result.score:.3f}; {ident[result.identification_pass]}.",
        "",
        "| parameter | value |",
        "| --- | --- |",
        *(param_row(spec, k, v) for k, v in result.best.items()),
        "",
        "## Calibration set (the objective)",
        "",
        "| claim | fraction of members |",
        "| --- | --- |",
        *(f"| {text.get(k, k)} | {'–' if v is None else f'{v:.2f}'} |" for k, v in result.calibration.items()),
        "",
        "## Validation set (held out, never in the objective)",
        "",
    ]
    if result.validation:
        lines += ["| claim | fraction of members |", "| --- | --- |"]
        lines += [f"| {text.get(k, k)} | {'–' if v is None else f'{v:.2f}'} |" for k, v in result.validation.items()]
    else:
        lines.append("Not evaluated (--no-validate).")
    lines += ["", "## Identification targets (quick `identify all`)", ""]
    lines += [f"- {c['quantity']}: FAIL" if c["identified"] is None else
              f"- {c['quantity']}: {c['identified']:.4g} (thesis {c['thesis']:.4g}): "
              f"{'pass' if c['pass'] else 'FAIL'}" for c in result.identification]  # fmt: skip
    return "\n".join(lines) + "\n"


def dump(result: CalibrationResult) -> str:
    """One JSON line of the result (for logs)."""
    return json.dumps({"best": result.best, "score": result.score, "identification_pass": result.identification_pass})
