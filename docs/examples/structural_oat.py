"""The one-at-a-time table behind "Why the targets of 4 and 5 agreeing findings are not met" (docs/calibration.md).

    python docs/examples/structural_oat.py            # every unidentified key at each end of its range
    python docs/examples/structural_oat.py --rack heavy-motors

Each unidentified parameter of experiments/uncertainty.yaml is set to the low and then the high end of its range,
the others staying at the rack's values, and the quantities the never-agreeing claims read are printed per row:

- ``lc ticks``: regular control's limit cycle, peak to peak in linear-encoder ticks (claim: >= 5);
- ``none/ls/lv settle``: the step's settling times without compensation, with λ_s and λ_v (sign/av) (the thesis:
  about 1, 3 and 7 s);
- ``lv push``: λ_v's push-back when torque control starts, in ticks (claim: >= 5);
- ``IAE lv/ls``: the ratio of their region IAEs (the thesis: > 1);
- ``wt same ls/none`` and ``lv/none``: the 140 N weight applied with sign(τ_m2(0)) = sign(F_D), the maximum error
  against no compensation's (the thesis: λ_s best, λ_v better than none, so both < 1).

Runs go through ``runner.simulate_run`` on 2 processes (about 200 runs).
"""

from __future__ import annotations

import argparse
import math
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

import yaml

from dualmotor_cli import run as runner
from dualmotor_cli.constants import LIN_ENCODER_MM_PER_TICK
from dualmotor_cli.experiments import SETTINGS

ROOT = Path(__file__).resolve().parents[2]
CASES = (
    ("limit-cycle", "none", ()),
    ("step", "none", ()),
    ("step", "ls_av", ()),
    ("step", "lv_av", ()),
    ("weight", "none", ("scenario.force_sign_relative_to_motor2=same",)),
    ("weight", "ls_av", ("strategy.thesis.initial_sign=same",)),
    ("weight", "lv_av", ("strategy.thesis.initial_sign=same",)),
)
#: Controller-side changes that move the cart's lag behind the trajectory at arrival, where λ_v and λ_s hand over.
MECHANISMS = (
    ("feed-forward: the thesis's eqs. 4.7/4.12", ("controller.feedforward=thesis",)),
    ("no dynamic feed-forward (b = 0)", ("controller.dynamic_b=[0,0,0]",)),
    ("no velocity feed-forward", ("controller.velocity_feedforward_enabled=false",)),
    ("λ_v band δ_vmax = 5 mm/s", ("strategy.thesis.delta_vmax_mm_s=5",)),
)
KEYS = ("lc_p_peak_to_peak_mm", "settling_time_s", "pushback_mm", "region_iae_mm_s", "applied_max_abs_error_mm")


def _metrics(job):
    exp, sets, rack = job
    try:
        _, m = runner.simulate_run(runner.resolve(exp, sets=list(sets), rack=rack))
    except Exception as exc:  # a diverged run is a row too
        return {"error": str(exc)[:80]}
    return {k: m.get(k) for k in KEYS}


def rows_of(rack: str | None) -> list[tuple[str, list[str]]]:
    """(label, sets) for the rack itself, then each unidentified key at its low and its high end."""
    unc = yaml.safe_load((ROOT / "experiments" / "uncertainty.yaml").read_text())["parameters"]
    rows: list[tuple[str, list[str]]] = [("rack as is", [])]
    for key, spec in unc.items():
        for end in ("low", "high"):
            v = spec[end]
            sets = [f"{key}={v}"]
            if key == "rack.motor1_mass_kg":  # both motors; the cart takes the rest of the 383 kg b3 fixes
                sets = [f"rack.motor1_mass_kg={v}", f"rack.motor2_mass_kg={v}", f"rack.cart_mass_kg={383.0 - 2 * v}"]
            rows.append((f"{key.removeprefix('rack.')} = {v:g}", sets))
    rows += [(label, list(sets)) for label, sets in MECHANISMS]
    return rows


def _fmt(x: float | None, digits: str = ".2f") -> str:
    return "-" if x is None or (isinstance(x, float) and math.isnan(x)) else format(x, digits)


def _ratio(a, b) -> float | None:
    return None if a is None or b is None or b == 0 else a / b


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--rack", default=None, help="rack profile (experiments/racks/NAME.yaml)")
    ap.add_argument("--jobs", type=int, default=2)
    args = ap.parse_args(argv)
    rows = rows_of(args.rack)
    todo = [(exp, (*SETTINGS[s].sets, *extra, *sets), args.rack) for _, sets in rows for exp, s, extra in CASES]
    with ProcessPoolExecutor(args.jobs) as ex:
        out = list(ex.map(_metrics, todo, chunksize=4))
    it = iter(out)
    head = "| row | lc ticks | none / ls / lv settle [s] | lv push [ticks] | IAE lv/ls | wt same ls/none | lv/none |"
    print(head)
    print("|" + " --- |" * 7)
    for label, _ in rows:
        lc, sn, sls, slv, wn, wls, wlv = (next(it) for _ in CASES)
        if any("error" in r for r in (lc, sn, sls, slv, wn, wls, wlv)):
            print(f"| {label} | diverged |  |  |  |  |  |")
            continue
        ticks = None if lc["lc_p_peak_to_peak_mm"] is None else lc["lc_p_peak_to_peak_mm"] / LIN_ENCODER_MM_PER_TICK
        push = None if slv["pushback_mm"] is None else slv["pushback_mm"] / LIN_ENCODER_MM_PER_TICK
        settle = " / ".join(_fmt(r["settling_time_s"]) for r in (sn, sls, slv))
        print(
            f"| {label} | {_fmt(ticks, '.1f')} | {settle} | {_fmt(push, '.1f')} "
            f"| {_fmt(_ratio(slv['region_iae_mm_s'], sls['region_iae_mm_s']))} "
            f"| {_fmt(_ratio(wls['applied_max_abs_error_mm'], wn['applied_max_abs_error_mm']))} "
            f"| {_fmt(_ratio(wlv['applied_max_abs_error_mm'], wn['applied_max_abs_error_mm']))} |"
        )


if __name__ == "__main__":
    main()
