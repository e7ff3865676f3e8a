"""Regression: every controller's forces on a fixed synthetic measurement sequence.

The pinned numbers are the outputs of the straightforward implementation (commit ef9b783,
before the speed work on ``compute``), so that optimising the hot path cannot change results
beyond floating-point reassociation (≤ 1e-12 relative). The sequence exercises every branch:
observer start after reset, fal inside and outside its zones, a large static offset, pose
changes (the pose caches) and a masked reset mid-sequence. It is built from closed-form
signals (no random generator, no plant) so that it only depends on the controller code and
the design quantities it takes from :mod:`truck_env` (B, H, the LQR gain).
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from conftest import tuned

import baselines
from baselines.adrc import _channel_constants, adrc_step, observer_start
from baselines.adrc_floats import float_constants, float_step
from baselines.base import BLAS_SERIAL_MNK, PoseCache, matmul_rows
from baselines.fal import fal, fal_float
from truck_env.physics.params import BoomParams, TruckParams
from truck_env.physics.sensors import (
    I_ACTUATOR,
    I_ATTITUDE,
    I_FLOW,
    I_JET_FORCE,
    I_POSE,
    I_RATES,
    I_STROKE,
    I_STROKE_RATE,
    I_VERT_ACC,
    N_MEAS,
)

DT_S = 1e-3
MEASUREMENT_ONLY = tuple(n for n in baselines.CONTROLLERS
                         if n not in baselines.PREVIEW_CONTROLLERS)
"""Controllers that run on the measurements alone (preview-LQR has tests of its own)."""
N_STEPS = 30
N_TRUCKS = 3
RESET_STEP = 15
"""Truck 1 is reset (mask) just before this step."""
PINNED_PARAMS = TruckParams(boom=BoomParams(geometry="rear_hinge"))
"""The truck the pins were made with (the jet geometry of commit ef9b783; the controllers take
B, H and the LQR gain from it); the ADRC family with the gains of then (conftest.tuned)."""
NOMINAL_POSE = (1.48, 0.0, 0.35, 0.78)
"""Boom/monitor angles [rad] the sequence varies around."""


def synthetic_meas(k: int) -> np.ndarray:
    """Measurement matrix (N_TRUCKS, N_MEAS) at step ``k`` [SI]: sines of several periods.

    Truck 0 sits at a large roll offset (outside every fal zone), truck 1 near the zones'
    edges, truck 2 jumps between small and large errors; the pose changes every 7 steps.
    """
    m = np.zeros((N_TRUCKS, N_MEAS))
    for i in range(N_TRUCKS):
        def s(c: int, period: float, i: int = i) -> float:
            return math.sin(2 * math.pi * k / period + 1.3 * i + 0.7 * c)

        att_scale = (2e-3, 1.5e-3, 1e-3) if i != 2 or k % 4 else (3e-2, 2e-2, 2e-2)
        m[i, I_ATTITUDE] = [att_scale[c] * s(c, 11.0 + c) for c in range(3)]
        if i == 0:
            m[i, I_ATTITUDE.start + 2] += 0.06  # ≈ 3.4° static roll under the jet
        m[i, I_RATES] = [2e-2 * s(3 + c, 7.0 + c) for c in range(3)]
        m[i, I_VERT_ACC] = 0.5 * s(6, 5.0)
        m[i, I_STROKE] = [1e-2 * s(7 + c, 9.0 + c) for c in range(6)]
        m[i, I_STROKE_RATE] = [0.1 * s(13 + c, 6.0 + c) for c in range(6)]
        m[i, I_ACTUATOR] = [8e3 * s(19 + c, 13.0 + c) for c in range(6)]
        m[i, I_JET_FORCE] = 4600.0 * (1.0 + 0.3 * s(25, 17.0)) * (i != 2 or k > 5)
        m[i, I_FLOW] = 60.0 * (1.0 + 0.3 * s(25, 17.0))
        step = k // 7
        m[i, I_POSE] = [a + 0.05 * math.sin(step + 0.9 * i + c)
                        for c, a in enumerate(NOMINAL_POSE)]
    return m


def run(name: str, n_trucks: int = N_TRUCKS, truck: int | None = None) -> np.ndarray:
    """Forces (N_STEPS, n_trucks, 6) [N] of controller ``name`` on the sequence.

    ``truck`` given: a single-truck controller (n_envs = 1) on that truck's column.
    """
    ctrl = baselines.make_controller(name, PINNED_PARAMS, DT_S, n_trucks, **tuned(name))
    out = np.empty((N_STEPS, n_trucks, 6))
    for k in range(N_STEPS):
        if k == RESET_STEP:
            mask = np.arange(N_TRUCKS) == 1
            if truck is None:
                ctrl.reset(mask)
            elif mask[truck]:
                ctrl.reset()
        meas = synthetic_meas(k)
        meas = meas if truck is None else meas[truck:truck + 1].copy()
        out[k] = ctrl.compute(meas)
    return out


def weights() -> np.ndarray:
    """Fixed irregular weights (N_STEPS, N_TRUCKS, 6) for a signed checksum of the forces."""
    k, i, j = np.meshgrid(np.arange(N_STEPS), np.arange(N_TRUCKS), np.arange(6),
                          indexing="ij")
    return np.cos(0.7 * k + 3.1 * i + 1.9 * j)


PINNED: dict[str, tuple[list[float], float, float]] = {
    "passive": ([0.0, 0.0, 0.0, 0.0, 0.0, 0.0], 0.0, 0.0),
    "adrc": ([1821.2209336630856, 14204.62364069004, -6092.495623247613, 6290.907083779342,
              -8870.715265567327, 3512.687441459629], 5732290.324505596, -24889.47845546272),
    "madrc": ([-4215.388405338474, 16902.259139733655, -9911.343860672543, 11206.303684399583,
               -11910.987797119611, 9206.659747952515], 7027067.442333823, -72357.93873333897),
    "conventional": ([1956.8717149055162, 14340.274421932472, -5959.732335989962,
                      6423.670371036994, -8738.96567300646, 3644.437034020495],
                     5241638.7092420105, -26989.040185589936),
    "ladrc": ([-14808.911835138886, 36846.52050474849, -24382.82780796399, 27272.60453192339,
               -27743.883415445147, 23911.548924442235], 26210588.54947891, 26206.716764955112),
    "lmadrc": ([-19574.188350299137, 39146.6040464066, -27517.834242101904, 31202.958154603835,
                -30306.560991351813, 28414.231405353927], 27249246.835434794,
               -14393.835420597374),
    "lqr": ([-122329.20999770425, 149397.94622820697, -132468.65338434186, 138999.89155810137,
             -135860.24719452427, 135475.51979261907], 31411264.14472031, -235936.8852996582),
    "lqr_ff": ([-136502.01013874545, 154008.4399833336, -140190.1822314194, 150061.65660719166,
                -141316.9680341465, 148802.09284916468], 33729739.398422584,
               -275724.3789480211),
}
"""Per controller: forces of truck 0 at the last step [N], Σ|U| and Σ w·U over the run [N]."""


@pytest.mark.parametrize("name", MEASUREMENT_ONLY)
def test_forces_match_pinned_reference(name: str) -> None:
    """Batched (3 trucks) forces equal the pinned outputs of the reference implementation."""
    u = run(name)
    last, total_abs, checksum = PINNED[name]
    scale = max(abs(total_abs), 1.0)
    # 1e-9, not 1e-12: LQR's products go through BLAS, whose summation order depends on its
    # thread count (OPENBLAS_NUM_THREADS=1 moves them by 1.5e-10 relative, measured)
    rtol = 1e-9
    np.testing.assert_allclose(u[-1, 0], last, rtol=rtol, atol=rtol * max(map(abs, last)))
    assert np.abs(u).sum() == pytest.approx(total_abs, rel=rtol, abs=rtol)
    assert (weights() * u).sum() == pytest.approx(checksum, rel=0, abs=rtol * scale)


@pytest.mark.parametrize("name", MEASUREMENT_ONLY)
def test_single_truck_path_equals_batched_path(name: str) -> None:
    """The n_envs = 1 fast path and the batched path give the same forces (≤ 1e-12 rel.)."""
    batched = run(name)
    for i in range(N_TRUCKS):
        single = run(name, 1, truck=i)[:, 0]
        scale = np.abs(batched[:, i]).max()
        np.testing.assert_allclose(single, batched[:, i], rtol=1e-12, atol=1e-12 * scale)


# ------------------------------------------------------------ the pieces of the fast paths


def test_float_step_equals_adrc_step_for_any_matrices() -> None:
    """The float step (eqs 31, 33–35) = adrc_step/observer_start on floats, also for an
    asymmetric B and T (the left/right pair decomposition is exact for any matrices)."""
    rng = np.random.default_rng(7)
    b, t = rng.normal(size=(3, 6)) * 1e-4, rng.normal(size=(6, 3)) * 1e3
    b[1, 2] = 0.0  # an exact zero entry
    g = baselines.NonlinearADRCGains(eso_fal_exponent=0.3, rate_fal_exponent=0.6)
    k = _channel_constants(g)
    ch = [tuple(float(np.broadcast_to(c, 3)[i]) for c in k) for i in range(3)]
    consts = float_constants(b, t, ch, DT_S)
    z, out = [0.0] * 9, np.zeros((1, 6))
    ref = np.zeros((3, 3))  # (z1/z2/z3, channel)
    for n in range(40):
        v = synthetic_meas(n)[2].tolist()
        d = [1e-2 * math.cos(n + c) for c in range(3)]
        float_step(consts, v, z, *d, n == 0, out)
        y, rate = np.array(v[I_ATTITUDE]), np.array(v[I_RATES])
        s_app = b @ np.array(v[I_ACTUATOR])
        if n == 0:
            ref[:] = observer_start(y, rate, s_app, np.array(d))
        s = np.empty(3)
        for i in range(3):
            *ref[:, i], s[i] = adrc_step(*ref[:, i], y[i], s_app[i], d[i], DT_S, ch[i],
                                         fal_float)
        scale = np.abs(t @ s).max()
        np.testing.assert_allclose(out[0], t @ s, rtol=1e-12, atol=1e-12 * scale)
        np.testing.assert_allclose(np.reshape(z, (3, 3)).T, ref, rtol=1e-12, atol=1e-15)


@pytest.mark.parametrize("tau", [0.25, 0.3, 0.5, 0.75, 1.0])
def test_fal_into_buffer_equals_fal(tau: float) -> None:
    """fal(e, τ, δ, out=buf) gives the same bits as fal(e, τ, δ) and leaves e untouched."""
    e = np.linspace(-3e-3, 3e-3, 3 * 101).reshape(3, 101)
    delta = np.broadcast_to(np.array([[1e-3], [2e-4], [5e-3]]), e.shape).copy()
    e0, buf = e.copy(), np.empty_like(e)
    res = fal(e, tau, delta, out=buf)
    assert res is buf
    np.testing.assert_array_equal(res, fal(e, tau, delta))
    np.testing.assert_array_equal(e, e0)


def test_blocked_matmul_equals_matmul() -> None:
    """matmul_rows splits into row blocks below the BLAS threading threshold, same result,
    also into the transpose of a C-contiguous buffer."""
    rng = np.random.default_rng(3)
    a, b = rng.normal(size=(5000, 31)), rng.normal(size=(31, 6))
    assert BLAS_SERIAL_MNK < 5000 * 31 * 6  # really split
    np.testing.assert_allclose(matmul_rows(a, b), a @ b, rtol=1e-13, atol=1e-13)
    out_t = np.empty((6, 5000))
    matmul_rows(a, b, out=out_t.T)
    np.testing.assert_allclose(out_t.T, a @ b, rtol=1e-13, atol=1e-13)


def test_pose_cache_sees_a_single_changed_pose() -> None:
    """The batched pose cache recomputes when one angle of one truck changes, not otherwise."""
    calls = []
    cache = PoseCache(lambda pose: calls.append(pose.copy()) or pose.sum(axis=1))
    meas = np.tile(np.r_[np.zeros(27), NOMINAL_POSE], (50, 1))
    pose = meas[:, I_POSE]
    first = cache(pose)
    assert cache(pose) is first and len(calls) == 1
    meas[37, I_POSE.start + 2] += 1e-12
    assert cache(meas[:, I_POSE])[37] == pytest.approx(first[37] + 1e-12) and len(calls) == 2
    cache(meas[:, I_POSE].copy())
    assert len(calls) == 2


def test_single_truck_output_buffer_is_reused_batched_is_fresh() -> None:
    """Contract of compute's return value (see ADRCController.compute)."""
    one = baselines.make_controller("madrc", PINNED_PARAMS, DT_S, 1, **tuned("madrc"))
    m = synthetic_meas(0)
    first = one.compute(m[:1])
    kept = first.copy()
    second = one.compute(synthetic_meas(1)[:1])
    assert second is first and not np.array_equal(second, kept)
    many = baselines.make_controller("madrc", PINNED_PARAMS, DT_S, 3, **tuned("madrc"))
    assert many.compute(m) is not many.compute(m)
