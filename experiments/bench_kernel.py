"""Issue 15's kernel decision, measured: the numpy core against a compiled control step.

Run: ``python -m experiments.bench_kernel [--repeats 5] [--n-envs 4096]`` (needs numba:
``pip install -e '.[jit]'``).

For no base controller and for MADRC at the plant rate, on the default ``paper_random``
configuration, at N = 1 (the single env, ``gymnasium.make``) and N = ``--n-envs`` (the
native vector env), it

1. steps the env a few control steps and hands the state of every truck (plant, MADRC
   observer, last applied force) and the chunk's precomputed inputs (road at every plant
   step, jet) to the numba prototype :mod:`experiments.kernel_proto`;
2. checks that one compiled control step gives the env's own next output row and reward
   terms (largest difference relative to each column's scale; must be < 1e-9);
3. times, as medians over repeats: the core's step as the env calls it (``TruckSim.step``,
   or ``sim_one.step_one`` in the single env; over whole chunks, refills included), the
   env's step (core + Gymnasium layer: action checks, observation, info), the compiled step,
   and the refill per step; and prints the compiled core (kernel + refill) and the env rate
   it projects (the Gymnasium layer's measured time added).

The first call compiles the kernels; that time is printed separately.
"""

from __future__ import annotations

import argparse
import math
import statistics
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from truck_env.core.sim_one import step_one

TOLERANCE = 1e-9
"""Largest accepted difference kernel − env, relative to each output column's scale."""


def _parse() -> argparse.Namespace:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--repeats", type=int, default=5, help="repeats per timing (median)")
    p.add_argument("--n-envs", type=int, default=4096, help="the large batch")
    return p.parse_args()


@dataclass
class Case:
    """One env (single or vector), its step functions, and the kernel's arguments taken
    from its present state."""

    env: Any
    sim: Any
    with_base: bool
    args: tuple = ()
    zero: np.ndarray = field(init=False)
    zero64: np.ndarray = field(init=False)

    def env_step(self) -> None:
        out = self.env.step(self.zero)
        if self.single and (out[2] or out[3]):
            self.env.reset(seed=0)

    def core_step(self) -> None:
        # the single env: the env's resets too, on the same road (seed 0) as env_step, since
        # the share of MADRC's plant-rate steps differs from road to road
        if self.single:
            step_one(self.sim, self.zero64[0], 0)
            if self.sim.one.code or self.sim.k[0] >= self.sim.n_steps[0]:
                self.env.reset(seed=0)
        else:
            self.sim.step(self.zero64, clipped=False)

    @property
    def single(self) -> bool:
        return self.sim.one is not None

    def __post_init__(self) -> None:
        self.zero = np.zeros(self.env.action_space.shape, dtype=np.float32)
        self.zero64 = np.zeros((self.sim.n, 6))


def make_case(n_envs: int, base: str | None, warm_steps: int = 3) -> Case:
    """The env (default config, ``paper_random``; the single env at N = 1) after
    ``warm_steps`` zero-action steps, with the kernel's arguments for its next step."""
    import gymnasium as gym

    kw = {} if base is None else {"base_controller": base}
    if n_envs == 1:
        env = gym.make("FireTruckAttitude-v0", **kw).unwrapped
    else:
        env = gym.make_vec("FireTruckAttitude-v0", num_envs=n_envs,
                           vectorization_mode="vector_entry_point", **kw)
    env.reset(seed=0)
    case = Case(env, env.unwrapped.sim, base is not None)
    for _ in range(warm_steps):
        case.env_step()
    case.args = kernel_args(case.sim, np.zeros((n_envs, 6)))
    return case


def kernel_args(sim: object, action: np.ndarray) -> tuple:
    """The prototype's arguments for sim's next control step with ``action`` (N, 6)."""
    from baselines.adrc_floats import float_constants
    from truck_env.core.fused import N_SIG
    from truck_env.physics.params import N_WHEELS
    from truck_env.physics.plant import N_JET, DiscretePlant, state_space
    from truck_env.physics.sensors import I_ACTUATOR, SensorModel

    if sim.lagged or sim.per_truck or sim.sensors is not None or sim.unilateral \
            or sim.road_linear or not sim._gridded.all():
        raise ValueError("the prototype covers the default configuration only")
    params, n = sim.params, sim.n
    ss = state_space(params)
    plant = DiscretePlant.from_state_space(ss, sim.dt)
    sensor = SensorModel.from_params(params, ss)
    ctrl = sim.controller
    ext = sim.ext_buf[sim.p]
    now = sim._col_now
    sig_now = ext[:, now:now + N_SIG]
    if ctrl is not None:
        z = ctrl.get_state().reshape(n, 3, 3).transpose(0, 2, 1).reshape(n, 9)
        ch = [tuple(float(np.broadcast_to(c, 3)[i]) for c in _channel_consts(ctrl))
              for i in range(3)]
        consts = np.concatenate([np.asarray(p, float) for p in
                                 float_constants(ctrl.B, ctrl.T, ch, ctrl.dt_s)])
        h = ctrl._jet_gain(sig_now[:, 2:]) if ctrl.jet_model else np.zeros((n, 3))
        d = h * sig_now[:, :1]
        r = ctrl_scale(sim) * action
    else:
        z, consts, d = np.zeros((n, 9)), np.zeros(81), np.zeros((n, 3))
        r = sim.lim * action
    road = np.ascontiguousarray(ext[:, N_JET:N_JET + N_WHEELS * sim.n_sub])
    spec = sim.spec
    rw, lim_t = spec.reward, spec.limits
    out_spec = np.array([1.0 / rw.heave_ref_m, 1.0 / math.radians(rw.pitch_ref_deg),
                         1.0 / math.radians(rw.roll_ref_deg), 1.0 / spec.force_limit_n,
                         1.0 / spec.stroke_limit_m, spec.stop_limit_m,
                         math.radians(lim_t.max_roll_deg), lim_t.min_tyre_force_n,
                         lim_t.max_load_transfer_ratio])
    out = np.empty((n, sim.lay_c.n_out))
    return (np.ascontiguousarray(sim.out[:, :sim.s]), np.ascontiguousarray(z),
            np.ascontiguousarray(sim.out[:, sim._sl_meas][:, I_ACTUATOR]),
            np.ascontiguousarray(r), np.ascontiguousarray(ext[:, :3]),
            np.ascontiguousarray(d), np.ascontiguousarray(ext[:, -1 - N_SIG:-1]),
            road, np.ascontiguousarray(plant.Ad.T), np.ascontiguousarray(plant.Bd.T),
            sensor.C, sensor.D, consts, out_spec,
            np.ascontiguousarray(sim.static_tyre),
            np.asarray(params.vehicle.tyre_stiffness_n_per_m, float),
            np.ascontiguousarray(sim.agg), sim.n_sub, float(sim.lim), out,
            np.empty((n, 9)), np.empty((n, N_WHEELS)))


