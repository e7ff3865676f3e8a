"""Env-steps per second of FireTruckAttitude-v0 next to CartPole-v1 and Pendulum-v1.

Run: ``python -m experiments.bench_env [--repeats 5] [--blas-threads 1] [--quick]``

Everything is measured in the same run, as the median over repeats of steps/s; every repeat
runs long enough to include the env's chunk refills and episode resets. Targets (issue 15, on
2 CPU cores): single env without base controller >= 1.5 x Pendulum-v1, with MADRC at the plant
rate >= 1.0 x Pendulum-v1; vector env at N = 4096 >= 5,000,000 env-steps/s without base and
>= 1,000,000 with MADRC; reset with domain randomisation <= 2 ms per truck. For scale the same
run times a plain numpy float32 GEMM that folds 10 plant steps and 60 road samples per truck,
(4096 x 84) @ (84 x 30), its input gathered from per-truck contiguous buffers, and prints our
vector rates as a share of it. Rows "unilateral" use ``tyre_contact="unilateral"``.

The vector env limits BLAS to one thread while it steps (its ``blas_threads=1`` default,
truck_env.core.blas); ``--vector-blas-threads 0`` measures it with BLAS left alone.
``--blas-threads`` sets OPENBLAS/OMP/MKL thread counts for the whole process before numpy is
imported (the numbers printed say which setting was used).

Rows "control_linear" use the opt-in ``road_sampling="control_linear"`` (road sampled at the
control-step boundaries, linear in between: 2 samples per wheel and step instead of 10); the
default rows use the exact plant-rate road. Rows "LQR+FF base", "20 ms lag", "randomised"
(domain randomisation with its defaults: a plant map per truck) and "realistic sensors"
(the law reads the sensor chain in the loop) time the other configurations the compiled
loop runs. All medians are printed again in one table.
"""

from __future__ import annotations

import argparse
import math
import os
import statistics
import sys
import time
from collections.abc import Callable

TARGET_VECTOR_NONE = 5_000_000
TARGET_VECTOR_MADRC = 1_000_000
TARGET_SINGLE_NONE = 1.5
"""× Pendulum-v1 (issue 15)."""
TARGET_SINGLE_MADRC = 1.0
TARGET_RESET_S = 2e-3
"""Reset with domain randomisation, per truck [s]."""


def _parse() -> argparse.Namespace:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--repeats", type=int, default=5, help="repeats per measurement (median)")
    p.add_argument("--blas-threads", type=int, default=None,
                   help="BLAS threads (default: the library's own choice)")
    p.add_argument("--scenario", default="paper_random", help="scenario of the truck env")
    p.add_argument("--vector-blas-threads", type=int, default=1,
                   help="the vector env's blas_threads (0: None, BLAS left alone)")
    p.add_argument("--quick", action="store_true", help="short runs (smoke test)")
    return p.parse_args()


