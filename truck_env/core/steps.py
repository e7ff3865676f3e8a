"""Bounds on the time grid and on the chunk of precomputed inputs (sizes, not physics).

* :func:`plant_steps_per_control`: a control step is a whole number n of plant steps,
  1 <= n <= :data:`truck_env.physics.plant.MAX_PLANT_STEPS`; building the maps, folding them and the
  single env's per-plant-step buffers all grow with n (at n = 10,000 one make took 10.8 s).
* The chunk: inputs of ``chunk_steps`` control steps are precomputed for all trucks at once
  (:mod:`truck_env.core.refill`); :func:`chunk_steps_for` picks or checks that length against
  :data:`MAX_CHUNK_BYTES`, so that a large ``chunk_steps`` or ``num_envs`` is refused with an
  error before anything is allocated.
"""

from __future__ import annotations

import math

from ..physics.plant import MAX_PLANT_STEPS
from ..physics.validation import _check_range

MAX_CHUNK_STEPS = 1_000_000
"""Largest ``chunk_steps`` accepted at all (the memory bound below usually binds first)."""
MAX_CHUNK_BYTES = 2**30
"""Memory budget of one chunk [bytes] (1 GiB): its buffers, counted twice for the refill's
temporaries."""
CHUNK_BUDGET = 200_000
"""Truck-steps of inputs precomputed per refill with the automatic chunk size."""


def plant_steps_per_control(control_dt_s: float, plant_dt_s: float) -> int:
    """n = control_dt / plant_dt, a whole number in [1, MAX_PLANT_STEPS] (else ValueError)."""
    _check_range("", "control_dt_s", control_dt_s, 0.0, 1.0, lo_open=True)
    ratio = control_dt_s / plant_dt_s
    if not ratio <= MAX_PLANT_STEPS + 0.5:
        raise ValueError(f"control_dt_s = {control_dt_s!r} s is {ratio:.4g} plant steps of "
                         f"plant_dt_s = {plant_dt_s!r} s; allowed at most {MAX_PLANT_STEPS} "
                         "plant steps per control step (raise plant_dt_s or lower "
                         "control_dt_s)")
    n = round(ratio)
    if n < 1 or not math.isclose(n * plant_dt_s, control_dt_s, rel_tol=1e-9, abs_tol=1e-15):
        raise ValueError(f"control_dt_s = {control_dt_s!r} is not a whole number of plant steps "
                         f"(plant_dt_s = {plant_dt_s!r}); allowed: k·plant_dt_s, "
                         f"1 <= k <= {MAX_PLANT_STEPS}")
    return n


def auto_chunk_steps(n_envs: int) -> int:
    """Default chunk length [control steps]: 1000 for one truck (one refill per 10 s episode:
    a refill costs ~0.3 ms of fixed overhead), else CHUNK_BUDGET / N within [10, 200], so that
    a reset (which fills the rest of the chunk) stays cheap and the buffers ~120 MB at
    N = 4096."""
    if n_envs == 1:  # the single env: one refill per default episode
        return 1000
    return max(10, min(200, CHUNK_BUDGET // n_envs))


def chunk_steps_for(chunk_steps: int | None, n_envs: int, floats_per_truck_step: int) -> int:
    """The chunk length: ``chunk_steps`` checked against :data:`MAX_CHUNK_BYTES`, or (None) the
    automatic length, shortened to fit; ValueError naming ``chunk_steps`` or ``num_envs``."""
    per_step = 2 * 8 * n_envs * floats_per_truck_step  # float64, twice (module docstring)
    fits = MAX_CHUNK_BYTES // per_step
    if chunk_steps is None:
        if fits < 1:
            raise ValueError(f"num_envs = {n_envs} trucks need {per_step / 2**20:.1f} MiB of "
                             "precomputed inputs per control step; the chunk budget of "
                             f"{MAX_CHUNK_BYTES / 2**30:g} GiB "
                             "(truck_env.core.steps.MAX_CHUNK_BYTES) allows at most "
                             f"{MAX_CHUNK_BYTES // (per_step // n_envs)} trucks")
        return int(min(auto_chunk_steps(n_envs), fits))
    if chunk_steps > fits:
        raise ValueError(f"chunk_steps = {chunk_steps} needs {chunk_steps * per_step / 2**30:.2f} "
                         f"GiB for {n_envs} truck(s); allowed at most {max(fits, 0)} control "
                         f"steps (the chunk budget of {MAX_CHUNK_BYTES / 2**30:g} GiB, "
                         "truck_env.core.steps.MAX_CHUNK_BYTES)")
    return chunk_steps


__all__ = ["CHUNK_BUDGET", "MAX_CHUNK_BYTES", "MAX_CHUNK_STEPS", "auto_chunk_steps",
           "chunk_steps_for", "plant_steps_per_control"]