def _channel_consts(ctrl: object) -> tuple:
    from baselines.adrc import _channel_constants

    return _channel_constants(ctrl.gains)


def ctrl_scale(sim: object) -> float:
    """Residual force per unit action [N]."""
    return sim.actuator.residual_scale * sim.lim


def parity(case: Case, kernel: Callable) -> float:
    """Largest |kernel − env| over the output row and reward terms, relative to each
    column's largest magnitude, for the env's next control step."""
    args = case.args
    kernel(case.with_base, *args)
    k_out, k_terms = args[-3].copy(), args[-1].copy()
    case.env_step()
    sim = case.sim
    terms = np.array([sim._last_terms]) if case.single else sim.terms
    worst = 0.0
    for ref, got in ((sim.out, k_out), (terms, k_terms)):
        scale = np.maximum(np.abs(ref).max(axis=0), 1e-300)
        worst = max(worst, float((np.abs(got - ref) / scale).max()))
    case.args = kernel_args(sim, np.zeros((sim.n, 6)))
    return worst


def _median_s(fn: Callable[[], None], n_calls: int, repeats: int) -> float:
    """Median seconds per call over repeats of ``n_calls`` calls (after one warm-up)."""
    fn()
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        for _ in range(n_calls):
            fn()
        times.append((time.perf_counter() - t0) / n_calls)
    return statistics.median(times)


def measure(n_envs: int, base: str | None, kernel: Callable, repeats: int
            ) -> dict[str, float]:
    """Seconds per control step of the core, the env, the kernel and the refill; parity."""
    case = make_case(n_envs, base)
    worst = parity(case, kernel)
    sim = case.sim
    chunk = sim.k_chunk  # whole chunks: every repeat includes one refill
    calls = chunk * max(1, 4096 // (n_envs * chunk))
    core = _median_s(case.core_step, calls, repeats)
    env = _median_s(case.env_step, calls, repeats)
    args = case.args
    k = _median_s(lambda: kernel(case.with_base, *args), max(10, calls // 10), repeats)
    idx, ks = np.arange(sim.n), sim.k
    refill = _median_s(lambda: sim._fill_many(idx, 0, ks), 3, repeats) / chunk
    return {"parity": worst, "core": core, "env": env, "kernel": k, "refill": refill,
            "layer": max(0.0, env - core)}


def main() -> None:
    a = _parse()
    from experiments.kernel_proto import steps_blocked, steps_serial
    from truck_env.core.blas import BlasThreads

    t0 = time.perf_counter()
    for n, kernel in ((1, steps_serial), (2 * BLOCK_CHECK, steps_blocked)):
        probe = make_case(n, "madrc")
        kernel(True, *probe.args)
        kernel(False, *probe.args)
    print(f"# numba {_numba_version()}: kernels compiled (with two envs made) in "
          f"{time.perf_counter() - t0:.1f} s; medians of {a.repeats} repeats; env-steps/s")
    print("| N | base | parity (rel.) | core numpy | env numpy | kernel alone | refill "
          "per step [ms] | core with kernel | env with kernel (projected) |")
    print("|---:|---|---:|---:|---:|---:|---:|---:|---:|")
    with BlasThreads(1):
        for n in (1, a.n_envs):
            kernel = steps_serial if n == 1 else steps_blocked
            for base in (None, "madrc"):
                r = measure(n, base, kernel, a.repeats)
                flag = "" if r["parity"] < TOLERANCE else " FAILS"
                new_core = r["kernel"] + r["refill"]
                print(f"| {n} | {base or 'none'} | {r['parity']:.1e}{flag} "
                      f"| {n / r['core']:,.0f} | {n / r['env']:,.0f} "
                      f"| {n / r['kernel']:,.0f} | {1e3 * r['refill']:.3f} "
                      f"| {n / new_core:,.0f} | {n / (new_core + r['layer']):,.0f} |")


def _numba_version() -> str:
    import numba

    return numba.__version__


BLOCK_CHECK = 64
"""Trucks per kernel block (kernel_proto.BLOCK): the compile probe uses two blocks."""


if __name__ == "__main__":
    main()
