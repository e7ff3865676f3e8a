"""Trucks in parts over threads (truck_env.core.parts) and the per-row tail of a step
(truck_env.core.one_row.finish_rows) that the batched step runs over them."""

from __future__ import annotations

import contextlib
import gc
import math
import signal
import threading
import time
import weakref
from collections.abc import Callable
from typing import Any

import gymnasium as gym
import numba
import numpy as np
import pytest

import truck_env  # noqa: F401  (registers the env)
from baselines import loop_kernel
from truck_env.core.blas import BlasThreads
from truck_env.core.lean import narrow_product
from truck_env.core.one_row import finish_rows, row_terms
from truck_env.core.parts import PARALLEL_FROM, PARALLEL_FROM_PER_TRUCK, run_split
from truck_env.core.plant_loop import parallel_from
from truck_env.physics.params import N_WHEELS
from truck_env.physics.sensors import MEAS_SCALE


@numba.njit(nogil=True)
def _fill(i0: int, i1: int, out: np.ndarray, value: float) -> None:
    for i in range(i0, i1):
        out[i] = value * i


@numba.njit(nogil=True)
def _fail_from(i0: int, i1: int, out: np.ndarray, first_bad: int) -> None:
    for i in range(i0, i1):
        if i >= first_bad:
            raise ValueError("part failed")
        out[i] = 1.0


def _helper_threads() -> int:
    return sum(t.name.startswith("truck_env-part-") for t in threading.enumerate())


@pytest.mark.skipif(numba.get_num_threads() < 2, reason="needs two numba threads")
def test_helpers_are_started_once_and_kept() -> None:
    out = np.zeros(PARALLEL_FROM + 5)
    run_split(_fill, out.size, out, 2.0)
    started = _helper_threads()
    assert started >= numba.get_num_threads() - 1
    for _ in range(20):
        run_split(_fill, out.size, out, 3.0)
    assert _helper_threads() == started
    np.testing.assert_array_equal(out, 3.0 * np.arange(out.size))


@pytest.mark.skipif(numba.get_num_threads() < 2, reason="needs two numba threads")
def test_a_helper_part_raises_in_the_caller_and_the_helpers_go_on() -> None:
    out = np.zeros(PARALLEL_FROM + 5)
    with pytest.raises(ValueError, match="part failed"):  # the failing part is a helper's
        run_split(_fail_from, out.size, out, out.size - 1)
    assert out[0] == 1.0  # the caller's own part ran to its end
    run_split(_fill, out.size, out, 1.0)  # the helper that raised serves the next split
    np.testing.assert_array_equal(out, np.arange(out.size))


@pytest.mark.skipif(numba.get_num_threads() < 2, reason="needs two numba threads")
def test_helpers_keep_nothing_of_a_split_alive() -> None:
    """After a split (also a failed one) no helper holds its arrays."""
    for kernel, arg in ((_fill, 1.0), (_fail_from, PARALLEL_FROM)):
        out = np.zeros(PARALLEL_FROM + 5)
        ref = weakref.ref(out)
        with contextlib.suppress(ValueError):  # _fail_from's part raises
            run_split(kernel, out.size, out, arg)
        del out
        gc.collect()
        assert ref() is None


def _slow_helper_part(i0: int, i1: int, out: np.ndarray) -> None:
    """The caller's part (i0 = 0) returns at once, a helper's writes after 0.3 s."""
    if i0 > 0:
        time.sleep(0.3)
        out[i0:i1] = 1.0


@pytest.mark.skipif(numba.get_num_threads() < 2, reason="needs two numba threads")
def test_an_interrupt_while_waiting_is_raised_after_every_part_has_ended() -> None:
    def interrupt(signum: int, frame: object) -> None:
        raise KeyboardInterrupt

    out = np.zeros(PARALLEL_FROM + 5)
    previous = signal.signal(signal.SIGALRM, interrupt)
    try:
        signal.setitimer(signal.ITIMER_REAL, 0.05)  # while the caller waits for the helper
        with pytest.raises(KeyboardInterrupt):
            run_split(_slow_helper_part, out.size, out)
    finally:
        signal.setitimer(signal.ITIMER_REAL, 0.0)
        signal.signal(signal.SIGALRM, previous)
    assert out[-1] == 1.0  # the helper's part had ended: nothing writes any more


