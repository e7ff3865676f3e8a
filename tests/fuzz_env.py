"""Running and classifying the fuzz cases over the env's inputs (issue 13).

:func:`classify` builds the env of one case (:mod:`fuzz_cases`), resets it, steps it a few
times and says what happened:

* ``valid``: it ran, every output (observation, reward, info numbers) finite;
* ``clear``: ``ValueError`` or ``TypeError`` whose message names the parameter;
* ``unnamed``: ``ValueError`` or ``TypeError`` that does not name it;
* ``obscure``: any other exception;
* ``silent``: it ran although the value is of the wrong kind (a bool or a string for a
  number, a number for a bool, a complex number ...), or its outputs were not finite;
* ``hang``: (only :func:`main`) no answer within the time limit.

``tests/test_fuzz.py`` draws cases with hypothesis and asserts ``valid`` or ``clear``;
``python tests/fuzz_env.py`` runs every case in a worker process (time and memory limited)
and prints the tally.
"""

from __future__ import annotations

import math
import sys
from typing import Any

import numpy as np
from fuzz_cases import BASE_PLAIN, VALUES, Case, cases, label_of, wrong_kind

N_STEPS = 3
"""Control steps each valid case runs."""


# ------------------------------------------------------------------------- run a case


class FixedController:
    """A user's base controller (Contract 2) whose forces are always ``output``."""

    def __init__(self, output: Any) -> None:
        self.output = output

    def reset(self, mask: Any = None) -> None:
        pass

    def compute(self, meas: np.ndarray) -> Any:
        return self.output


def _controller_output(label: str, n: int) -> Any:
    full = {"nan": math.nan, "inf": math.inf, "-inf": -math.inf, "huge": 1e308,
            "finite": 1000.0}
    if label in full:
        return np.full((n, 6), full[label])
    return {"shape1x5": np.zeros((1, 5)), "shape2x6": np.zeros((n + 1, 6)),
            "shape6": np.zeros(6), "list": [[0.0] * 6] * n, "none": None, "str": "abcdef",
            "complex": np.zeros((n, 6), complex), "bool": np.zeros((n, 6), bool),
            "int": np.zeros((n, 6), int)}[label]


def _mixed_bool(shape: tuple[int, ...]) -> list:
    """Nested lists of zeros whose first entry is True (a bool among floats)."""
    rows = np.zeros(shape).tolist()
    if len(shape) == 1:
        rows[0] = True
    else:
        rows[0][0] = True
    return rows


def _action(label: str, n: int, n_envs: int | None) -> Any:
    shape = (n,) if n_envs is None else (n_envs, n)
    table: dict[str, Any] = {
        "list6": np.zeros(shape).tolist(), "tuple6": tuple(np.zeros(shape).tolist()),
        "float32": np.zeros(shape, np.float32), "int6": np.zeros(shape, int),
        "bool6": np.zeros(shape, bool), "str6": np.full(shape, "a"),
        "complex6": np.full(shape, 0.5 + 0.5j), "object6": np.full(shape, None, object),
        "nan6": np.full(shape, math.nan), "inf6": np.full(shape, math.inf),
        "huge6": np.full(shape, 1e308), "short5": np.zeros((*shape[:-1], n - 1)),
        "row1x6": np.zeros((1, *shape)), "col6x1": np.zeros((*shape, 1)), "scalar": 0.0,
        "none": None, "mixed_bool": _mixed_bool(shape),
        "str": "abcdef",
    }
    return table[label]


def _finite_info(info: dict[str, Any]) -> bool:
    for key, v in info.items():
        if key.startswith("_") or key in ("termination", "scenario", "road_seed"):
            continue
        if isinstance(v, dict):
            if not _finite_info(v):
                return False
        elif not np.all(np.isfinite(np.asarray(v, dtype=float))):
            return False
    return True


def _finite(obs: Any, reward: Any, info: dict[str, Any]) -> bool:
    return bool(np.all(np.isfinite(obs)) and np.all(np.isfinite(reward))
                and _finite_info(info))


