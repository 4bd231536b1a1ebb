"""Where the first compile goes: ``python -m dualmotor_cli.studies.compile_profile [STRATEGY ...]``.

In a fresh process on an empty numba cache (``NUMBA_CACHE_DIR`` a temporary directory) it compiles the core
(the import of :mod:`dualmotor_cli.sim` and the default rack's substeps), each other rack mechanism's substeps, and
then each strategy named (default ``none``) on a 0.1 s step, with
a listener on numba's event API (``numba:compile`` per function, ``numba:llvm_lock`` for LLVM), and prints the
core's wall and CPU seconds, each strategy's CPU seconds, and the functions by their own CPU time (their callees'
compiles subtracted) with the part of it spent in LLVM.  docs/sweeps.md ("Where the user waits") has its figures.
"""

from __future__ import annotations

import os
import subprocess
import sys
import tempfile

_CHILD = """
import collections, sys, time
from numba.core import event as ev
clock = time.process_time

class Listener(ev.Listener):
    def __init__(self):
        self.stack, self.own, self.llvm, self.t_llvm = [], collections.Counter(), collections.Counter(), 0.0
    def on_start(self, e):
        now = clock()
        if e.kind == "numba:compile":
            if self.stack:
                self.own[self.stack[-1][0]] += now - self.stack[-1][1]
            self.stack.append([e.data["dispatcher"].py_func.__qualname__, now])
        elif e.kind == "numba:llvm_lock":
            self.t_llvm = now
    def on_end(self, e):
        now = clock()
        if e.kind == "numba:compile":
            name, t = self.stack.pop()
            self.own[name] += now - t
            if self.stack:
                self.stack[-1][1] = now
        elif e.kind == "numba:llvm_lock" and self.stack:
            self.llvm[self.stack[-1][0]] += now - self.t_llvm

rec = Listener()
for kind in ("numba:compile", "numba:llvm_lock"):
    ev.register(kind, rec)
w0, c0 = time.perf_counter(), clock()
from dualmotor_cli import sim
from dualmotor_cli.rack import dynamics
print(f"core: {time.perf_counter() - w0:.1f} s wall, {clock() - c0:.1f} s CPU, {sum(rec.llvm.values()):.1f} s in LLVM")
for label, fn in zip(dynamics.VARIANT_NAMES[1:], dynamics.ADVANCE[1:]):
    c0 = clock()
    fn.compile(sim.ADVANCE_SIG)
    print(f"mechanism {label} (its substeps, at its first use): {clock() - c0:.2f} s CPU")
from dualmotor_cli import run as runner
for name in sys.argv[1:]:
    c0 = clock()
    cfg = runner.resolve("step", sets=[f"strategy.name={name}", "simulation.duration_s=0.1"])
    sim.run_prepared(runner.prepare_run(cfg))
    print(f"strategy {name}: {clock() - c0:.2f} s CPU")
print("functions by own CPU time (s, of which LLVM):")
for name, t in rec.own.most_common(30):
    print(f"  {t:6.2f} ({rec.llvm[name]:5.2f})  {name}")
"""


def main(argv: list[str] | None = None) -> int:
    strategies = (argv if argv is not None else sys.argv[1:]) or ["none"]
    with tempfile.TemporaryDirectory(prefix="dualmotor-compile-") as tmp:
        env = {**os.environ, "NUMBA_CACHE_DIR": tmp}
        return subprocess.run([sys.executable, "-c", _CHILD, *strategies], env=env).returncode


if __name__ == "__main__":
    raise SystemExit(main())
