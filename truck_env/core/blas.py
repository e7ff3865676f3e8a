"""Limit the BLAS thread count around the vector env's products (restored afterwards).

Why: on a 2-core machine that is also running other work, multi-threaded OpenBLAS made the
vector env's mid-sized products (N = 64 … 4096 rows, ~100 columns) 2–10× slower than one
thread in our measurements (experiments/bench_env.py). The env therefore limits the count
only while it steps, never globally and never at import time.

Mechanism: on Linux every OpenBLAS loaded (numpy's and scipy's wheels bring one each) is
found in ``/proc/self/maps`` and its ``*_set_num_threads`` entry point called via ctypes
(~1 µs); otherwise ``threadpoolctl`` if it is installed. Anywhere else (or with another BLAS)
the limiter does nothing; then set ``OPENBLAS_NUM_THREADS=1`` (or ``OMP_NUM_THREADS``) in the
environment before starting Python.

Results: a threaded product may sum in another order than a serial one (OpenBLAS splits the
work among threads, and its edge blocks use other kernels). Inside the limiter every product
of the vector env — its construction, resets and steps — runs on ``blas_threads`` threads
whatever ``OPENBLAS_NUM_THREADS`` says, so its results do not depend on the machine's thread
setting (``tests/test_blas_threads.py`` compares 1 and 2 threads bit for bit). The single
env's products are below OpenBLAS's threading thresholds except its per-chunk refill's,
which it runs inside a limiter of one thread (once per chunk; one per step would cost ~1 µs
of its ~15 µs): otherwise OpenBLAS's workers spin after each refill and the process takes
two cores (measured: 64k steps/s on 2.0 cores, 71k on 1.0 with the limiter; the same test
compares its observations bit for bit too).
"""

from __future__ import annotations

import ctypes
import re
from collections.abc import Callable
from functools import lru_cache
from types import TracebackType
from typing import Any

_SET = ("scipy_openblas_set_num_threads64_", "scipy_openblas_set_num_threads",
        "openblas_set_num_threads64_", "openblas_set_num_threads")
_GET = ("scipy_openblas_get_num_threads64_", "scipy_openblas_get_num_threads",
        "openblas_get_num_threads64_", "openblas_get_num_threads")
"""Entry points of numpy's OpenBLAS (64-bit ints), scipy's (32-bit) and system builds."""


@lru_cache(maxsize=1)
def _openblas() -> tuple[tuple[Callable[[int], Any], Callable[[], int]], ...]:
    """(set, get) of every loaded OpenBLAS — numpy's and scipy's wheels each bring their own,
    and a product in either must run on the same number of threads for results that do not
    depend on the machine's setting — or () (not Linux, not OpenBLAS, not loaded)."""
    import numpy  # noqa: F401  (make sure numpy's BLAS is loaded)
    import scipy.linalg  # noqa: F401  (and scipy's: the env's maps are built with it)

    try:
        with open("/proc/self/maps") as f:
            paths = sorted(set(re.findall(r"(/\S*openblas\S*\.so\S*)", f.read())))
    except OSError:
        return ()
    found = []
    for path in paths:
        try:
            lib = ctypes.CDLL(path)
        except OSError:
            continue
        setter = next((getattr(lib, s) for s in _SET if hasattr(lib, s)), None)
        getter = next((getattr(lib, g) for g in _GET if hasattr(lib, g)), None)
        if setter is not None and getter is not None:
            setter.argtypes, setter.restype = [ctypes.c_int], None
            getter.argtypes, getter.restype = [], ctypes.c_int
            found.append((setter, getter))
    return tuple(found)


class BlasThreads:
    """Context manager: at most ``n_threads`` BLAS threads inside, the previous count after.

    ``n_threads=None`` does nothing. Re-entrant use is fine (inner blocks see the limit).
    """

    def __init__(self, n_threads: int | None) -> None:
        if n_threads is not None and (isinstance(n_threads, bool)
                                      or not isinstance(n_threads, int) or n_threads < 1):
            raise ValueError(f"blas_threads = {n_threads!r} must be an int >= 1 or None")
        self.n_threads = n_threads
        self._saved: list[list[int] | None] = []
        self._pool: Any = None

    @property
    def active(self) -> bool:
        """Whether this process's BLAS can be limited (else the context does nothing)."""
        return self.n_threads is not None and (_threadpoolctl() is not None
                                               or bool(_openblas()))

    def __enter__(self) -> BlasThreads:
        if self.n_threads is None:
            return self
        libs = _openblas()
        if libs:
            before = [get() for _, get in libs]
            self._saved.append(before)
            for (set_, _), b in zip(libs, before, strict=True):
                if b != self.n_threads:
                    set_(self.n_threads)
            return self
        tpc = _threadpoolctl()
        if tpc is not None:
            self._saved.append(None)
            self._pool = tpc.threadpool_limits(self.n_threads, user_api="blas")
        return self

    def __exit__(self, exc_type: type[BaseException] | None, exc: BaseException | None,
                 tb: TracebackType | None) -> None:
        if not self._saved:
            return
        before = self._saved.pop()
        if before is None:
            if self._pool is not None:
                self._pool.restore_original_limits()
                self._pool = None
            return
        for (set_, _), b in zip(_openblas(), before, strict=True):
            if b != self.n_threads:
                set_(b)

    def __getstate__(self) -> dict[str, Any]:
        return {"n_threads": self.n_threads, "_saved": [], "_pool": None}


@lru_cache(maxsize=1)
def _threadpoolctl() -> Any:
    try:
        import threadpoolctl
    except ImportError:
        return None
    return threadpoolctl
