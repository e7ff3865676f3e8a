"""Many rollouts in one native vector env: every (case, controller, variant, seed) is a truck.

Speed is why: a baseline's ``compute`` costs about the same for 1 or 100 trucks (Python call
overhead, ~0.1–0.2 ms per plant step), and the vector env's step likewise. So the harness puts
all its trucks into one ``gymnasium.make_vec(..., vectorization_mode="vector_entry_point")``
env and drives them with a :class:`StackedController` (Contract 2): one sub-controller per
(baseline, gains), each on a contiguous block of trucks, all at the plant rate. Different
scenarios (and scenario kwargs) in one env come from masked resets
(``reset(options={"scenario": ..., "reset_mask": ...})``), which reseed and redraw exactly as a
single env reset with the same seed and options would. The env documents its vector/single
parity to floating-point rounding of the batched matrix product (~1e-12 relative).

The policy (``ZeroResidualPolicy`` for the baselines, or an agent) is queried on the batch of
observations through the same ``predict`` (Contract 3); each truck's record stops at its first
``terminated`` or ``truncated`` step (later steps belong to the vector env's autoreset).
"""

from __future__ import annotations

import sys
from collections.abc import Callable, Iterator, Mapping, Sequence
from contextlib import contextmanager
from dataclasses import dataclass
from typing import Any

import numpy as np

from .rollout import RECORDED_KEYS, Policy, Trajectory

Pairs = tuple[tuple[str, Any], ...]


@dataclass(frozen=True)
class Slot:
    """One truck of a batch: what it is (``key`` = group, case, controller, variant), its seed,
    its scenario (name and factory kwargs) and its controller gains."""

    key: tuple[str, str, str, str]
    seed: int
    scenario: str
    scenario_kwargs: Pairs = ()
    controller_kwargs: Pairs = ()
    keep: bool = False

    @property
    def controller(self) -> str:
        return self.key[2]

    @property
    def reset_group(self) -> tuple[str, Pairs]:
        return (self.scenario, self.scenario_kwargs)

    @property
    def controller_group(self) -> tuple[str, Pairs]:
        return (self.controller, self.controller_kwargs)


class StackedController:
    """Contract 2 controller made of sub-controllers, each driving a contiguous block of trucks.

    ``parts``: (controller built for the block's size, slice of truck indices). The blocks must
    tile ``range(n_envs)`` exactly."""

    name = "stacked"

    def __init__(self, parts: Sequence[tuple[Any, slice]], n_envs: int) -> None:
        covered = np.zeros(n_envs, dtype=int)
        for ctrl, sl in parts:
            covered[sl] += 1
            if getattr(ctrl, "n_envs", sl.stop - sl.start) != sl.stop - sl.start:
                raise ValueError(f"StackedController: {getattr(ctrl, 'name', ctrl)} built for "
                                 f"{ctrl.n_envs} trucks drives block {sl} of "
                                 f"{sl.stop - sl.start}")
        if not np.all(covered == 1):
            raise ValueError("StackedController: the blocks must cover every truck exactly once")
        self.parts = list(parts)
        self.n_envs = int(n_envs)
        # the road preview (Contract 2): the union of the parts' distances, each part given
        # its own columns of it
        wanted = [tuple(getattr(c, "preview_distances_m", ()) or ()) for c, _ in self.parts]
        union = sorted({d for w in wanted for d in w})
        self.preview_distances_m = tuple(union)
        p = len(union)
        self._preview_cols = [None if not w else np.r_[0, [1 + union.index(d) for d in w],
                                                       [1 + p + union.index(d) for d in w]]
                              for w in wanted]

    def reset(self, mask: np.ndarray | None = None) -> None:
        for ctrl, sl in self.parts:
            ctrl.reset(None if mask is None else np.asarray(mask)[sl])

    def compute(self, meas: np.ndarray, preview: np.ndarray | None = None) -> np.ndarray:
        out = np.empty((self.n_envs, 6))
        for (ctrl, sl), cols in zip(self.parts, self._preview_cols, strict=True):
            if cols is None:
                out[sl] = ctrl.compute(meas[sl])
            else:
                if preview is None:
                    raise ValueError(f"StackedController: {getattr(ctrl, 'name', ctrl)} needs "
                                     "the road preview the env passes (Contract 2)")
                out[sl] = ctrl.compute(meas[sl], preview[sl][:, cols])
        return out


def order_slots(slots: Sequence[Slot]) -> list[Slot]:
    """Slots sorted so that every controller group is one contiguous block (stable order)."""
    groups: dict[tuple[str, Pairs], list[Slot]] = {}
    for s in slots:
        groups.setdefault(s.controller_group, []).append(s)
    return [s for g in groups.values() for s in g]


def stacked_controller(slots: Sequence[Slot], params: Any, plant_dt_s: float) -> StackedController:
    """One baselines controller per contiguous controller group of (ordered) ``slots``."""
    import baselines

    parts: list[tuple[Any, slice]] = []
    start = 0
    while start < len(slots):
        group = slots[start].controller_group
        stop = start
        while stop < len(slots) and slots[stop].controller_group == group:
            stop += 1
        ctrl = baselines.make_controller(group[0], params, plant_dt_s, stop - start,
                                         **dict(group[1]))
        parts.append((ctrl, slice(start, stop)))
        start = stop
    return StackedController(parts, len(slots))


