"""Trucks in parts over threads: :func:`run_split` and the helper threads it keeps.

The compiled kernels (numba, ``nogil``) take a range of trucks ``i0 … i1−1``; from
:data:`PARALLEL_FROM` trucks on :func:`run_split` runs contiguous parts of them side by side,
one in the calling thread and the others in helper threads. Python threads rather than a
numba ``prange``: its compile doubled the first step's (11 s more at N = 1024) and its
``workqueue`` layer is not safe to call from several threads (docs/kernel.md).

The helper threads are started on a process's first split and then wait for parts: starting
and joining a thread costs ~0.1 ms here, handing a part to a waiting one ~15 µs, and a vector
env at N = 4096 splits three times per control step. They are daemon threads (nothing to shut
down at exit), kept per process (a forked child forgets its parent's: ``os.register_at_fork``)
and hold no references between parts: the results do not depend on them.
"""

from __future__ import annotations

import os
import queue
import threading
from collections.abc import Callable
from typing import Any

import numba

PARALLEL_FROM = 512
"""Trucks from which the loops run in parts over threads (a control step of 512 trucks with
MADRC takes ~1–2 ms, a split's hand-over ~15 µs per helper)."""
PARALLEL_FROM_PER_TRUCK = 128
"""The same for the loops of trucks with a plant map each (domain randomisation: ~4 µs per
truck and control step with MADRC). Measured, MADRC, 2 threads against one: 96 trucks +35 %,
128 +27 %, 256 +39 %, 64 −8 %; with a shared map 256 and 384 trucks lost 13–19 %."""


class _Helpers:
    """Helper threads of one process, each with its own inbox of parts."""

    _lock = threading.Lock()
    _current: _Helpers | None = None

    def __init__(self) -> None:
        self._inboxes: list[queue.SimpleQueue[Any]] = []

    @classmethod
    def get(cls) -> _Helpers:
        """This process's helpers (made on first use)."""
        with cls._lock:
            if cls._current is None:
                cls._current = cls()
            return cls._current

    @classmethod
    def forget(cls) -> None:
        """In a forked child: its parent's helper threads do not exist there."""
        cls._lock = threading.Lock()
        cls._current = None

    def inboxes(self, k: int) -> list[queue.SimpleQueue[Any]]:
        """The first k inboxes, starting helper threads as needed."""
        with self._lock:
            while len(self._inboxes) < k:
                inbox: queue.SimpleQueue[Any] = queue.SimpleQueue()
                threading.Thread(target=_serve, args=(inbox,), daemon=True,
                                 name=f"truck_env-part-{len(self._inboxes) + 1}").start()
                self._inboxes.append(inbox)
            return self._inboxes[:k]


os.register_at_fork(after_in_child=_Helpers.forget)


def _serve(inbox: queue.SimpleQueue[Any]) -> None:
    """A helper thread: run each part from ``inbox`` and report to the part's own queue
    (None, or the exception it raised); callers in several threads simply queue up. The
    part's references are dropped before it reports, so that a helper keeps nothing of a
    split alive."""
    while True:
        kernel, i0, i1, args, done = inbox.get()
        result: BaseException | None = None
        try:
            kernel(i0, i1, *args)
        except BaseException as exc:  # re-raised in the caller's thread
            result = exc
        del kernel, args
        done.put(result)
        del done, result


def run_split(kernel: Callable[..., None], n: int, *args: object, block: int = 1,
              parallel_from: int = PARALLEL_FROM) -> None:
    """``kernel(i0, i1, *args)`` for trucks 0 … n−1: in this thread below ``parallel_from``
    trucks, else in contiguous parts of whole ``block``s of trucks (the loops' block width,
    so that the threads run the very blocks one thread would: the same bits) over
    ``numba.get_num_threads()`` threads (``NUMBA_NUM_THREADS`` sets it), the kernel compiled
    with ``nogil``. The parts write disjoint rows; a part's exception is raised here, after
    every part has ended."""
    k = numba.get_num_threads() if n >= parallel_from else 1
    if k <= 1:
        kernel(0, n, *args)
        return
    per_part = (n + k - 1) // k
    size = (per_part + block - 1) // block * block  # whole blocks
    parts = [(i, min(n, i + size)) for i in range(0, n, size)]
    done: queue.SimpleQueue[BaseException | None] = queue.SimpleQueue()
    for inbox, (i0, i1) in zip(_Helpers.get().inboxes(len(parts) - 1), parts[1:],
                               strict=True):
        inbox.put((kernel, i0, i1, args, done))
    errors: list[BaseException] = []
    try:
        kernel(*parts[0], *args)
    except BaseException as exc:
        errors.append(exc)
    stop: BaseException | None = None
    for _ in parts[1:]:  # wait for every part: none may still write when this returns
        while True:
            try:
                result = done.get()
                break
            except BaseException as exc:  # e.g. KeyboardInterrupt: raised once all ended
                stop = stop or exc
        if result is not None:
            errors.append(result)
    if stop is not None:
        raise stop
    if errors:
        raise errors[0]
