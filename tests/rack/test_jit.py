"""The core's compilation flags (util/jit.py): one set of fastmath flags, no numba-level inlining.

The core's rounding depends on every function it calls carrying the same fastmath flags (LLVM inlines them
into the core's loop); a function left without them, or inlined by numba (``inline="always"``, which made the
first compile three times as long), is caught here, also when it comes in with a merge.
"""

import ast
from pathlib import Path

import pytest

import dualmotor_cli

PACKAGE = Path(dualmotor_cli.__file__).parent
CORE_MODULES = sorted([*PACKAGE.glob("rack/*.py"), *PACKAGE.glob("control/*.py"), PACKAGE / "sim.py"])


def _njit_decorators(path):
    tree = ast.parse(path.read_text(encoding="utf-8"))
    for node in ast.walk(tree):
        if isinstance(node, ast.FunctionDef):
            for dec in node.decorator_list:
                if isinstance(dec, ast.Call) and getattr(dec.func, "id", None) == "njit":
                    yield node.name, {kw.arg: kw.value for kw in dec.keywords}


@pytest.mark.parametrize("path", CORE_MODULES, ids=lambda p: f"{p.parent.name}/{p.name}")
def test_every_compiled_function_of_the_core_has_the_core_flags_and_is_not_inlined_by_numba(path):
    found = list(_njit_decorators(path))
    for name, kw in found:
        assert "inline" not in kw, f"{path.name}:{name}: inline= (numba's inlining multiplies the first compile)"
        assert isinstance(kw.get("fastmath"), ast.Name) and kw["fastmath"].id in ("FASTMATH", "_FASTMATH"), (
            f"{path.name}:{name}: needs fastmath=FASTMATH (util/jit.py), or LLVM inlines it with other rounding"
        )
        assert isinstance(kw.get("cache"), ast.Constant) and kw["cache"].value is True, f"{path.name}:{name}: cache"


def test_the_modules_checked_hold_the_core():
    names = {n for p in CORE_MODULES for n, _ in _njit_decorators(p)}
    core = {"simulate_core", "rack_substep", "lugre_alpha", "observe", "read_sensors", "integral_update_permille"}
    assert core <= names


def test_llvm_inlines_the_rack_into_the_core():
    from llvmlite import binding

    from dualmotor_cli.util import jit as _jit

    assert binding._dualmotor_inline_threshold == _jit.INLINE_THRESHOLD >= 10_000


@pytest.mark.slow  # a subprocess: the full suite runs it
def test_a_cached_core_loads_without_numbas_registries_and_runs_the_same():
    """The cached core loads without numba's lowering registries (so without scipy.linalg), and runs bit for bit as
    when numba's own loader (which refreshes them) loads it."""
    import subprocess
    import sys

    code = (
        "import sys\n"
        "if sys.argv[1] == 'numba':  # numba's own loader: the patch of util/jit.py sees itself done and skips\n"
        "    from numba.core import caching; caching.Cache._dualmotor_fast_load = True\n"
        "from dualmotor_cli import run\n"
        "ts, _ = run.simulate_run(run.resolve('step', sets=['simulation.duration_s=0.2']))\n"
        "print(sum(m in sys.modules for m in ('numba.np.arraymath', 'scipy.linalg')))\n"
        "sys.stdout.write(ts.to_numpy().tobytes().hex())\n"
    )
    out = [
        subprocess.run([sys.executable, "-c", code, how], capture_output=True, text=True, check=True).stdout
        for how in ("fast", "fast", "numba")
    ]
    loaded, record = out[1].split("\n", 1)
    assert loaded == "0", "the second process (a warm cache) loaded numba's registries"
    numba_loaded, numba_record = out[2].split("\n", 1)
    assert numba_loaded == "2"
    assert record == numba_record


@pytest.mark.slow  # subprocesses: the full suite runs it
def test_a_warm_cache_compiles_nothing_more(tmp_path):
    """Once a run has filled the cache, the next process compiles and saves nothing: each function is cached under
    the signature it is loaded with (the default rack's substeps, called by the core and handed to it as a
    pointer, once compiled twice under two keys, and every first cached run paid 0.6 s for it)."""
    import os
    import subprocess
    import sys

    code = (
        "from dualmotor_cli import run\n"
        "run.simulate_run(run.resolve('step', sets=['simulation.duration_s=0.2']))\n"
        "run.simulate_run(run.resolve('step', sets=['simulation.duration_s=0.2', 'strategy.name=contact-keeping']))\n"
    )
    env = {**os.environ, "NUMBA_DEBUG_CACHE": "1", "NUMBA_CACHE_DIR": str(tmp_path)}  # the first run compiles
    runs = [subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True, env=env)
            for _ in range(2)]  # fmt: skip
    saved = [line for line in runs[1].stdout.splitlines() if "saved" in line]
    assert saved == [], saved