def reset_all(venv: Any, slots: Sequence[Slot]) -> np.ndarray:
    """Reset every truck with its seed and its scenario; returns the observations."""
    seeds = [int(s.seed) for s in slots]
    groups: dict[tuple[str, Pairs], np.ndarray] = {}
    for i, s in enumerate(slots):
        groups.setdefault(s.reset_group, np.zeros(len(slots), dtype=bool))[i] = True
    obs = None
    for n, ((scenario, kwargs), mask) in enumerate(groups.items()):
        options: dict[str, Any] = {"scenario": scenario, "scenario_kwargs": dict(kwargs)}
        if n > 0:  # the first reset must reset every truck (env rule); later ones are masked
            options["reset_mask"] = mask
        obs, _ = venv.reset(seed=seeds, options=options)
    assert obs is not None
    return obs


PROGRESS_EVERY = 50
"""Control steps between two progress reports of :func:`rollout_batch`."""


def rollout_batch(venv: Any, policy: Policy, slots: Sequence[Slot],
                  on_progress: Callable[[float], None] | None = None) -> list[Trajectory]:
    """Run every truck of ``venv`` (one per slot) to its first end; one Trajectory each.

    ``on_progress(trucks)`` is called every :data:`PROGRESS_EVERY` steps with the number of
    trucks' worth of episode done since the last call (fractional; they sum to ``len(slots)``).
    """
    n = len(slots)
    if getattr(venv, "num_envs", None) != n:
        raise ValueError(f"rollout_batch: env has {getattr(venv, 'num_envs', None)} trucks, "
                         f"{n} slots given")
    obs = reset_all(venv, slots)
    sim_steps = getattr(getattr(venv, "sim", None), "n_steps", None)
    horizon = int(np.max(sim_steps)) if sim_steps is not None else None
    reported = 0.0
    bufs: dict[str, list[np.ndarray]] = {k: [] for k in (*RECORDED_KEYS, "reward")}
    end = np.full(n, -1)
    reason = [""] * n
    term_flag = np.zeros(n, dtype=bool)
    state, start, k = None, np.ones(n, dtype=bool), 0
    while np.any(end < 0):
        action, state = policy.predict(obs, state=state, episode_start=start,
                                       deterministic=True)
        start = np.zeros(n, dtype=bool)
        obs, reward, terminated, truncated, info = venv.step(action)
        for key in RECORDED_KEYS:
            bufs[key].append(np.array(info[key], dtype=float))
        bufs["reward"].append(np.asarray(reward, dtype=float))
        done = (np.asarray(terminated) | np.asarray(truncated)) & (end < 0)
        for i in np.flatnonzero(done):
            end[i] = k
            term_flag[i] = bool(terminated[i])
            if terminated[i]:
                reason[i] = str(info["termination"][i])
        k += 1
        if on_progress is not None and horizon and k % PROGRESS_EVERY == 0:
            done_now = n * min(1.0, k / horizon)
            on_progress(done_now - reported)
            reported = done_now
    if on_progress is not None:
        on_progress(n - reported)
    stacked = {key: np.stack(v) for key, v in bufs.items()}  # (T, n, ...)
    out = []
    for i, s in enumerate(slots):
        t = end[i] + 1
        arrays = {key: v[:t, i] for key, v in stacked.items()}
        out.append(Trajectory(**{key: arrays[key] for key in RECORDED_KEYS},
                              reward=arrays["reward"], terminated=bool(term_flag[i]),
                              truncated=not term_flag[i], reason=reason[i],
                              policy=s.controller, scenario=s.key[1], seed=s.seed,
                              meta={"group": s.key[0], "variant": s.key[3]}))
    return out


@contextmanager
def single_threaded_blas() -> Iterator[None]:
    """Run the block with one BLAS thread (and one torch thread if torch is loaded), then
    restore the previous counts.

    Why: the batch's matrix products are small ((N ≈ 100–200) × 46 @ 46 × 104, an agent's
    N × 50 @ 50 × 256); above ~128 rows OpenBLAS splits them over threads (torch always
    does), and with two worker processes on two cores, or any other load, the threads
    contend: each product took ~6–8 ms instead of ~0.2 ms here. No-op for a library whose
    thread API is not found."""
    from truck_env.core.blas import BlasThreads

    torch = sys.modules.get("torch")
    old_torch = int(torch.get_num_threads()) if torch is not None else None
    if torch is not None:
        torch.set_num_threads(1)
    try:
        # every loaded OpenBLAS (numpy's and scipy's: LQR's Riccati solution runs in
        # scipy's, and rounds differently on 2 threads), as inside the vector env
        with BlasThreads(1):
            yield
    finally:
        if torch is not None:
            torch.set_num_threads(old_torch)


def make_batch_env(env_id: str, slots: Sequence[Slot], env_kwargs: Mapping[str, Any],
                   base_controller: Any) -> Any:
    """The native vector env with one truck per slot."""
    import gymnasium as gym

    import truck_env  # noqa: F401  (registers the env id)

    kwargs = {k: v for k, v in env_kwargs.items() if k not in ("scenario", "scenario_kwargs")}
    kwargs["base_controller"] = base_controller
    return gym.make_vec(env_id, num_envs=len(slots), vectorization_mode="vector_entry_point",
                        scenario=slots[0].scenario, **kwargs)
