"""The compiled loops unit by unit: the ADRC law (baselines/loop_kernel.py) against the Python
float step it compiles, and the plant loop (truck_env/core/plant_loop.py) in threads against
one thread (bit for bit) and in blocks of WIDTH trucks against blocks of one (to rounding),
on the env's own wide and narrow plant maps, with and without the law."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest

import baselines
import truck_env  # noqa: F401  (registers the env)
from baselines.adrc_floats import float_step
from baselines.fal import fal, zone_slope
from baselines.loop_kernel import (
    LAW_ADRC,
    LAW_LQR,
    N_HELD,
    NO_GEO,
    _fal_pass,
    _law_block,
    _law_range,
    _start_block,
    lqr_constants,
)
from truck_env.core.fused import N_SIG
from truck_env.core.parts import PARALLEL_FROM, run_split
from truck_env.core.plant_loop import (
    BLOCKS_FROM,
    WIDTH,
    _plant_range,
    block_width,
    linear_road,
)
from truck_env.core.sensor_chain import NO_SENSORS
from truck_env.physics.params import N_WHEELS
from truck_env.physics.plant import N_JET, N_STATE
from truck_env.physics.sensors import I_ACTUATOR, I_ATTITUDE, I_RATES, N_MEAS


def _madrc(n_envs: int = 1) -> tuple[gym.vector.VectorEnv, np.ndarray, tuple]:
    """A vector env with MADRC after one step, its loop's flat constants and the float
    step's constants (of one truck's controller, which has the same gains)."""
    env = gym.make_vec("FireTruckAttitude-v0", num_envs=n_envs, base_controller="madrc",
                       vectorization_mode="vector_entry_point")
    env.reset(seed=0)
    env.step(np.zeros((n_envs, 6), np.float32))  # builds the loop's constants
    one = gym.make("FireTruckAttitude-v0", base_controller="madrc").unwrapped.sim.controller
    return env, env.unwrapped.sim.controller._kernel_consts, one._consts


@pytest.mark.parametrize("scale", [1e-6, 1e-3, 1.0])
@pytest.mark.parametrize("start", [False, True])
def test_the_compiled_law_is_the_float_step(scale: float, start: bool) -> None:
    """eqs 31, 33–35: inside fal's linear zones (1e-6), near their edges (1e-3) and far out
    (1): forces and observer state agree with baselines.adrc_floats.float_step to rounding
    (the compiled fal takes square roots where the float step takes the power)."""
    _, c, floats = _madrc()
    rng = np.random.default_rng(3)
    for _ in range(50):
        v = np.zeros(N_MEAS)
        v[I_ATTITUDE] = y = rng.normal(0.0, scale, 3)
        v[I_RATES] = rates = rng.normal(0.0, 10 * scale, 3)
        v[I_ACTUATOR] = u = rng.normal(0.0, 1e4 * scale, 6)
        z0, d = rng.normal(0.0, scale, 9), rng.normal(0.0, scale, 3)
        want, zf = np.zeros((1, 6)), z0.tolist()
        float_step(floats, v.tolist(), zf, *d.tolist(), start, want)
        z = z0[:, None].copy()
        if start:  # the loop's observer start: z1 = y, z2 = rate, then z3
            z[0::3, 0], z[1::3, 0] = y, rates
            _start_block(c, z, u[:, None].copy(), d[:, None].copy(), 0)
        got = np.zeros((6, 1))
        _law_block(1, c, z, y[:, None].copy(), u[:, None].copy(), d[:, None].copy(),
                   np.zeros((3, 1)), got, np.zeros((4, 1)))
        np.testing.assert_allclose(got[:, 0], want[0], rtol=1e-12, atol=1e-9 * scale)
        np.testing.assert_allclose(z[:, 0], zf, rtol=1e-12, atol=1e-15 * scale)


@pytest.mark.parametrize("tau", [1.0, 0.5, 0.75, 0.25, 0.6])
def test_the_compiled_fal_is_the_batched_fal(tau: float) -> None:
    """eq 34 with errata 18: the compiled fal gives baselines.fal.fal's bits for the
    square-root exponents (the same operations) and its values to rounding for any other,
    inside the linear zone (|e| < δ), at its edge and far outside."""
    delta = 0.01
    e = np.concatenate([np.linspace(-2 * delta, 2 * delta, 41), [-5.0, -delta, 0.0, delta, 3.0],
                        np.random.default_rng(0).normal(0.0, 1.0, 50)])
    slope = float(zone_slope(tau, delta))
    got = np.empty_like(e)
    _fal_pass(e, got, e.size, tau - 1.0, delta, slope)
    if tau == 0.6:
        np.testing.assert_allclose(got, fal(e, tau, delta), rtol=1e-15, atol=0.0)
    else:
        np.testing.assert_array_equal(got, fal(e, tau, delta))


def _loop_args(n_envs: int, unilateral: bool) -> tuple[list, list, list]:
    """The law loop's arguments (after ``width``) on the env's plant map (wide below
    LEAN_MIN_ENVS trucks, narrow from there on), after a few steps of a random-action
    rollout, with every 5th truck starting its observer; the plant loop's; and the law
    loop's with the LQR law (random integrals and feedforward)."""
    env, c, _ = _madrc(n_envs)
    sim = env.unwrapped.sim
    rng = np.random.default_rng(5)
    for _ in range(5):
        env.step(rng.uniform(-0.5, 0.5, (n_envs, 6)).astype(np.float32))
    ext = sim.ext_buf[sim.p]
    n_sub = sim.n_sub
    w_plant = sim._w_plant[None]
    no = np.zeros((0, 6))
    start = np.zeros(n_envs, dtype=bool)
    start[::5] = True
    plant = [sim.out[:, :sim.s].copy(), sim.out[:, sim._sl_meas].copy(),
             rng.uniform(-2e4, 2e4, (n_envs, N_WHEELS)), ext[:, :N_JET].copy(),
             ext[:, N_JET:N_JET + N_WHEELS * n_sub].copy(), w_plant, sim._loop_rows, n_sub,
             float(sim.lim), I_ACTUATOR.start, ext[:, -1 - N_SIG:].copy()]
    held = np.zeros((n_envs, N_HELD))
    held[:, :3] = rng.normal(0.0, 1e-2, (n_envs, 3))  # ADRC's jet terms F_l·H
    law = [LAW_ADRC, c, rng.normal(0.0, 1e-3, (n_envs, 9)), start, held, *plant,
           np.zeros((n_envs, 6))]
    lqr = baselines.make_controller("lqr_ff", sim.params, sim.dt, n_envs)
    c_lqr = lqr_constants(lqr.dt_s, lqr.gains.anti_windup_limit_n, -lqr.K[:, :N_STATE],
                          -lqr.K[:, N_STATE:])
    xi = np.zeros((n_envs, 9))
    xi[:, :3] = rng.normal(0.0, 1e-3, (n_envs, 3))
    law_lqr = [LAW_LQR, c_lqr, xi, np.zeros(n_envs, dtype=bool),
               rng.normal(0.0, 1e3, (n_envs, N_HELD)), *plant, np.zeros((n_envs, 6))]
    # unilateral: a reach of 0.1 mm (instead of the static deflection) lifts the wheels
    # that are more than that above the road, so the effective road differs from the true
    tyres = [np.full((n_envs, N_WHEELS), 1e-4) if unilateral else no,
             np.zeros((n_envs, N_WHEELS)) if unilateral else no]
    out = np.zeros((n_envs, w_plant.shape[2]))
    sens, head0 = NO_SENSORS  # the loops' sensor arguments (flat): exact sensors
    exact = [*sens, head0, NO_GEO]
    return ([*law, out, *tyres, *exact], [*plant, out, *tyres, *sens, head0],
            [*law_lqr, out, *tyres, *exact])


