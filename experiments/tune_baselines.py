"""Reproduce the tuning of the baseline controllers, their linear stability and their speed.

    python -m experiments.tune_baselines                 # everything (≈2 min on 2 cores)
    python -m experiments.tune_baselines --part sweep    # ADRC bandwidth sweep only
    python -m experiments.tune_baselines --part lqr|stability|bench

* ``sweep``: ω_c × ω_o grid of an ADRC-family controller on the paper's random-road case
  (:func:`baselines.closed_loop.paper_random_case`): RMS of heave/pitch/roll, peak force, the
  linearised closed loop's least damping and slowest pole. Nominal choice: the lowest mean
  RMS relative to passive among the designs with least damping ≥ 0.1, peak desired force
  below the 25 kN actuator limit and ω_o ≥ 3 ω_c. The least-damped poles are the wheel-hop
  modes: by cancelling the suspension forces as a body disturbance, ADRC also removes the
  damper's action on the wheels, so ω_o trades body isolation against wheel damping.
* ``lqr``: the same for the LQR's Bryson scales.
* ``stability``: slowest pole and least damping of every controller at nominal gains, at the
  plant step (1 ms) and the env's control step (10 ms).
* ``bench``: µs per ``compute()`` call of every controller at n_envs = 1, 64 and 4096
  (median of repeats; :func:`benchmark`).
Use ``--params`` presets of :mod:`truck_env.physics.params` to retune for another truck.
"""

from __future__ import annotations

import argparse
import itertools
import time
from collections.abc import Callable
from typing import Any

import numpy as np

import baselines
from baselines.closed_loop import linearise, paper_random_case, simulate
from truck_env.physics import params as params_mod
from truck_env.physics.params import TruckParams
from truck_env.physics.sensors import MEAS_SCALE

FORCE_LIMIT_N = 25_000.0
"""Actuator limit per wheel [N] (truck_env.physics.actuator default)."""
MIN_DAMPING = 0.1
"""Least closed-loop damping ratio accepted for a nominal design [-]."""
OBSERVER_RATIO = 3.0
"""Admissible designs keep the observer at least this much faster than the loop (the usual
LADRC rule ω_o = 3…5 ω_c, Gao 2003) [-]."""


def evaluate(name: str, params: TruckParams, case: tuple[np.ndarray, np.ndarray],
             dt_s: float = 1e-3, **gains: Any) -> dict[str, Any]:
    """RMS/peak-to-peak attitude, peak force and linear stability of one design."""
    lin = linearise(name, params, dt_s, **gains)
    res = simulate(baselines.make_controller(name, params, dt_s, **gains), params, *case,
                   force_limit_n=FORCE_LIMIT_N)
    att = res.attitude[:, 0]
    return {"rms": np.sqrt(np.mean(att**2, axis=0)), "pp": np.ptp(att, axis=0),
            "max_force_n": float(np.abs(res.force_desired_n).max()),
            "least_damping": lin.least_damping, "slowest_pole": lin.slowest_pole,
            "stable": lin.stable}


def _row(label: str, r: dict[str, Any]) -> str:
    rms = r["rms"]
    return (f"{label:38s} rms {rms[0] * 1e3:6.3f} mm {np.degrees(rms[1]) * 1e3:6.1f} "
            f"{np.degrees(rms[2]) * 1e3:6.1f} mdeg | Fmax {r['max_force_n'] / 1e3:5.1f} kN | "
            f"ζ_min {r['least_damping']:6.3f} | slowest {r['slowest_pole'].real:6.2f} 1/s"
            f"{'' if r['stable'] else '  UNSTABLE'}")


def _score(r: dict[str, Any], passive_rms: np.ndarray) -> float:
    """Mean RMS relative to passive over the three channels (lower is better)."""
    return float(np.mean(r["rms"] / passive_rms))


def sweep_adrc(params: TruckParams, name: str = "madrc",
               controller_bw: tuple[float, ...] = (5.0, 10.0, 15.0, 20.0),
               observer_bw: tuple[float, ...] = (20.0, 40.0, 60.0, 100.0)) -> dict:
    """ω_c × ω_o grid (same bandwidth in all three channels); prints a table."""
    case = paper_random_case(params)
    passive = evaluate("passive", params, case)
    print(_row("passive", passive))
    results, best = {}, None
    for wc, wo in itertools.product(controller_bw, observer_bw):
        try:
            r = evaluate(name, params, case, controller_bandwidth_rad_s=wc,
                         observer_bandwidth_rad_s=wo)
        except ValueError as exc:  # e.g. the Euler ESO unstable at this step
            print(f"{name} ω_c={wc} ω_o={wo}: rejected ({exc})")
            continue
        results[wc, wo] = r
        print(_row(f"{name} ω_c={wc:5.1f} ω_o={wo:6.1f} rad/s", r))
        ok = (r["stable"] and r["least_damping"] >= MIN_DAMPING
              and r["max_force_n"] < FORCE_LIMIT_N and wo >= OBSERVER_RATIO * wc)
        if ok and (best is None or _score(r, passive["rms"]) < best[1]):
            best = ((wc, wo), _score(r, passive["rms"]))
    print(f"best admissible (ζ_min ≥ {MIN_DAMPING}, Fmax < {FORCE_LIMIT_N / 1e3:.0f} kN, "
          f"ω_o ≥ {OBSERVER_RATIO:g} ω_c; score = mean RMS/passive): "
          f"ω_c, ω_o = {None if best is None else best[0]}")
    return results


