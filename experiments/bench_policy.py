"""Time ``predict`` of a shipped agent: the SB3/torch path against the numpy policy.

``python -m experiments.bench_policy [--name NAME] [--repeats 15] [--calls 2000]``: per call
[µs], median over ``repeats`` runs of ``calls`` calls each, on observations of a real episode,
for one observation and for batches. "before" is what ``load_pretrained`` returned until the
numpy format: the SB3 model (one torch thread) fed the numpy-normalised observation; "after"
is :class:`agents.numpy_policy.NumpyPolicy`. Without SB3 only "after" is timed.
"""

from __future__ import annotations

import argparse
import statistics
import time
from collections.abc import Callable, Sequence

import numpy as np

BATCHES = (1, 16, 1024)


def observations(policy, n: int = 1024, seed: int = 0) -> np.ndarray:
    """``n`` observations of the policy's own env, from an episode of the agent."""
    import gymnasium as gym

    import truck_env  # noqa: F401  (registers the env id)

    env = gym.make("FireTruckAttitude-v0", **policy.env_kwargs)
    obs, _ = env.reset(seed=seed)
    out, state = [], None
    while len(out) < n:
        out.append(obs)
        action, state = policy.predict(obs, state=state)
        obs, _, term, trunc, _ = env.step(action)
        if term or trunc:
            obs, _ = env.reset()
            state = None
    return np.asarray(out)


def per_call_us(fn: Callable[[], object], calls: int, repeats: int) -> float:
    """Median over ``repeats`` of the mean time of ``calls`` calls [µs]."""
    fn()
    runs = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        for _ in range(calls):
            fn()
        runs.append((time.perf_counter() - t0) / calls * 1e6)
    return statistics.median(runs)


def main(argv: Sequence[str] | None = None) -> int:
    import agents

    p = argparse.ArgumentParser(prog="python -m experiments.bench_policy",
                                description=__doc__.splitlines()[0])
    p.add_argument("--name", default=agents.DEFAULT_PRETRAINED, help="shipped agent")
    p.add_argument("--repeats", type=int, default=15, help="timed runs per case (median)")
    p.add_argument("--calls", type=int, default=2000, help="predict calls per run at N = 1")
    args = p.parse_args(argv)
    if args.repeats < 1 or args.calls < 1:
        p.error(f"--repeats = {args.repeats} and --calls = {args.calls} must be >= 1")
    policy = agents.load_pretrained(args.name)
    obs = observations(policy)
    sb3 = None
    try:
        import torch

        from agents.agent import ResidualAgent, load_sb3_model

        torch.set_num_threads(1)
        sb3 = ResidualAgent(load_sb3_model(agents.registry.pretrained_stem(args.name),
                                           policy.algo), policy.normalizer, policy.algo,
                            policy.env_kwargs, obs_filter_alpha=policy.obs_filter_alpha)
    except ImportError as exc:
        print(f"before (SB3) not timed: {exc}")
    print(f"predict of {args.name!r} [us per call], median of {args.repeats} runs")
    print(f"{'N':>6} {'before (SB3)':>14} {'after (numpy)':>14} {'speed-up':>9}")
    for n in BATCHES:
        x = obs[0] if n == 1 else obs[:n]
        calls = max(1, args.calls // n) if n > 1 else args.calls
        s = x.copy()  # a step inside an episode: the observation filter's state given
        after = per_call_us(lambda x=x, s=s: policy.predict(x, state=s), calls, args.repeats)
        before = (per_call_us(lambda x=x, s=s: sb3.predict(x, state=s), calls, args.repeats)
                  if sb3 is not None else float("nan"))
        print(f"{n:>6} {before:>14.1f} {after:>14.1f} {before / after:>8.1f}x")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