def _rate(run: Callable[[int], int], n: int, repeats: int) -> float:
    """Median over repeats of (env-steps done by run(n)) / seconds."""
    run(max(1, n // 10))  # warm-up
    rates = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        done = run(n)
        rates.append(done / (time.perf_counter() - t0))
    return statistics.median(rates)


def _single(make: Callable[[], object], n_steps: int, repeats: int) -> float:
    import numpy as np

    env = make()
    env.reset(seed=0)
    action = np.zeros(env.action_space.shape, dtype=env.action_space.dtype)

    def run(n: int) -> int:
        for _ in range(n):
            _, _, term, trunc, _ = env.step(action)
            if term or trunc:
                env.reset()
        return n

    return _rate(run, n_steps, repeats)


def _vector(n_envs: int, n_steps: int, repeats: int, **kwargs: object) -> float:
    import gymnasium as gym
    import numpy as np

    venv = gym.make_vec("FireTruckAttitude-v0", num_envs=n_envs,
                        vectorization_mode="vector_entry_point", **kwargs)
    venv.reset(seed=0)
    action = np.zeros((n_envs, 6), dtype=np.float32)

    def run(n: int) -> int:
        for _ in range(n):
            venv.step(action)
        return n * n_envs

    return _rate(run, n_steps, repeats)


def main() -> None:
    args = _parse()
    if args.blas_threads is not None:
        for var in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
            os.environ[var] = str(args.blas_threads)
    import gymnasium as gym

    import truck_env  # noqa: F401  (registers the env)

    q = 0.1 if args.quick else 1.0
    r = 1 if args.quick else args.repeats
    scen = {"scenario": args.scenario}
    rows: list[tuple[str, float, str]] = []
    print(f"# python {sys.version.split()[0]}, cores {os.cpu_count()}, BLAS threads "
          f"{args.blas_threads or 'default'} (vector env: "
          f"{args.vector_blas_threads or 'BLAS left alone'}), scenario {args.scenario}, "
          f"median of {r}", flush=True)

    def report(name: str, rate: float, note: str = "", unit: str = "env-steps/s") -> None:
        rows.append((name, rate, note))
        print(f"{name:52s} {rate:>12,.0f} {unit}  {note}", flush=True)

    vblas = args.vector_blas_threads or None

    cart = _single(lambda: gym.make("CartPole-v1"), int(20000 * q), r)
    report("CartPole-v1", cart)
    pend = _single(lambda: gym.make("Pendulum-v1"), int(20000 * q), r)
    report("Pendulum-v1", pend)
    single = _single(lambda: gym.make("FireTruckAttitude-v0", **scen), int(20000 * q), r)
    report("FireTruckAttitude-v0 single, no base", single,
           _verdict(single, TARGET_SINGLE_NONE * pend, f"{TARGET_SINGLE_NONE} x Pendulum-v1")
           + f"; {single / pend:.2f} x Pendulum-v1")
    madrc = _single(lambda: gym.make("FireTruckAttitude-v0", base_controller="madrc", **scen),
                    int(3000 * q), r)
    report("FireTruckAttitude-v0 single, MADRC base", madrc,
           _verdict(madrc, TARGET_SINGLE_MADRC * pend, f"{TARGET_SINGLE_MADRC} x Pendulum-v1")
           + f"; {madrc / pend:.2f} x Pendulum-v1")
    uni = {"tyre_contact": "unilateral"}
    for base in (None, "madrc"):
        rate = _single(lambda b=base: gym.make("FireTruckAttitude-v0", base_controller=b,
                                               **scen, **uni), int(3000 * q), r)
        report(f"FireTruckAttitude-v0 single, {'MADRC base' if base else 'no base'}, "
               "unilateral", rate)
    # the other looped configurations: the LQR law, MADRC with a servo lag, with domain
    # randomisation (a plant map per truck: blocks of one truck) and with sensor errors
    others = (("LQR+FF base", {"base_controller": "lqr_ff"}),
              ("MADRC base, 20 ms lag", {"base_controller": "madrc", "actuator_lag_s": 0.02}),
              ("MADRC base, randomised", {"base_controller": "madrc", "randomization": {}}),
              ("MADRC base, realistic sensors", {"base_controller": "madrc",
                                                 "sensors": "realistic"}))
    for name, kw in others:
        rate = _single(lambda k=kw: gym.make("FireTruckAttitude-v0", **scen, **k),
                       int(3000 * q), r)
        report(f"FireTruckAttitude-v0 single, {name}", rate)
    lin = {"road_sampling": "control_linear"}
    single_l = _single(lambda: gym.make("FireTruckAttitude-v0", **scen, **lin),
                       int(20000 * q), r)
    report("FireTruckAttitude-v0 single, no base, control_linear", single_l,
           _verdict(single_l, TARGET_SINGLE_NONE * pend, f"{TARGET_SINGLE_NONE} x Pendulum-v1")
           + f"; {single_l / pend:.2f} x Pendulum-v1")
    gemm = _plain_gemm(4096, r)
    report("plain float32 GEMM (4096x84)@(84x30), 10 plant steps", gemm, "for scale")
    for base in (None, "madrc"):
        for road in ("plant", "control_linear"):
            for n in (1, 64, 1024, 4096):
                if road == "control_linear" and n < 1024:
                    continue  # the option matters where road sampling dominates
                steps = max(120, int(min(3000, 400_000 // n) * q)) if base is None else \
                    max(60, int(min(600, 40_000 // n) * q))
                rate = _vector(n, steps, r, base_controller=base, road_sampling=road,
                               blas_threads=vblas, **scen)
                note = ""
                if n == 4096:
                    target = TARGET_VECTOR_NONE if base is None else TARGET_VECTOR_MADRC
                    note = _verdict(rate, target, f"{target:,}")
                    note += f"; {rate / gemm:.3f} of the plain GEMM"
                tag = "" if road == "plant" else ", control_linear"
                report(f"vector N={n}, {'MADRC base' if base else 'no base'}{tag}", rate, note)
        steps = max(60, int((120 if base is None else 60) * q))
        rate = _vector(4096, steps, r, base_controller=base, tyre_contact="unilateral",
                       blas_threads=vblas, **scen)
        report(f"vector N=4096, {'MADRC base' if base else 'no base'}, unilateral", rate)
    for name, kw in others:
        rate = _vector(4096, max(60, int(60 * q)), r, blas_threads=vblas, **scen, **kw)
        report(f"vector N=4096, {name}", rate)
    reset = _reset_time(256, r, blas_threads=vblas, **scen)
    report("reset with domain randomisation, N=256 [trucks/s]", 1.0 / reset,
           f"{reset * 1e3:.2f} ms per truck; " + _verdict(1.0 / reset, 1.0 / TARGET_RESET_S,
                                                        f"1 / {TARGET_RESET_S * 1e3:g} ms"),
           unit="trucks/s   ")
    print("\n| case | median env-steps/s | note |\n|---|---:|---|")
    for name, rate, note in rows:
        print(f"| {name} | {rate:,.0f} | {note} |")
    _ceilings(4096, r, vblas)


def _plain_gemm(n_envs: int, repeats: int, n_steps: int = 200) -> float:
    """Env-steps/s of the reference kernel: per control step, gather each truck's state (24)
    and its next 60 road samples (10 plant steps × 6 wheels) from per-truck contiguous
    buffers into one float32 (N × 84) input and multiply by an (84 × 30) map."""
    import numpy as np

    rng = np.random.default_rng(0)
    roads = rng.standard_normal((n_envs, n_steps * 60), dtype=np.float32)
    w = 0.05 * rng.standard_normal((84, 30), dtype=np.float32)  # stable: no inf, no denormals
    inp = np.zeros((n_envs, 84), dtype=np.float32)

    def run(n: int) -> int:
        for k in range(n):
            j = (k % n_steps) * 60
            inp[:, 24:] = roads[:, j:j + 60]
            inp[:, :24] = (inp @ w)[:, :24]
        return n * n_envs

    return _rate(run, n_steps, repeats)


def _reset_time(n_envs: int, repeats: int, **kwargs: object) -> float:
    """Median seconds per truck of a reset of all N trucks with the default randomisation."""
    import gymnasium as gym

    venv = gym.make_vec("FireTruckAttitude-v0", num_envs=n_envs,
                        vectorization_mode="vector_entry_point", randomization={}, **kwargs)
    times = []
    for k in range(max(repeats, 3)):
        t0 = time.perf_counter()
        venv.reset(seed=1000 * k)
        times.append((time.perf_counter() - t0) / n_envs)
    venv.close()
    return statistics.median(times)


def _ceilings(n_envs: int, repeats: int, blas_threads: int | None) -> None:
    """Upper bounds at N trucks from single parts of a step, each timed alone: the one
    product of the control map (no base; with its input rows' copy), the road refill per
    step, and MADRC's compiled
    loop (its n calls and n plant steps, with the output rows completed). A target above a
    ceiling cannot be met without changing that part."""
    import gymnasium as gym
    import numpy as np

    from truck_env.core.blas import BlasThreads
    from truck_env.core.lean import narrow_product
    from truck_env.core.sim_plant import loop_step

    venv = gym.make_vec("FireTruckAttitude-v0", num_envs=n_envs,
                        vectorization_mode="vector_entry_point", blas_threads=blas_threads)
    venv.reset(seed=0)
    sim = venv.unwrapped.sim
    ext = sim.ext_buf[0]
    zero = np.zeros((n_envs, 6))
    inp = np.concatenate((sim.out[:, :sim.s], zero, ext), axis=1)
    idx = np.arange(n_envs)
    madrc = gym.make_vec("FireTruckAttitude-v0", num_envs=n_envs,
                         vectorization_mode="vector_entry_point", base_controller="madrc")
    madrc.reset(seed=0)
    msim = madrc.unwrapped.sim
    residual = np.zeros((n_envs, 6))

    def timed(fn: Callable[[], object], per: int = 1) -> float:
        fn()
        best = math.inf
        for _ in range(max(repeats, 3)):
            t0 = time.perf_counter()
            fn()
            best = min(best, (time.perf_counter() - t0) / per)
        return best

    with BlasThreads(blas_threads):
        if sim.lean:  # the env's own product: its rows' copy and BLAS, over threads
            t_prod = timed(lambda: narrow_product(sim.out[:, :sim.s], zero,
                                                  ext[:, :sim._col_now], sim._w_ctrl))
        else:
            t_prod = timed(lambda: inp @ sim._w_ctrl)
        t_road = timed(lambda: sim._fill_many(idx, 0, sim.k), per=sim.k_chunk)
        t_ctrl = timed(lambda: loop_step(msim, residual, msim.ext_buf[0]))
    print(f"\n# ceilings at N = {n_envs} (each part alone, best of {max(repeats, 3)}):")
    for name, t in (("control-map product (no base), one per step", t_prod),
                    ("input refill (road, jet, pose) per step", t_road),
                    (f"MADRC's compiled loop ({msim.n_sub} calls, plant steps) per step",
                     t_ctrl)):
        print(f"{name:52s} {t * 1e3:8.2f} ms  -> <= {n_envs / t:>12,.0f} env-steps/s")


def _verdict(rate: float, target: float, name: str) -> str:
    """'meets/MISSES target >= name (share of the target)'."""
    return (f"{'meets' if rate >= target else 'MISSES'} target >= {name} "
            f"({rate / target:.2f} of it)")


if __name__ == "__main__":
    main()