def _make(kwargs: dict[str, Any], vector: dict[str, Any] | None = None) -> Any:
    from truck_env.env import FireTruckAttitudeEnv
    from truck_env.vector_env import FireTruckAttitudeVectorEnv

    if vector is None:
        return FireTruckAttitudeEnv(**kwargs)
    return FireTruckAttitudeVectorEnv(**vector, **kwargs)


def _base_kwargs(base: tuple[tuple[str, Any], ...]) -> dict[str, Any]:
    return {k: dict(v) if k == "scenario_kwargs" else v for k, v in base}


def _kwargs(case: Case) -> dict[str, Any]:
    return _base_kwargs(case.base)


_ZERO = object()
"""Sentinel of :func:`_drive`: step with zero actions."""


def _drive(env: Any, options: dict[str, Any] | None = None, action: Any = _ZERO,
           vector: bool = False) -> bool:
    """Reset and step; True when every output was finite."""
    obs, info = env.reset(seed=0, options=options)
    ok = _finite(obs, 0.0, info)
    shape = env.action_space.shape
    for _ in range(N_STEPS):
        a = np.zeros(shape) if action is _ZERO else action
        obs, reward, term, trunc, info = env.step(a)
        ok = ok and _finite(obs, reward, info)
        done = np.any(term) or np.any(trunc)
        if done and not vector:
            obs, info = env.reset()
    return ok


_LABEL = object()
"""Sentinel of :func:`execute`: the value is the case's label's."""


def execute(case: Case, value: Any = _LABEL) -> bool:
    """Run one case (``value`` instead of the label's, if given); True when every output was
    finite (exceptions propagate)."""
    if value is _LABEL:
        value = case.value if case.label in VALUES and case.kind not in (
            "action", "controller") else None
    kw = _kwargs(case)
    extra = dict(case.extra)
    if case.kind == "make":
        kw[case.name] = value
        return _drive(_make(kw))
    if case.kind == "scenario_make":
        return _drive(_make({"scenario": extra["scenario"],
                             "scenario_kwargs": {case.name: value}}))
    if case.kind == "scenario_reset":
        env = _make(_base_kwargs(BASE_PLAIN))
        return _drive(env, {"scenario": extra["scenario"],
                            "scenario_kwargs": {case.name: value}})
    if case.kind == "reset":
        return _drive(_make(kw), {case.name: value})
    if case.kind == "field":
        group = case.path[0]
        kw[group] = {case.name: value}
        return _drive(_make(kw))
    if case.kind in ("dr", "dr_pair"):
        v = value if case.kind == "dr" else (value, value)
        kw["randomization"] = {case.name: v}
        if case.name.startswith("sensor_"):
            kw["sensors"] = "realistic"
        if case.name == "actuator_lag_s":
            kw["actuator_lag_s"] = 0.01
        return _drive(_make(kw))
    if case.kind == "sensor":
        kw["sensors"] = {case.name: {"pitch": value}}
        return _drive(_make(kw))
    if case.kind == "params":
        from dataclasses import replace

        from truck_env.physics.params import TruckParams

        p = TruckParams()
        part = case.path[0]
        kw["params"] = p.with_changes(**{part: replace(getattr(p, part),
                                                       **{case.name: value})})
        return _drive(_make(kw))
    if case.kind == "vector":
        return _drive(_make(kw, {case.name: value}), vector=True)
    if case.kind == "gain":
        kw["base_controller"] = extra["controller"]
        kw["controller_kwargs"] = {case.name: value}
        return _drive(_make(kw))
    if case.kind == "action":
        where = extra["where"]
        if where == "single_madrc":
            kw["base_controller"] = "madrc"
        if where == "pairs":
            kw["action_layout"] = "axle_pairs"
        n_envs = 2 if where == "vector" else None
        env = _make(kw, {"num_envs": 2} if n_envs else None)
        n = 3 if where == "pairs" else 6
        return _drive(env, action=_action(case.label, n, n_envs), vector=n_envs is not None)
    if case.kind == "controller":
        n_envs = extra["n_envs"]
        kw["base_controller"] = FixedController(_controller_output(case.label, n_envs))
        env = _make(kw, {"num_envs": n_envs} if n_envs > 1 else None)
        return _drive(env, vector=n_envs > 1)
    raise AssertionError(f"unknown case kind {case.kind!r}")


