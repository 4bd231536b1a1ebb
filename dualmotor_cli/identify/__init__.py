"""Identification experiments of the thesis (sections 2.3, 4.3, 4.4), on the simulated rack or a real rack's log.

One module per experiment, each with a pure analysis of a raw log (:mod:`dualmotor_cli.rawlog` format),
``identify_<experiment>(log) -> Identification``, and a function that produces such a log on the simulated rack,
``simulate_<experiment>_log(rack, controller, ...)``:

- ``backlash`` (:mod:`.backlash`): gap widths and angles, section 2.3, fig. 2.4, eq. 2.1;
- ``friction`` (:mod:`.friction`): the friction model of eq. 4.7, figs. 4.3-4.4;
- ``static-friction`` (:mod:`.static_friction`): single-motor breakaway torque, section 4.4;
- ``dynamic`` (:mod:`.dynamic`): b of eqs. 4.10-4.12, figs. 4.7-4.12;
- ``top-speed`` (:mod:`.top_speed`): the steady speed at full torque, section 2.2.

:mod:`.signal` holds the offline processing (Hampel, zero-phase low-pass, moving average, piece-wise fit) and
:mod:`.report` runs all five, checks them against the thesis and writes ``report.md``.
"""

from .common import Identification, IdentificationError, write_identification
from .report import EXPERIMENTS, analyse, run_all, simulate_log

__all__ = [
    "EXPERIMENTS",
    "Identification",
    "IdentificationError",
    "analyse",
    "run_all",
    "simulate_log",
    "write_identification",
]
