"""Shared fixtures: default parameters and the paper's equations of motion exactly as printed."""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from truck_env.physics.params import TruckParams, table1_params

ADRC_FAMILY = ("adrc", "madrc", "conventional", "ladrc", "lmadrc")
_COMPILED = ("truck_env", "baselines")
"""The packages with numba-compiled functions (cached in their ``__pycache__``)."""


def pytest_configure(config: pytest.Config) -> None:
    """Drop numba's cached machine code older than the newest source of the compiled
    packages. numba keys a cache on its function's own file only: after an edit of
    ``truck_env/core/plant_loop.py`` alone, the law's loop in ``baselines/loop_kernel.py``,
    which inlines its helpers, would run the old code in every test (CONTRIBUTING.md). The
    price: the first test run after any edit there compiles again (~15–30 s)."""
    root = Path(__file__).resolve().parents[1]
    sources = [p for pkg in _COMPILED for p in (root / pkg).rglob("*.py")]
    newest = max(p.stat().st_mtime for p in sources)
    for pkg in _COMPILED:
        for cached in (root / pkg).rglob("*.nb[ic]"):
            if cached.stat().st_mtime < newest:
                cached.unlink(missing_ok=True)


def tuned(name: str) -> dict[str, Any]:
    """Gain overrides giving controller ``name`` the project's performance tuning
    (``baselines.gains.TUNED_ADRC_BANDWIDTHS``, ω_c = 10, ω_o = 60 rad/s) instead of the
    paper-fitted bandwidths (ω_c ≈ 2.3–2.7 rad/s): for tests of laws whose time scale or
    frequency condition (ω ≪ ω_o) the test fixes, and for pinned outputs."""
    from baselines.gains import TUNED_ADRC_BANDWIDTHS

    return dict(TUNED_ADRC_BANDWIDTHS) if name in ADRC_FAMILY else {}


@pytest.fixture
def params() -> TruckParams:
    """The Table 1 truck (errata applied), the default of the whole project."""
    return table1_params()


PrintedModel = dict[str, np.ndarray]


def _printed_model(p: TruckParams) -> PrintedModel:
    """M, C, K (9×9) of paper eqs 3–5 and 8 with eqs 9–14 exactly as printed.

    Coordinates q = [Z, θ, φ, z_w1..6] (the z_b of eq 15 are eliminated with eqs 9–14).
    As printed: hinge points of axles 2 and 3 at Z + a·θ (errata 1); roll arm ½ instead of
    l/2 in eq 5 (errata 2); odd wheels −(l/2)φ in eqs 9–14 but +½ in eq 5 (errata 3);
    c_s2 in eqs 3–5 for wheels 2–6, the wheel's own c_si only in eq 8 (errata 4).
    """
    v = p.vehicle
    a, b, c, half = v.front_axle_m, v.middle_axle_m, v.rear_axle_m, 0.5 * v.track_m
    ks, cs = np.asarray(v.suspension_stiffness_n_per_m), np.asarray(v.suspension_damping_ns_per_m)
    kt = np.asarray(v.tyre_stiffness_n_per_m)
    odd_even = np.array([1.0, -1.0] * 3)
    # eqs 9–14: z_b = G_kin · [Z, θ, φ]
    g_kin = np.column_stack([np.ones(6), [-a, -a, a, a, a, a], -half * odd_even])
    # eqs 3–5: body generalised force = A_mom · (suspension force per wheel)
    a_mom = np.vstack([np.ones(6), [-a, -a, b, b, c, c], 0.5 * odd_even])
    cs_body = np.array([cs[0], *([cs[1]] * 5)])  # eqs 3–5 print c_s1 then c_s2 throughout
    # suspension force on the body from wheel i: k_i (z_wi − z_bi) + c_i (ż_wi − ż_bi)
    k = np.zeros((9, 9))
    cm = np.zeros((9, 9))
    k[:3, :3] = a_mom @ np.diag(ks) @ g_kin
    k[:3, 3:] = -a_mom @ np.diag(ks)
    cm[:3, :3] = a_mom @ np.diag(cs_body) @ g_kin
    cm[:3, 3:] = -a_mom @ np.diag(cs_body)
    # eq 8: m_w z̈_w = k_s (z_b − z_w) − k_t z_w + c_s (ż_b − ż_w) − U
    k[3:, :3] = -np.diag(ks) @ g_kin
    k[3:, 3:] = np.diag(ks + kt)
    cm[3:, :3] = -np.diag(cs) @ g_kin
    cm[3:, 3:] = np.diag(cs)
    m = np.diag([v.sprung_mass_kg, v.pitch_inertia_kgm2, v.roll_inertia_kgm2,
                 *v.unsprung_mass_kg])
    a_ss = np.zeros((18, 18))
    a_ss[:9, 9:] = np.eye(9)
    a_ss[9:, :9] = -np.linalg.solve(m, k)
    a_ss[9:, 9:] = -np.linalg.solve(m, cm)
    return {"M": m, "C": cm, "K": k, "A": a_ss, "G_kin": g_kin, "A_mom": a_mom}


@pytest.fixture
def printed_paper_model() -> Callable[[TruckParams], PrintedModel]:
    """Builder of the paper's printed model (eqs 3–5, 8, 9–14) for given parameters."""
    return _printed_model
