"""The compiled control step of issue 15's kernel measurement (experiments.kernel_proto)
computes what the env computes: one step from the env's own state gives the env's next output
row and reward terms (relative 1e-9, the issue's tolerance), so the speeds that
``experiments.bench_kernel`` prints compare the same work."""

from __future__ import annotations

import pytest

from experiments.bench_kernel import TOLERANCE, make_case, parity
from experiments.kernel_proto import steps_blocked, steps_serial


@pytest.mark.slow  # compiling the two kernels takes ~20 s
@pytest.mark.parametrize("n_envs, kernel", [(1, steps_serial), (130, steps_blocked)])
@pytest.mark.parametrize("base", [None, "madrc"])
def test_compiled_step_equals_the_env_step(n_envs: int, kernel: object, base: str | None
                                           ) -> None:
    case = make_case(n_envs, base, warm_steps=5)
    for _ in range(3):  # three consecutive steps, each from the env's state
        assert parity(case, kernel) < TOLERANCE
