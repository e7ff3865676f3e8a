"""Ray for the sweeps and the robustness suite (optional ``[sweep]`` extra): one clear error
when it is missing, and one way to start or join a Ray instance.

Embedded (``address=None``): a local Ray with ``workers`` CPUs is started and shut down again;
nothing needs to be running before. It listens on the loopback address only and sends no
usage statistics (both set through Ray's environment variables before Ray is first imported,
``setdefault``: a user's own setting wins). ``address``: an existing cluster (``ray start
--head`` on one node, ``ray start --address HEAD:PORT`` on the others); it is joined, not
shut down.

Threads: every task and trial holds one CPU of Ray's accounting, and every worker process is
started with one OpenMP / OpenBLAS / MKL thread (:data:`THREAD_ENV`, set before the worker
imports numpy or torch, where a later setting would come too late), so N workers on N cores
do not oversubscribe them; torch's own count is set to 1 by the training run (``--threads``).
"""

from __future__ import annotations

import importlib
import logging
import os
import sys
from collections.abc import Iterator
from contextlib import contextmanager
from types import ModuleType

SWEEP_INSTALL_HINT = ('install the sweep extra: pip install -e ".[rl,sweep]" (ray[tune]; on '
                      "a cluster, on every node)")
THREAD_ENV = {"OMP_NUM_THREADS": "1", "OPENBLAS_NUM_THREADS": "1", "MKL_NUM_THREADS": "1"}
"""Environment of every Ray worker process: one BLAS / OpenMP thread each."""
NO_USAGE_STATS = ("RAY_USAGE_STATS_ENABLED", "0")
"""No usage report leaves the machine (Ray sends one by default)."""
LOOPBACK_ONLY = ("RAY_ENABLE_WINDOWS_OR_OSX_CLUSTER", "0")
"""An embedded instance takes the loopback address as its node address (Ray reads this at
import; on Linux it would otherwise take the address of the network interface)."""


def require_ray(what: str, local: bool = True) -> ModuleType:
    """Import and return ``ray`` (with ``ray.tune``), or raise an ImportError that names
    ``what`` needed it and the ``[sweep]`` extra. ``local``: an embedded instance will be
    started (:data:`LOOPBACK_ONLY` is set first, if Ray is not imported yet)."""
    os.environ.setdefault(*NO_USAGE_STATS)
    if local and "ray" not in sys.modules:
        os.environ.setdefault(*LOOPBACK_ONLY)
    try:
        ray = importlib.import_module("ray")
        importlib.import_module("ray.tune")
    except ImportError as exc:
        raise ImportError(f"{what} needs ray[tune] ({exc}); {SWEEP_INSTALL_HINT}") from exc
    return ray


def check_workers(workers: int | None, address: str | None) -> None:
    """``workers``: an int >= 1, or None with an ``address`` (then the cluster's CPUs)."""
    if workers is None and address is None:
        raise ValueError("workers = None needs an address (a cluster's CPUs); give the number "
                         "of CPUs of the embedded Ray, an int >= 1")
    if workers is not None and (isinstance(workers, bool) or not isinstance(workers, int)
                                or workers < 1):
        raise ValueError(f"workers = {workers!r} must be an int >= 1")


@contextmanager
def ray_session(workers: int | None, address: str | None = None,
                what: str = "running on Ray") -> Iterator[ModuleType]:
    """Yield ``ray`` initialised: an embedded local instance with ``workers`` CPUs (shut
    down at the end), the cluster at ``address`` (left running), or the instance this
    process already initialised (left as it is)."""
    check_workers(workers, address)
    ray = require_ray(what, local=address is None)
    if ray.is_initialized():
        yield ray
        return
    runtime_env = {"env_vars": dict(THREAD_ENV)}
    if address is None:
        ray.init(num_cpus=workers, include_dashboard=False, log_to_driver=False,
                 logging_level=logging.WARNING, runtime_env=runtime_env)
    else:
        ray.init(address=address, log_to_driver=False, logging_level=logging.WARNING,
                 runtime_env=runtime_env)
    try:
        yield ray
    finally:
        ray.shutdown()
