"""Property-based fuzz of the env's inputs (issue 13): every case either runs a few steps with
finite outputs or raises a ValueError / TypeError whose message names the parameter.

The cases are those of ``tests/fuzz_env.py`` (every make kwarg, field of a dict-valued one,
scenario argument at make time and as a reset option, reset option, vector env argument,
controller gain, action type and user-controller output); hypothesis draws some of them, with
the catalogue's value or an arbitrary one of its own. ``python tests/fuzz_env.py`` runs them
all (the tally of issue 13).
"""

from __future__ import annotations

import pytest
from fuzz_cases import Case, cases
from fuzz_env import classify
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

ALL = cases()
DRAWN = [c for c in ALL if c.kind not in ("action", "controller")]
"""Cases whose value may also be drawn by hypothesis (the others have shaped labels)."""

ANY_VALUE = st.one_of(
    st.floats(allow_nan=True, allow_infinity=True),
    st.floats(min_value=-1e3, max_value=1e3),
    st.integers(min_value=-5, max_value=300),
    st.booleans(), st.none(), st.text(max_size=4), st.complex_numbers(max_magnitude=10),
    st.tuples(st.floats(min_value=0, max_value=100), st.floats(min_value=0, max_value=100)),
)


def _check(case: Case, outcome: str, detail: str) -> None:
    assert outcome in ("valid", "clear"), (
        f"{case.kind}:{'.'.join((*case.path, case.name))}={case.label} "
        f"{dict(case.extra)}: {outcome} {detail}")


@settings(max_examples=25, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(st.sampled_from(ALL))
def test_catalogue_case_runs_finite_or_names_the_parameter(case: Case) -> None:
    _check(case, *classify(case))


@settings(max_examples=25, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(st.sampled_from(DRAWN), ANY_VALUE)
def test_drawn_value_runs_finite_or_names_the_parameter(case: Case, value: object) -> None:
    _check(case, *classify(case, value))


@pytest.mark.parametrize(("kind", "name", "label", "extra"), [
    ("make", "actuator_lag_s", "tiny", ()),
    ("make", "plant_dt_s", "tiny", ()),
    ("make", "chunk_steps", "bigint", ()),
    ("field", "heave_ref_m", "tiny", ()),
    ("scenario_make", "luffing_deg", "huge", (("scenario", "monitor_sweep"),)),
    ("controller", "base_controller", "nan", (("n_envs", 1),)),
    ("controller", "base_controller", "shape2x6", (("n_envs", 1),)),
    ("action", "action", "complex6", (("where", "single"),)),
    ("make", "include_base_force", "str", ()),
])
def test_the_cases_of_the_issue(kind: str, name: str, label: str, extra: tuple) -> None:
    """The examples issue 13 names are in the catalogue and now give clear errors."""
    case = next(c for c in ALL if (c.kind, c.name, c.label, c.extra) == (kind, name, label,
                                                                         extra))
    outcome, detail = classify(case)
    assert outcome == "clear", detail