def classify(case: Case, value: Any = _LABEL) -> tuple[str, str]:
    """(outcome, detail) of one case, in this process (see the module docstring); ``value``
    given: that value instead of the label's."""
    import warnings

    if value is not _LABEL:
        from dataclasses import replace

        case = replace(case, label=label_of(value))
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            finite = execute(case, value)
    except (ValueError, TypeError) as exc:
        msg = str(exc)
        kind = "clear" if case.name in msg else "unnamed"
        return kind, f"{type(exc).__name__}: {msg[:300]}"
    except Exception as exc:  # the fuzz wants to see every kind of failure
        return "obscure", f"{type(exc).__name__}: {str(exc)[:300]}"
    if not finite:
        return "silent", "non-finite outputs"
    if wrong_kind(case):
        return "silent", "value of the wrong kind accepted"
    return "valid", ""


# ------------------------------------------------------------------------ the tally


def _worker(conn: Any, mem_bytes: int) -> None:
    import resource

    resource.setrlimit(resource.RLIMIT_AS, (mem_bytes, mem_bytes))
    all_cases = cases()
    while True:
        i = conn.recv()
        if i is None:
            return
        conn.send(classify(all_cases[i]))


def main(argv: list[str] | None = None) -> int:
    """Run every case in a worker process; print the tally and the failures."""
    import argparse
    import collections
    import json
    import multiprocessing as mp

    p = argparse.ArgumentParser(description="fuzz the env's inputs (issue 13)")
    p.add_argument("--timeout-s", type=float, default=30.0, help="per case, else 'hang'")
    p.add_argument("--mem-gib", type=float, default=3.0, help="address-space limit")
    p.add_argument("--json", default=None, help="write every outcome here")
    p.add_argument("--kinds", nargs="*", default=None, help="only these case kinds")
    args = p.parse_args(argv)
    keep = [i for i, c in enumerate(cases()) if args.kinds is None or c.kind in args.kinds]
    all_cases = [cases()[i] for i in keep]
    ctx = mp.get_context("fork")

    def start() -> tuple[Any, Any]:
        parent, child = ctx.Pipe()
        proc = ctx.Process(target=_worker, args=(child, int(args.mem_gib * 2**30)))
        proc.start()
        return proc, parent

    proc, conn = start()
    results: list[tuple[str, str]] = []
    for i in keep:
        conn.send(i)
        if conn.poll(args.timeout_s):
            try:
                results.append(conn.recv())
                continue
            except EOFError:
                results.append(("obscure", "worker died"))
        else:
            results.append(("hang", f"no answer in {args.timeout_s} s"))
        proc.kill()
        proc.join()
        proc, conn = start()
    conn.send(None)
    proc.join()
    tally = collections.Counter(r[0] for r in results)
    print(f"{len(all_cases)} cases: " + ", ".join(f"{k} {tally[k]}" for k in (
        "valid", "clear", "unnamed", "obscure", "silent", "hang")))
    by_kind: dict[str, collections.Counter] = collections.defaultdict(collections.Counter)
    for c, r in zip(all_cases, results, strict=True):
        by_kind[c.kind][r[0]] += 1
    for kind, cnt in by_kind.items():
        print(f"  {kind:15s} " + ", ".join(f"{k} {v}" for k, v in sorted(cnt.items())))
    for c, (outcome, detail) in zip(all_cases, results, strict=True):
        if outcome not in ("valid", "clear"):
            print(f"{outcome:8s} {c.kind}:{'.'.join((*c.path, c.name))}={c.label} "
                  f"{dict(c.extra)} {detail}")
    if args.json:
        with open(args.json, "w") as f:
            json.dump([{"kind": c.kind, "name": c.name, "path": c.path, "label": c.label,
                        "extra": repr(c.extra), "outcome": o, "detail": d}
                       for c, (o, d) in zip(all_cases, results, strict=True)], f, indent=1)
    return 0


if __name__ == "__main__":
    sys.exit(main())