def test_splits_from_several_caller_threads_at_once() -> None:
    """Callers in several threads share the helpers; each gets its own parts' results."""
    n = PARALLEL_FROM + 7
    outs = [np.zeros(n) for _ in range(4)]
    errors: list[BaseException] = []

    def caller(k: int) -> None:
        try:
            for rep in range(30):
                run_split(_fill, n, outs[k], float(k + rep))
        except BaseException as exc:
            errors.append(exc)

    threads = [threading.Thread(target=caller, args=(k,)) for k in range(4)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    assert not errors
    for k, out in enumerate(outs):
        np.testing.assert_array_equal(out, (k + 29.0) * np.arange(n))


def _rows(n: int, rng: np.random.Generator) -> tuple[np.ndarray, dict[str, int]]:
    """Output rows [meas (31) | base (6) | features (15) | margins (8)] and their starts."""
    cols = {"meas": 0, "base": 31, "feat": 37, "margin": 52}
    rows = rng.standard_normal((n, 60))
    rows[:, cols["margin"]:] = -rng.random((n, 8))  # every limit holds
    return rows, cols


def test_finish_rows_is_the_reward_law_and_the_largest_margin() -> None:
    """terms = [h², θ², φ², mean u², mean s²] of the features, reward = Σ −w·term; the
    largest margin; the reading over MEAS_SCALE and the base force over the limit."""
    rng = np.random.default_rng(3)
    rows, c = _rows(9, rng)
    rows[4, c["margin"] + 2] = 0.25  # a crossed limit
    w = np.array([1.0, 2.0, 3.0, 0.5, 0.25])
    terms, top = np.zeros((9, 6)), np.zeros(9)
    obs = np.zeros((9, 31 + N_WHEELS), dtype=np.float32)
    lim = 4.0e4
    finish_rows(0, 9, rows, c["feat"], -w, c["margin"], terms, top, c["meas"], MEAS_SCALE,
                obs, c["base"], lim)
    f = rows[:, c["feat"]:c["feat"] + 15]
    want = np.column_stack([f[:, 0] ** 2, f[:, 1] ** 2, f[:, 2] ** 2,
                            (f[:, 3:9] ** 2).mean(axis=1), (f[:, 9:15] ** 2).mean(axis=1)])
    np.testing.assert_allclose(terms[:, :5], want, rtol=1e-14)
    np.testing.assert_allclose(terms[:, 5], -want @ w, rtol=1e-14)
    np.testing.assert_array_equal(top, rows[:, c["margin"]:].max(axis=1))
    assert top[4] == 0.25
    np.testing.assert_array_equal(obs[:, :31], (rows[:, :31] / MEAS_SCALE).astype(np.float32))
    np.testing.assert_array_equal(obs[:, 31:], (rows[:, 31:37] / lim).astype(np.float32))
    # the single env's row_terms gives the same bits
    one = np.zeros(6)
    assert row_terms(rows[2], c["feat"], -w, c["margin"], one) == top[2]
    np.testing.assert_array_equal(one, terms[2])


def test_finish_rows_marks_non_finite_rows_and_leaves_obs_to_the_sensors() -> None:
    rng = np.random.default_rng(4)
    rows, c = _rows(3, rng)
    rows[0, c["margin"] + 5] = math.nan  # a NaN margin after finite ones
    rows[1, c["feat"] + 4] = math.inf  # a non-finite feature: the reward is not finite
    terms, top = np.zeros((3, 6)), np.zeros(3)
    no_obs = np.zeros((3, 0), dtype=np.float32)  # the reading comes from the sensors
    finish_rows(0, 3, rows, c["feat"], -np.ones(5), c["margin"], terms, top, c["meas"],
                MEAS_SCALE, no_obs, c["base"], 1.0)
    assert math.isnan(top[0]) and math.isnan(top[1]) and top[2] < 0.0
    assert not top.max() < 0.0  # numpy's max carries the NaN: the step checks the rows


@pytest.mark.parametrize("n_envs", [3, PARALLEL_FROM + 1])
def test_the_batched_reward_is_row_terms_of_each_output_row(n_envs: int) -> None:
    """The vector env's reward and terms are the single env's row_terms of each truck's
    output row, bit for bit (small N and parts over threads)."""
    venv = gym.make_vec("FireTruckAttitude-v0", num_envs=n_envs,
                        vectorization_mode="vector_entry_point", base_controller="madrc")
    venv.reset(seed=1)
    sim = venv.unwrapped.sim
    rng = np.random.default_rng(0)
    for _ in range(5):
        _, reward, _, _, info = venv.step(rng.uniform(-1, 1, (n_envs, 6)))
        one = np.zeros(6)
        for i in (0, n_envs - 1):
            row_terms(sim.out[i], sim._sl_feat.start, sim._neg_w, sim._sl_margin.start, one)
            assert one[-1] == reward[i]
            assert one[0] == info["reward_terms"]["heave"][i]


@pytest.mark.skipif(numba.get_num_threads() < 2, reason="needs two numba threads")
def test_trucks_with_a_map_each_split_from_their_threshold_with_the_bits_of_one_thread(
        monkeypatch: pytest.MonkeyPatch) -> None:
    """Domain randomisation (a plant map per truck) splits from PARALLEL_FROM_PER_TRUCK
    trucks on; the parts hold whole trucks, so one thread gives the same bits."""
    n = PARALLEL_FROM_PER_TRUCK + 3
    assert parallel_from(np.zeros((n, 2, 2))) == PARALLEL_FROM_PER_TRUCK < PARALLEL_FROM
    venv = gym.make_vec("FireTruckAttitude-v0", num_envs=n,
                        vectorization_mode="vector_entry_point", base_controller="madrc",
                        randomization={})
    actions = np.random.default_rng(1).uniform(-1, 1, (6, n, 6))
    splits: list[object] = []

    def spy(kernel: Callable[..., None], n_trucks: int, *args: object, **kw: Any) -> None:
        splits.append(kw["parallel_from"])
        run_split(kernel, n_trucks, *args, **kw)

    monkeypatch.setattr(loop_kernel, "run_split", spy)
    runs = []
    threads = numba.get_num_threads()
    for k in (threads, 1):
        numba.set_num_threads(k)
        try:
            venv.reset(seed=2)
            runs.append(np.stack([venv.step(a)[0] for a in actions]))
        finally:
            numba.set_num_threads(threads)
    np.testing.assert_array_equal(runs[0], runs[1])
    assert splits and set(splits) == {PARALLEL_FROM_PER_TRUCK}  # the law's loop split


@pytest.mark.parametrize("n", [PARALLEL_FROM + 37, 4096])
def test_the_narrow_product_over_threads_has_the_bits_of_one_part(n: int) -> None:
    rng = np.random.default_rng(n)
    x = rng.standard_normal((n, 40))[:, :24]  # strided columns, as the env's state view
    a = rng.uniform(-1, 1, (n, 6)).astype(np.float32)
    ext = rng.standard_normal((n, 90))[:, :81]
    w = rng.standard_normal((24 + 6 + 81, 55))
    with BlasThreads(1):  # the vector env's setting
        want = np.concatenate((x, a, ext), axis=1) @ w
        got = narrow_product(x, a, ext, w)
        threads = numba.get_num_threads()
        numba.set_num_threads(1)
        try:
            one_part = narrow_product(x, a, ext, w)
        finally:
            numba.set_num_threads(threads)
    np.testing.assert_array_equal(got, one_part)  # the parts: the bits of one product
    # numba's BLAS (scipy's OpenBLAS) and numpy's may differ in the last bits
    np.testing.assert_allclose(got, want, rtol=1e-13, atol=1e-12)
