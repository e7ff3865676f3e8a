"""The harness's worker pool: baseline slots balanced into batches, the batches run in spawned
worker processes with one progress bar (used by :mod:`experiments.reproduce_paper`)."""

from __future__ import annotations

import multiprocessing
from collections.abc import Sequence
from concurrent.futures import ProcessPoolExecutor, wait
from typing import Any

from .batch import Slot
from .cases import BatchResult, run_slots

CALL_COST: dict[str, float] = {"passive": 0.05, "lqr": 0.35, "lqr_ff": 0.35}
"""Relative cost of a controller block's plant-rate ``compute`` calls over an episode (ADRC
family = 1, about 1.4 s for 10 s of 1 ms steps; LQR ≈ 50 µs a call against ≈ 140 µs), used
only to balance the worker processes."""
PROGRESS_POLL_S = 0.25
"""How often the main process drains the workers' progress reports [s]."""
TRUCK_COST = 0.015
"""Relative cost of one more truck in a vector env (≈ 20 ms per 10 s episode on this
machine, against ≈ 1.4 s for an ADRC block), for the same balancing."""


def partition(slots: Sequence[Slot], jobs: int) -> list[list[Slot]]:
    """Split the baseline slots into ``jobs`` batches of about equal cost, keeping every
    controller block whole (a block's cost is one call per plant step, whatever its size)."""
    blocks: dict[tuple[str, Any], list[Slot]] = {}
    for s in slots:
        blocks.setdefault(s.controller_group, []).append(s)
    def cost(group: tuple[str, Any], members: list[Slot]) -> float:
        return CALL_COST.get(group[0], 1.0) + TRUCK_COST * len(members)

    loads = [0.0] * jobs
    out: list[list[Slot]] = [[] for _ in range(jobs)]
    # Longest processing time first: each block to the currently lightest batch.
    for group, members in sorted(blocks.items(), key=lambda kv: -cost(*kv)):
        j = loads.index(min(loads))
        out[j] += members
        loads[j] += cost(group, members)
    return [b for b in out if b]


def run_batches(batches: Sequence[list[Slot]], env_id: str, jobs: int,
                progress: bool = True, agent_path: str | None = None) -> list[BatchResult]:
    """Run each batch (one vector env each) in ``jobs`` worker processes, with a progress bar
    in trucks (fed by the workers every few control steps).

    Workers are *spawned*, not forked: a fork after torch (the agent) has started its thread
    pool deadlocks the child's torch calls (seen here)."""
    from agents.progress import Progress  # no dependency (a core install has no tqdm)

    total = sum(len(b) for b in batches)
    out: list[BatchResult] = []
    bar = Progress(max(total, 1), "episodes", "episodes", enabled=progress)
    if jobs == 1 or len(batches) == 1:
        for b in batches:
            out.append(run_slots(b, env_id, progress=bar.update, agent_path=agent_path))
    else:
        ctx = multiprocessing.get_context("spawn")
        with ctx.Manager() as manager, \
                ProcessPoolExecutor(max_workers=jobs, mp_context=ctx) as pool:
            queue = manager.Queue()
            pending = {pool.submit(run_slots, b, env_id, None, queue, agent_path)
                       for b in batches}
            while pending:
                done, pending = wait(pending, timeout=PROGRESS_POLL_S)
                while not queue.empty():
                    bar.update(queue.get())
                out += [f.result() for f in done]
            while not queue.empty():
                bar.update(queue.get())
    bar.close()
    return out


__all__ = ["partition", "run_batches"]