def _copies(args: list) -> list:
    return [x.copy() if isinstance(x, np.ndarray) else x for x in args]


@pytest.mark.parametrize("n_envs", [WIDTH + 5, PARALLEL_FROM + 7])
@pytest.mark.parametrize("unilateral", [False, True])
def test_the_plant_loop_in_threads_gives_the_bits_of_one_thread_in_any_block_width(
        n_envs: int, unilateral: bool) -> None:
    """Observer states, forces, output rows and the fed road: in parts over threads the same
    bits as in one part, for blocks of one truck (matrix-vector products) and of WIDTH (BLAS
    products: the same calls in either case); and blocks of one against blocks of WIDTH to
    rounding (BLAS sums in its own order), with the law and without (wide map at WIDTH + 5
    trucks, narrow and threads at PARALLEL_FROM + 7); the ADRC and the LQR law."""
    law, plant, law_lqr = _loop_args(n_envs, unilateral)
    # the arrays the loops write: z, forces, output rows, fed road; output rows, fed road
    for kernel, args, kept, rows_out, road_arg in (
            (_law_range, law, (2, 16, 17, 19), 17, 9),
            (_law_range, law_lqr, (2, 16, 17, 19), 17, 9),
            (_plant_range, plant, (11, 13), 11, 4)):
        by_width = []
        for width in (1, WIDTH):
            a = _copies(args)
            kernel(0, n_envs, width, *a)  # one part, this thread
            one_part = [a[k] for k in kept]
            a = _copies(args)
            run_split(kernel, n_envs, width, *a, block=width)  # parts over threads
            for got, want in zip([a[k] for k in kept], one_part, strict=True):
                np.testing.assert_array_equal(got, want)
            by_width.append(one_part)
        assert np.abs(by_width[0][kept.index(rows_out)]).max() > 0.0  # rows were written
        if unilateral:  # some wheel was in the air: fed a road above the true one
            true_last = args[road_arg][:, -N_WHEELS:]
            assert (by_width[0][-1] > true_last).any()
        for got, want in zip(by_width[1], by_width[0], strict=True):
            if not want.size:  # the fed road with bilateral tyres
                continue
            scale = np.abs(want).max(axis=0) + 1e-300  # per column: states, forces, outputs
            assert (np.abs(got - want) / scale).max() < 1e-12


