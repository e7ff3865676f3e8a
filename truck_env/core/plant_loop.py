"""The plant's compiled loop (numba): the n plant steps of a control step, trucks in blocks.

The core owns the plant: its map of one plant step (truck_env.core.fused: the wide map,
rows ``[x | u | base | w | road | sig | 1]``, or the narrow one, rows ``[x | u | w | road]``,
columns ``[x⁺ | linear measurement]``), the saturation of the forces, the road at each plant
step (with unilateral tyres the effective road of physics/tyre_contact), and the output row
of the last step. A base controller with a compiled law (Contract 2's ``run_linear_loop``,
:mod:`baselines.loop_kernel`) drives the same helpers and calls its law between them;
:func:`run_plant` drives them with zero base force (no base controller, or the passive
suspension).

Layout: a block's data are arrays (rows, width), truck last. Trucks that share one map run
in blocks of :data:`WIDTH` from :data:`BLOCKS_FROM` trucks on: each plant step of a block is
one BLAS product with the map transposed (:func:`block_maps`, numba's ``np.dot``), the
saturation, the road and the law loops over the block's trucks. With fewer trucks, or a map
per truck, every truck is a block of width 1: its plant steps are matrix-vector products
(BLAS, the map transposed once per call, or per truck with a map per truck), its output
row a loop over the map's rows. Parts over threads hold whole blocks, so the threaded
version gives the bits of one thread; blocks of one and of WIDTH agree to rounding (BLAS
sums in its own order; tests/test_loop_kernels.py). With sensor errors the loops also read
the sensors at every plant instant (:func:`truck_env.core.sensor_chain.sense_block`).
"""

from __future__ import annotations

import numba
import numpy as np

from ..physics.params import N_WHEELS
from ..physics.plant import N_BODY
from ..physics.sensors import I_ATTITUDE, N_LINEAR, N_MEAS
from .parts import PARALLEL_FROM, PARALLEL_FROM_PER_TRUCK, run_split
from .sensor_chain import NO_SENSORS, LoopSensors, SensorArgs, sense_block, sense_last

WIDTH = 64
"""Trucks per block (measured with MADRC, one thread, the law loop per control step: at
N = 4096 5.66 / 4.70 / 4.28 / 4.20 ms in blocks of 16 / 32 / 64 / 128, at 40 trucks 0.09 /
0.10 / 0.09 / 0.16 ms: wider blocks amortise the BLAS call; fewer trucks than WIDTH make
one block of their number)."""
BLOCKS_FROM = 4
"""Trucks sharing one map from which they run in blocks of min(WIDTH, N) (measured with
MADRC, one thread, the law loop per control step: at 4 trucks 0.03 ms in blocks of one, 0.02
in one block of 4; at 8 0.06 against 0.03; at 16 0.14 against 0.04)."""
_ATT = I_ATTITUDE.start
N_ATTITUDE = I_ATTITUDE.stop - I_ATTITUDE.start
"""Linear-measurement columns a plant step advances for a law with exact sensors: the
attitude, which leads the linear measurement (tests/test_loop_kernels.py)."""


def parallel_from(wp: np.ndarray) -> int:
    """Trucks from which the loops split over threads for the plant map(s) ``wp``."""
    return PARALLEL_FROM if wp.shape[0] == 1 else PARALLEL_FROM_PER_TRUCK


