"""The robustness suite's batches as Ray tasks (``python -m experiments.robustness --ray``).

The same batches as :func:`experiments.robustness.run_suite` (one per condition for the
baselines, one per condition and agent), each one call of
:func:`experiments.robustness.run_condition` in a Ray task holding one CPU, with one BLAS /
OpenMP thread per worker (:mod:`agents._ray`). The numbers are those of the plain run, bit for
bit (``tests/test_robustness_ray.py``): a batch is the same computation in another process.
An embedded local Ray with ``workers`` CPUs by default, or the cluster at ``address`` (its
nodes need the project and the agents installed). Progress advances per finished batch.
"""

from __future__ import annotations

import time
from collections.abc import Sequence
from typing import Any

from .conditions import Condition
from .robustness import (
    ENV_ID,
    SUITE_CONTROLLERS,
    Run,
    batch_episodes,
    run_condition,
    suite_batches,
)


def run_suite_ray(conditions: Sequence[Condition], seeds: Sequence[int],
                  controllers: Sequence[str] = SUITE_CONTROLLERS, agents: Sequence[str] = (),
                  workers: int | None = 2, address: str | None = None, progress: bool = True,
                  env_id: str = ENV_ID) -> tuple[list[Run], dict[str, Any]]:
    """:func:`experiments.robustness.run_suite` on Ray: at most ``workers`` batches at once
    (None with an ``address``: as many as the cluster's CPUs take); runs in batch order."""
    from agents._ray import ray_session
    from agents.progress import Progress

    tasks = suite_batches(conditions, seeds, controllers, agents)
    bar = Progress(sum(batch_episodes(t) for t in tasks), "robustness", "episodes",
                   enabled=progress)
    t0 = time.perf_counter()
    results: dict[int, tuple[list[Run], float]] = {}
    with ray_session(workers, address, "the robustness suite on Ray") as ray:
        remote = ray.remote(num_cpus=1)(run_condition)
        cap = workers if workers is not None else len(tasks)
        pending: dict[Any, int] = {}
        queue = list(enumerate(tasks))
        while queue or pending:
            while queue and len(pending) < cap:  # a bounded number in flight
                i, (cond, s, ctrls, agent) = queue.pop(0)
                pending[remote.remote(cond, s, ctrls, agent, env_id)] = i
            done, _ = ray.wait(list(pending), num_returns=1)
            for ref in done:
                i = pending.pop(ref)
                results[i] = ray.get(ref)
                bar.update(batch_episodes(tasks[i]))
    bar.close()
    runs = [r for i in range(len(tasks)) for r in results[i][0]]
    facts = {"wall_time_s": time.perf_counter() - t0,
             "batch_times_s": [results[i][1] for i in range(len(tasks))],
             "jobs": workers, "executor": "ray", "ray_address": address or "local",
             "n_episodes": len(runs), "seeds": list(seeds), "agents": list(agents),
             "controllers": list(controllers)}
    return runs, facts
