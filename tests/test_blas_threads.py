"""Results do not depend on the BLAS thread count (truck_env.core.blas, issue 13 part 9).

The same episodes run in two fresh processes, one with ``OPENBLAS_NUM_THREADS=1`` and one
with ``=2``: the vector env (``blas_threads=1``, the default, which also covers its
construction and scipy's OpenBLAS) and the single env must give the same observations bit
for bit. The single env runs its refill's products (its only ones above OpenBLAS's
threading threshold) on one BLAS thread, whose workers would otherwise spin after each
refill (a second core busy for nothing).
"""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import numpy as np

SCRIPT = """
import sys
import numpy as np
from truck_env.env import FireTruckAttitudeEnv
from truck_env.vector_env import FireTruckAttitudeVectorEnv

out = {}
cases = {
    "vec_long_step": dict(num_envs=64, control_dt_s=0.1,
                          scenario_kwargs={"duration_s": 2.0}),
    "vec_madrc_dr": dict(num_envs=16, base_controller="madrc", randomization={},
                         scenario_kwargs={"duration_s": 0.5}),
    # a shared map: the compiled loop's BLAS products per block (the wide map's last one
    # is above OpenBLAS's threading threshold)
    "vec_unilateral_blocks": dict(num_envs=64, tyre_contact="unilateral",
                                  scenario_kwargs={"duration_s": 0.5}),
}
for name, kw in cases.items():
    env = FireTruckAttitudeVectorEnv(**kw)
    rng = np.random.default_rng(0)
    obs, _ = env.reset(seed=0)
    rows = [obs]
    for _ in range(12):
        obs, *_ = env.step(rng.uniform(-1, 1, env.action_space.shape))
        rows.append(obs)
    out[name] = np.array(rows)
for name, base in (("single_madrc", "madrc"), ("single_none", None)):
    env = FireTruckAttitudeEnv(base_controller=base, scenario="paper_sine")
    rng = np.random.default_rng(1)
    obs, _ = env.reset(seed=0)
    rows = [obs]
    for _ in range(150):
        obs, *_ = env.step(rng.uniform(-1, 1, 6))
        rows.append(obs)
    out[name] = np.array(rows)
np.savez(sys.argv[1], **out)
"""


def _run(tmp_path: Path, threads: int) -> dict[str, np.ndarray]:
    path = tmp_path / f"threads{threads}.npz"
    env = dict(os.environ, OPENBLAS_NUM_THREADS=str(threads), OMP_NUM_THREADS=str(threads))
    root = Path(__file__).resolve().parents[1]
    subprocess.run([sys.executable, "-c", SCRIPT, str(path)], check=True, env=env, cwd=root,
                   timeout=600)
    with np.load(path) as data:
        return {k: data[k] for k in data.files}


def test_observations_do_not_depend_on_the_blas_thread_count(tmp_path: Path) -> None:
    one, two = _run(tmp_path, 1), _run(tmp_path, 2)
    for name in ("vec_long_step", "vec_madrc_dr", "vec_unilateral_blocks", "single_madrc",
                 "single_none"):
        np.testing.assert_array_equal(one[name], two[name], err_msg=name)


def test_the_single_envs_refill_products_run_on_one_blas_thread(monkeypatch) -> None:
    """Every product of the single env's refill (OneTruck.prefold) sees one BLAS thread."""
    import pytest

    from truck_env.core import blas
    from truck_env.env import FireTruckAttitudeEnv

    libs = blas._openblas()
    if not libs:
        pytest.skip("no OpenBLAS found to limit")
    env = FireTruckAttitudeEnv(scenario="paper_sine", chunk_steps=8)
    env.reset(seed=0)
    seen: list[int] = []
    matmul = np.matmul

    def counting(*args: object, **kwargs: object) -> object:
        seen.append(max(get() for _, get in libs))
        return matmul(*args, **kwargs)

    monkeypatch.setattr(np, "matmul", counting)
    for _ in range(20):  # past two refills of 8 steps
        env.step(np.zeros(6, dtype=np.float32))
    assert seen and set(seen) == {1}