def block_width(n: int, n_maps: int) -> int:
    """Trucks per block for n trucks and n_maps plant maps (1 shared or one per truck): at
    most WIDTH, as even as the blocks can be (65 trucks: two blocks of 33, not 64 + 1)."""
    if n_maps != 1 or n < BLOCKS_FROM:
        return 1
    n_blocks = -(-n // WIDTH)
    return -(-n // n_blocks)


@numba.njit(cache=True, inline="always")
def _row_into(m: np.ndarray, b: int, col0: int, n_col: int, acc: np.ndarray, a0: int,
              vb: float) -> None:
    """acc[a0 + a] += m[b, col0 + a]·vb for a < n_col: one input row of one truck, ``acc``
    1-D (a loop over a contiguous map row, which vectorises)."""
    for a in range(n_col):
        acc[a0 + a] += m[b, col0 + a] * vb


@numba.njit(cache=True)
def load(i0: int, nb: int, x: np.ndarray, meas: np.ndarray, r: np.ndarray, w: np.ndarray,
         tail: np.ndarray, rows: np.ndarray, act0: int, inp: np.ndarray, rb: np.ndarray,
         yb: np.ndarray) -> None:
    """Trucks i0 … i0+nb−1 into a block: state, applied forces (from ``meas`` column act0),
    jet input and tail into the map's input rows ``inp``, the residual into ``rb``, the
    attitude reading into ``yb``."""
    s = x.shape[1]
    ru, rw, rr = rows[0], rows[1], rows[2]
    n_tail = inp.shape[0] - rr - N_WHEELS  # 0 in the narrow map
    for t in range(nb):
        i = i0 + t
        for a in range(s):
            inp[a, t] = x[i, a]
        for a in range(N_WHEELS):
            inp[ru + a, t] = meas[i, act0 + a]
            rb[a, t] = r[i, a]
        for a in range(3):
            inp[rw + a, t] = w[i, a]
            yb[a, t] = meas[i, _ATT + a]
        for a in range(n_tail):
            inp[rr + N_WHEELS + a, t] = tail[i, a]


@numba.njit(cache=True)
def linear_road(z0: np.ndarray, z1: np.ndarray, n_sub: int, road: np.ndarray) -> None:
    """``road`` (N, 6·n_sub) [m]: plant step j's road (1 − j/n)·z0 + (j/n)·z1 between the
    control-step boundary samples z0, z1 (N, 6) (``road_sampling="control_linear"``)."""
    for i in range(z0.shape[0]):
        for j in range(n_sub):
            wj = j / n_sub
            for a in range(N_WHEELS):
                road[i, N_WHEELS * j + a] = (1.0 - wj) * z0[i, a] + wj * z1[i, a]


@numba.njit(cache=True)
def drive(j: int, i0: int, nb: int, fb: np.ndarray, rb: np.ndarray, lim: float,
          road: np.ndarray, reach: np.ndarray, rows: np.ndarray, inp: np.ndarray) -> None:
    """Plant step j's inputs: u = sat(base ``fb`` + residual ``rb``) and the road (with
    unilateral tyres, ``reach`` not empty: max(z_r, z_w − δ0), the road at which a lifted
    wheel's linear tyre carries nothing, physics.tyre_contact.effective_road_m)."""
    ru, rr = rows[0], rows[2]
    unilateral = reach.shape[0] > 0
    for a in range(N_WHEELS):
        for t in range(nb):
            v = fb[a, t] + rb[a, t]
            inp[ru + a, t] = lim if v > lim else (-lim if v < -lim else v)
        for t in range(nb):
            v = road[i0 + t, N_WHEELS * j + a]
            if unilateral:
                v = max(v, inp[N_BODY + a, t] - reach[i0 + t, a])
            inp[rr + a, t] = v


@numba.njit(cache=True)
def advance(adv: np.ndarray, s: int, nb: int, inp: np.ndarray, nxt: np.ndarray,
            yb: np.ndarray) -> None:
    """One intermediate plant step: x⁺ and the attitude reading from the rows of x, u, w and
    road (the base and tail rows feed only the output row) by one BLAS product with ``adv``
    (:func:`advance_map`); a block of one truck as a matrix-vector product."""
    if inp.shape[1] == 1:  # one truck: 1-D views (2.3x faster than loops over the map)
        np.dot(adv, inp.ravel(), nxt.ravel())
    else:
        # every column of the block; those past nb hold an earlier block's leftovers (perhaps
        # not finite), harmless: each column of the product depends on its own column only
        np.dot(adv, inp, nxt)
    for a in range(s):
        for t in range(nb):
            inp[a, t] = nxt[a, t]
    for a in range(3):
        for t in range(nb):
            yb[a, t] = nxt[s + a, t]


@numba.njit(cache=True)
def finish(i0: int, nb: int, m: np.ndarray, fin: np.ndarray, rows: np.ndarray,
           fb: np.ndarray, inp: np.ndarray, res: np.ndarray, out: np.ndarray,
           fed: np.ndarray) -> None:
    """The last plant step's output row, every input row in order (the wide map's base rows
    get the last forces ``fb``; a block wider than one truck by one BLAS product with
    ``fin``, :func:`block_maps`), into ``out``; with unilateral tyres (``fed`` not empty) the
    road fed last into ``fed``."""
    ru, rw, rr = rows[0], rows[1], rows[2]
    n_base = rw - ru - N_WHEELS  # 6 in the wide map, 0 in the narrow one
    assert n_base == 0 or n_base == N_WHEELS  # fb has 6 rows (numba checks no bounds)
    for a in range(n_base):
        for t in range(nb):
            inp[ru + N_WHEELS + a, t] = fb[a, t]
    n_out = m.shape[1]
    if inp.shape[1] == 1:  # one truck: 1-D views, as in advance
        flat, v = res.ravel(), inp.ravel()
        flat[:] = 0.0
        for b in range(m.shape[0]):
            _row_into(m, b, 0, n_out, flat, 0, v[b])
    else:
        np.dot(fin, inp, res)
    # zero again: the next block's advance multiplies these rows by the map's zeros, and a
    # non-finite force times zero would reach that block's trucks
    for a in range(n_base):
        for t in range(nb):
            inp[ru + N_WHEELS + a, t] = 0.0
    for t in range(nb):
        for a in range(n_out):
            out[i0 + t, a] = res[a, t]
        if fed.shape[0] > 0:
            for a in range(N_WHEELS):
                fed[i0 + t, a] = inp[rr + a, t]


@numba.njit(cache=True)
def block_arrays(wp: np.ndarray, s: int, width: int, n_lin: int = N_ATTITUDE
                 ) -> tuple[np.ndarray, ...]:
    """A block's arrays for ``width`` trucks, C-contiguous (a block of one truck's ravel()
    is then a view): the map's input, x⁺ with the first ``n_lin`` columns of the linear
    measurement (the attitude; all 19 for sensors), the output row, the attitude reading,
    the residual and the base force (zero)."""
    if wp.shape[0] > 1 and width != 1:
        raise ValueError("a map per truck needs blocks of one truck (block_width)")
    return (np.zeros((wp.shape[1], width)), np.empty((s + n_lin, width)),
            np.empty((wp.shape[2], width)), np.empty((3, width)),
            np.empty((N_WHEELS, width)), np.zeros((N_WHEELS, width)))


@numba.njit(cache=True)
def advance_map(m: np.ndarray, rows: np.ndarray, s: int, adv: np.ndarray) -> None:
    """``adv`` (s + n_lin, n_in): the map ``m`` transposed for :func:`advance`, C-contiguous,
    the columns a plant step advances (x⁺ and the linear measurement's first n_lin, which
    begin with the attitude); the rows advance skips (the wide map's base and tail rows)
    zero."""
    ru, rw, rr = rows[0], rows[1], rows[2]
    for b in range(m.shape[0]):
        used = b < ru + N_WHEELS or rw <= b < rr + N_WHEELS
        for a in range(adv.shape[0]):
            adv[a, b] = m[b, a] if used else 0.0


@numba.njit(cache=True)
def block_maps(wp: np.ndarray, rows: np.ndarray, s: int, width: int, n_lin: int = N_ATTITUDE
               ) -> tuple[np.ndarray, np.ndarray]:
    """The maps of the first truck for BLAS: :func:`advance_map` (with a map per truck the
    loops redo it per truck) and, for blocks wider than one truck (one shared map), the
    whole map transposed (n_out, n_in), C-contiguous (empty for blocks of one: :func:`finish`
    loops over the map's rows, as cheap as a product after a transpose per truck)."""
    m = wp[0]
    adv = np.empty((s + n_lin, m.shape[0]))
    advance_map(m, rows, s, adv)
    if width == 1:
        return adv, np.zeros((0, 0))
    return adv, np.ascontiguousarray(m.T)


@numba.njit(cache=True, inline="always")
def _plant_blocks(i0: int, i1: int, width: int, x: np.ndarray, meas: np.ndarray,
                  r: np.ndarray, w: np.ndarray, road: np.ndarray, wp: np.ndarray,
                  rows: np.ndarray, n_sub: int, lim: float, act0: int, tail: np.ndarray,
                  out: np.ndarray, reach: np.ndarray, fed: np.ndarray, sens: SensorArgs,
                  head0: int) -> None:
    """:func:`_plant_range`'s loop over the blocks (inlined into it twice); with sensors
    (``sens`` not empty) each plant instant's reading into the chain, the last into its
    ``seen`` output (:func:`truck_env.core.sensor_chain.sense_block`)."""
    noise, bias, std, line, delay, q, _, sig_now = sens
    sensing = noise.shape[0] > 0
    s = x.shape[1]
    n_lin = N_LINEAR if sensing else N_ATTITUDE  # sensors read the whole linear measurement
    inp, nxt, res, yb, rb, fb = block_arrays(wp, s, width, n_lin)
    adv, fin = block_maps(wp, rows, s, width, n_lin)
    reading = np.empty((N_MEAS, width))
    for j0 in range(i0, i1, width):
        nb = 1 if width == 1 else min(width, i1 - j0)  # a constant in the copy for width 1
        m = wp[j0] if wp.shape[0] > 1 else wp[0]
        if wp.shape[0] > 1:  # a map per truck (blocks of one)
            advance_map(m, rows, s, adv)
        load(j0, nb, x, meas, r, w, tail, rows, act0, inp, rb, yb)
        for j in range(n_sub):
            drive(j, j0, nb, fb, rb, lim, road, reach, rows, inp)
            if j < n_sub - 1:
                advance(adv, s, nb, inp, nxt, yb)
                if sensing:  # plant instant j + 1, its applied forces in inp's row rows[3]
                    sense_block(j0, nb, nxt, s, inp, rows[3], sig_now, noise[j], bias, std,
                                line, (head0 + j + 1) % line.shape[1], delay, q, reading)
        finish(j0, nb, m, fin, rows, fb, inp, res, out, fed)
        if sensing:  # the last instant, from the output row
            sense_last(j0, nb, res, inp, s, rows, tail, sens, head0, reading)


@numba.njit(cache=True, nogil=True)
def _plant_range(i0: int, i1: int, width: int, x: np.ndarray, meas: np.ndarray,
                 r: np.ndarray, w: np.ndarray, road: np.ndarray, wp: np.ndarray,
                 rows: np.ndarray, n_sub: int, lim: float, act0: int, tail: np.ndarray,
                 out: np.ndarray, reach: np.ndarray, fed: np.ndarray, noise: np.ndarray,
                 bias: np.ndarray, std: np.ndarray, line: np.ndarray, delay: np.ndarray,
                 q: np.ndarray, seen: np.ndarray, sig_now: np.ndarray, head0: int) -> None:
    """:func:`run_plant` for trucks i0 … i1−1, blocks of ``width``; blocks of one in a copy
    of the loop compiled for that width (as ``baselines.loop_kernel._law_range``). The
    sensor arrays come flat (the fields of :class:`SensorArgs`, rebuilt here): numba types
    a named tuple argument in Python, ~1.9 µs a call against ~0.8 µs for its 8 arrays."""
    sens = SensorArgs(noise, bias, std, line, delay, q, seen, sig_now)
    if width == 1:
        _plant_blocks(i0, i1, 1, x, meas, r, w, road, wp, rows, n_sub, lim, act0, tail, out,
                      reach, fed, sens, head0)
    else:
        _plant_blocks(i0, i1, width, x, meas, r, w, road, wp, rows, n_sub, lim, act0, tail,
                      out, reach, fed, sens, head0)


def run_plant(x: np.ndarray, meas: np.ndarray, r: np.ndarray, w: np.ndarray,
              road: np.ndarray, wp: np.ndarray, rows: np.ndarray, n_sub: int, lim: float,
              act0: int, tail: np.ndarray, out: np.ndarray, reach: np.ndarray,
              fed: np.ndarray, sensing: LoopSensors | None = None) -> None:
    """One control step of every truck with zero base force: n_sub plant steps, the forces
    the residual ``r`` (N, 6) [N] saturated at ±``lim``.

    ``x`` (N, s) the plant state; ``meas`` (N, ·) the reading (the applied forces from
    column ``act0``); ``w`` (N, 3) the held jet input; ``road`` (N, 6·n_sub) the road at each
    plant step [m]; ``tail`` (N, 7) [sig | 1] at the step's end; ``wp`` (K, n_in, n_out) the
    plant map (module docstring; K = 1 shared or K = N per truck), ``rows`` its first rows of
    u, w and road (and the applied forces' row, which a law and the sensors read);
    ``reach`` (N, 6)
    the static tyre deflections δ0 [m] with unilateral tyres (the road fed last into
    ``fed`` (N, 6)) or empty. Writes each truck's output row to ``out``. ``sensing``
    (:meth:`truck_env.core.sensor_chain.SensorChain.loop_args`): the loop also reads the
    sensors at each plant instant (for the chain's delay line and the last reading)."""
    n = x.shape[0]
    sens, head0 = NO_SENSORS if sensing is None else sensing
    width = block_width(n, wp.shape[0])
    run_split(_plant_range, n, width, x, meas, r, w, road, wp, rows, n_sub, lim, act0, tail,
              out, reach, fed, *sens, head0, block=width, parallel_from=parallel_from(wp))
