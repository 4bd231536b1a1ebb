"""The numba compilation flags of the simulation core and of every function it calls.

``FASTMATH``: the core (:func:`dualmotor_cli.sim.simulate_core`) and every rack and controller function it calls
are compiled with fastmath, without nnan/ninf so that the divergence checks still see NaN and inf.  Each is its
own numba function (``@njit(cache=True, fastmath=FASTMATH)``), typed and cached on its own; none is inlined by
numba (``inline="always"``).  numba's own inlining typed one giant function: 62-83 s of the first compile went to
its inlining and type inference, against 6 s in LLVM.  LLVM inlines them instead, below.

``INLINE_THRESHOLD``: LLVM's default inlining threshold leaves the rack's functions as calls, which pass the
82-field rack tuple on every substep (the core ran at a fifth of its speed); with this threshold LLVM inlines the
whole substep into the core's loop, as numba's inlining did, at a first compile of 13-14 s (2026-12-22).  It is an LLVM
option of the process, set once, when this module is first imported (a second setting would abort LLVM).

``FAST_CACHE_LOAD``: a cached function is loaded without numba's registries (:func:`_load_cached_without_refresh`).
"""

from llvmlite import binding as _llvm

FASTMATH = {"nsz", "arcp", "contract", "afn", "reassoc"}

INLINE_THRESHOLD = 100_000

if not getattr(_llvm, "_dualmotor_inline_threshold", None):
    _llvm.set_option("dualmotor", f"-inline-threshold={INLINE_THRESHOLD}")
    _llvm._dualmotor_inline_threshold = INLINE_THRESHOLD


def _load_cached_without_refresh() -> bool:
    """Let numba load a cached function without first loading every typing and lowering registry it has.

    numba's ``Cache.load_overload`` refreshes the target context before each load: it imports some 30 modules of
    implementations (``numba.np.arraymath`` among them, which imports ``scipy.linalg`` to find a BLAS) that only a
    compilation uses -- 0.2-0.3 s of CPU in every cached ``dualmotor run``.  Loading machine code from the cache
    needs only numba's runtime (NRT), initialised here; a cache miss compiles, and numba's compiler refreshes the
    context itself (``CompilerBase.__init__``).  Patched once, only where numba's cache has the methods used.
    """
    from numba.core import caching
    from numba.core.runtime import rtsys

    cache = caching.Cache
    if getattr(cache, "_dualmotor_fast_load", False):
        return True
    if not (hasattr(cache, "_load_overload") and hasattr(cache, "_guard_against_spurious_io_errors")):
        return False

    def load_overload(self, sig, target_context):
        rtsys.initialize(target_context)
        with self._guard_against_spurious_io_errors():
            return self._load_overload(sig, target_context)
        return None  # the guard swallowed an I/O error: compile instead (as numba's own method does)

    cache.load_overload = load_overload
    cache._dualmotor_fast_load = True
    return True


FAST_CACHE_LOAD = _load_cached_without_refresh()