def sweep_lqr(params: TruckParams) -> dict:
    """Bryson scales of the LQR: attitude × integral × force."""
    case = paper_random_case(params)
    passive = evaluate("passive", params, case)
    results, best = {}, None
    for att, integ, force in itertools.product((2e-3, 5e-4), (1e-3, 2e-4), (1e4, 2.5e4)):
        g = {"attitude_scale": att, "integral_scale": integ, "force_scale_n": force}
        results[att, integ, force] = r = evaluate("lqr", params, case, **g)
        print(_row(f"lqr att={att:g} int={integ:g} F={force:g}", r))
        ok = (r["stable"] and r["least_damping"] >= MIN_DAMPING
              and r["max_force_n"] < FORCE_LIMIT_N)
        if ok and (best is None or _score(r, passive["rms"]) < best[1]):
            best = ((att, integ, force), _score(r, passive["rms"]))
    print(f"best admissible (ζ_min ≥ {MIN_DAMPING}, Fmax < {FORCE_LIMIT_N / 1e3:.0f} kN): "
          f"attitude, integral, force scales = {None if best is None else best[0]}")
    return results


def stability_report(params: TruckParams) -> None:
    """Slowest pole and least damping at nominal gains for every controller."""
    for dt in (1e-3, 1e-2):
        for name in baselines.CONTROLLERS:
            lin = linearise(name, params, dt)
            print(f"dt={dt * 1e3:4.0f} ms {name:13s} stable={lin.stable} "
                  f"ρ={lin.spectral_radius:.5f} slowest={lin.slowest_pole:.3f} 1/s "
                  f"ζ_min={lin.least_damping:.3f} at {lin.least_damped_pole:.2f} 1/s")


def _median_us(fn: Callable[[], Any], number: int, repeat: int = 15) -> float:
    """Median over ``repeat`` timings of ``number`` calls of ``fn`` [µs per call]."""
    times = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        for _ in range(number):
            fn()
        times.append((time.perf_counter() - t0) / number)
    return float(np.median(times) * 1e6)


SEQ_BYTES_MAX = 2 ** 21
"""The replayed measurement arrays of one benchmark size hold at most this much [B]: as in the
env, where the measurement was just written by the plant step, the controller should read it
from cache, not from DRAM (50 arrays of 1 MB at n_envs = 4096 made every call a cold read)."""


def benchmark(params: TruckParams, sizes: tuple[int, ...] = (1, 64, 4096),
              names: tuple[str, ...] = baselines.CONTROLLERS, repeat: int = 15) -> dict:
    """µs per compute() call (median over ``repeat`` timings) and per ControllerPolicy.predict().

    The measurements are a recorded closed-loop sequence (passive truck on the paper's
    random-road case with spray), replayed in a cycle, so every branch (fal zones, pose
    cache, anti-windup) behaves as in a real run; for n_envs > 1 each truck gets a shifted
    copy. The machine may be shared: compare figures of one run, and the calibration line.
    """
    out = {}
    # Calibration: this machine's cost of one small numpy call (≈1 µs when idle), to scale
    # the figures below when the machine is shared.
    a3 = np.ones(3)
    out["numpy_call"] = us = _median_us(lambda: np.add(a3, a3), 20000, repeat)
    print(f"calibration: np.add on 3 floats {us:.2f} µs/call (idle machine ≈ 1 µs)")
    road, jet = paper_random_case(params, duration_s=2.0)
    log = simulate(baselines.make_controller("passive", params, 1e-3), params, road,
                   jet).meas[:, 0]
    for n in sizes:
        shifts = np.arange(n) % len(log)
        n_seq = int(np.clip(SEQ_BYTES_MAX // (8 * log[0].size * n), 2, 50))
        stride = len(log) // n_seq
        seq = [np.ascontiguousarray(log[(k * stride + shifts) % len(log)])
               for k in range(n_seq)]
        number = 2000 if n == 1 else max(10, 20000 // n)
        for name in names:
            ctrl = baselines.make_controller(name, params, 1e-3, n)
            it = itertools.cycle(seq)
            out[name, n] = us = _median_us(lambda c=ctrl, i=it: c.compute(next(i)), number,
                                           repeat)
            print(f"compute() {name:13s} n_envs={n:5d}: {us:9.1f} µs/call"
                  f"{'' if n == 1 else f' ({us / n * 1e3:.1f} ns/truck)'}")
    policy = baselines.ControllerPolicy("madrc", params, 1e-2, FORCE_LIMIT_N)
    obs_seq = itertools.cycle([(m / MEAS_SCALE).astype(np.float32) for m in log[:50]])
    out["policy_madrc", 1] = us = _median_us(lambda: policy.predict(next(obs_seq)), 2000,
                                             repeat)
    print(f"ControllerPolicy('madrc').predict n_envs=1: {us:.1f} µs/call")
    return out


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--part", choices=("all", "sweep", "lqr", "stability", "bench"),
                    default="all", help="which study to run (default all)")
    ap.add_argument("--controller", default="madrc",
                    choices=("adrc", "madrc", "conventional", "ladrc", "lmadrc"),
                    help="the ADRC-family controller of the bandwidth sweep (default madrc)")
    ap.add_argument("--params", default="table1_params",
                    choices=("table1_params", "jp32g_test_vehicle"),
                    help="the truck: Table 1 (default) or the Table 4 test vehicle")
    args = ap.parse_args(argv)
    params = getattr(params_mod, args.params)()
    if args.part in ("all", "sweep"):
        sweep_adrc(params, args.controller)
    if args.part in ("all", "lqr"):
        sweep_lqr(params)
    if args.part in ("all", "stability"):
        stability_report(params)
    if args.part in ("all", "bench"):
        benchmark(params)


if __name__ == "__main__":
    main()