@pytest.mark.parametrize(("width", "per_truck"), [(WIDTH, False), (1, False), (1, True)])
def test_a_truck_with_overflowing_forces_leaves_the_other_trucks_of_its_block_alone(
        width: int, per_truck: bool) -> None:
    """On the wide map the last forces feed the output row through the base rows of the
    block's input; they are zeroed again after each block, so the next block's BLAS advance
    (which multiplies them by the map's zeros) does not turn one truck's inf into NaN for
    the truck in the same column of the next block (in blocks of one: the next truck),
    with a shared map or a map per truck."""
    n_envs = WIDTH + 5  # two blocks, wide map
    law, *_ = _loop_args(n_envs, False)
    if per_truck:
        law[10] = np.repeat(law[10], n_envs, axis=0)  # the plant map's argument
    clean = _copies(law)
    _law_range(0, n_envs, width, *clean)
    poisoned = _copies(law)
    assert not law[3][1]  # truck 1 keeps its observer state (no start from the reading)
    poisoned[2][1] = 1e308  # truck 1's observer: its forces overflow
    _law_range(0, n_envs, width, *poisoned)
    out = 17  # the output rows' argument
    assert not np.isfinite(poisoned[out][1]).all()
    others = np.arange(n_envs) != 1  # truck WIDTH + 1 sits in its column of the next block
    np.testing.assert_array_equal(poisoned[out][others], clean[out][others])


@pytest.mark.parametrize(("n", "width"), [(1, 1), (BLOCKS_FROM - 1, 1), (BLOCKS_FROM, BLOCKS_FROM),
                                          (WIDTH, WIDTH), (WIDTH + 1, WIDTH // 2 + 1),
                                          (4096, WIDTH), (4097, WIDTH)])
def test_blocks_are_as_even_as_they_can_be(n: int, width: int) -> None:
    assert block_width(n, 1) == width
    assert block_width(n, n) == 1  # a map per truck: one truck at a time


def test_the_attitude_leads_the_linear_measurement() -> None:
    """plant_loop.advance_map advances x⁺ and the first columns of the linear measurement,
    the attitude reading among them only because the attitude comes first."""
    assert I_ATTITUDE.start == 0


def test_blocks_wider_than_one_truck_refuse_a_map_per_truck() -> None:
    """A block holds one map entry for all its trucks: with a map per truck only blocks of
    one are right, and a wider block raises (also from a thread of run_split)."""
    _, plant, _ = _loop_args(PARALLEL_FROM + 7, False)
    plant[5] = np.repeat(plant[5], PARALLEL_FROM + 7, axis=0)  # one map per truck
    with pytest.raises(ValueError, match="blocks of one truck"):
        _plant_range(0, PARALLEL_FROM + 7, WIDTH, *_copies(plant))
    with pytest.raises(ValueError, match="blocks of one truck"):
        run_split(_plant_range, PARALLEL_FROM + 7, WIDTH, *_copies(plant), block=WIDTH)


def test_the_compiled_control_linear_road_is_the_plant_rate_paths() -> None:
    """linear_road's (1 − j/n)·z0 + (j/n)·z1 gives the bits of sim_plant.substeps' numpy
    expression at every plant step (the loop and the plain path see the same road)."""
    rng = np.random.default_rng(3)
    z0, z1 = rng.normal(0.0, 0.05, (2, 7, N_WHEELS))
    n_sub = 10
    road = np.empty((7, N_WHEELS * n_sub))
    linear_road(z0, z1, n_sub, road)
    for j in range(n_sub):
        wj = j / n_sub
        expected = (1.0 - wj) * z0 + wj * z1
        assert np.array_equal(road[:, N_WHEELS * j:N_WHEELS * (j + 1)], expected)
    assert np.array_equal(road[:, :N_WHEELS], z0)  # j = 0: the boundary sample itself
