"""TruckRenderer: frame format, sign conventions in the picture, input validation."""

from __future__ import annotations

import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from truck_env.physics.params import TruckParams, table1_params
from truck_env.render import TruckRenderer
from truck_env.render_snapshot import SNAPSHOT_KEYS, check_snapshot

pytest.importorskip("matplotlib")

BODY_RGB = np.array([200, 16, 46])  # the body fill colour of render.py
JET_RGB = np.array([21, 101, 192])  # the jet arrow colour of render.py
PUSH_RGB, PULL_RGB = np.array([255, 158, 0]), np.array([0, 191, 255])  # full-force struts


def snapshot(**changes: object) -> dict[str, object]:
    """A left/right-symmetric snapshot: boom straight up-forward, jet straight ahead."""
    xk = np.linspace(-10.0, 10.0, 41)
    snap: dict[str, object] = {
        "heave_m": 0.0, "pitch_rad": 0.0, "roll_rad": 0.0,
        "wheel_z_m": np.zeros(6), "road_height_m": np.zeros(6),
        "road_ahead_m": np.zeros((2, xk.size)), "road_ahead_x_m": xk,
        # δ = 85°, γ = 0, α = 20°, β = 90° (water forward along +x: no lateral component)
        "pose_rad": np.array([math.radians(85.0), 0.0, math.radians(20.0), math.pi / 2]),
        "jet_force_n": 4000.0, "flow_lps": 110.0, "time_s": 1.5, "speed_m_s": 0.0,
        "actuator_force_n": np.zeros(6),
    }
    snap.update(changes)
    return snap


@pytest.fixture(scope="module")
def renderer() -> TruckRenderer:
    return TruckRenderer(table1_params())


def panel(r: TruckRenderer, img: np.ndarray, name: str) -> np.ndarray:
    row0, row1, col0, col1 = r.panel_bounds_px[name]
    return img[row0:row1, col0:col1]


def colour_mask(img: np.ndarray, rgb: np.ndarray, tol: int = 30) -> np.ndarray:
    return np.all(np.abs(img.astype(int) - rgb) <= tol, axis=-1)


def top_row(mask: np.ndarray) -> int:
    rows = np.flatnonzero(mask.any(axis=1))
    assert rows.size, "no body pixels found"
    return int(rows[0])


def test_frame_shape_and_dtype_default(renderer: TruckRenderer) -> None:
    img = renderer.frame(snapshot())
    assert img.shape == (480, 640, 3)
    assert img.dtype == np.uint8
    assert img.flags.c_contiguous


@pytest.mark.parametrize(("width", "height"), [(333, 257), (1280, 720), (64, 64), (200, 600)])
def test_frame_shape_non_default_sizes(width: int, height: int) -> None:
    r = TruckRenderer(table1_params(), width=width, height=height)
    img = r.frame(snapshot())
    assert img.shape == (height, width, 3)
    assert img.dtype == np.uint8
    for row0, row1, col0, col1 in r.panel_bounds_px.values():
        assert 0 <= row0 < row1 <= height and 0 <= col0 < col1 <= width


def test_frames_are_independent_and_repeatable(renderer: TruckRenderer) -> None:
    """Blitting leaves nothing behind: A, B, A gives A twice, and frame A is not overwritten."""
    a1 = renderer.frame(snapshot())
    a1_copy = a1.copy()
    b = renderer.frame(snapshot(roll_rad=0.02, pitch_rad=-0.01, heave_m=0.01, time_s=9.0))
    a2 = renderer.frame(snapshot())
    assert not np.array_equal(a1, b)
    np.testing.assert_array_equal(a1, a1_copy)
    np.testing.assert_array_equal(a1, a2)


def test_roll_changes_only_the_rear_panel_and_header(renderer: TruckRenderer) -> None:
    flat = renderer.frame(snapshot())
    rolled = renderer.frame(snapshot(roll_rad=0.01))
    assert not np.array_equal(panel(renderer, flat, "rear"), panel(renderer, rolled, "rear"))
    np.testing.assert_array_equal(panel(renderer, flat, "side"), panel(renderer, rolled, "side"))


def test_roll_left_side_up_and_mirrored(renderer: TruckRenderer) -> None:
    """Roll positive = left side up; seen from behind the truck's left is the image's left, so
    +φ lifts the left half of the rear-view body, and −φ gives the mirror image."""
    masks = {}
    for sign in (+1.0, -1.0):
        rear = panel(renderer, renderer.frame(snapshot(roll_rad=sign * 0.015)), "rear")
        masks[sign] = colour_mask(rear, BODY_RGB)
    # The highest body pixel (the lifted top corner) lies left of the image centre.
    centre = masks[1.0].shape[1] / 2
    top_cols = np.flatnonzero(masks[1.0][top_row(masks[1.0])])
    assert top_cols.mean() < centre - 10, (top_cols, centre)
    mirrored = masks[1.0][:, ::-1]
    iou = (mirrored & masks[-1.0]).sum() / (mirrored | masks[-1.0]).sum()
    assert iou > 0.9, iou
    flat = colour_mask(panel(renderer, renderer.frame(snapshot()), "rear"), BODY_RGB)
    half = flat.shape[1] // 2
    assert abs(top_row(flat[:, :half]) - top_row(flat[:, half:])) <= 1


def test_pitch_positive_puts_the_nose_down(renderer: TruckRenderer) -> None:
    """Pitch positive = nose down: in the side view (front to the right) the body's top edge
    is lower at its right end; negative pitch the reverse."""
    for sign in (+1.0, -1.0):
        side = panel(renderer, renderer.frame(snapshot(pitch_rad=sign * 0.01)), "side")
        mask = colour_mask(side, BODY_RGB)
        cols = np.flatnonzero(mask.any(axis=0))
        span = cols[-1] - cols[0]  # fit the top edge away from the corners
        edge = [(c, np.flatnonzero(mask[:, c])[0]) for c in
                range(cols[0] + span // 6, cols[-1] - span // 6) if mask[:, c].any()]
        slope = np.polyfit(*np.array(edge, dtype=float).T, 1)[0]  # rows per column
        front_top, rear_top = slope * span, 0.0
        assert sign * (front_top - rear_top) > 10, (sign, rear_top, front_top)


def test_heave_up_raises_the_body(renderer: TruckRenderer) -> None:
    tops = [top_row(colour_mask(panel(renderer, renderer.frame(snapshot(heave_m=z)), "rear"),
                                BODY_RGB)) for z in (-0.01, 0.0, 0.01)]
    assert tops[0] > tops[1] > tops[2]


def test_jet_arrow_grows_with_force_and_vanishes_without(renderer: TruckRenderer) -> None:
    def jet_pixels(force_n: float) -> int:
        side = panel(renderer, renderer.frame(snapshot(jet_force_n=force_n)), "side")
        return int(colour_mask(side, JET_RGB, tol=20).sum())

    assert jet_pixels(0.0) == 0
    small, large = jet_pixels(2000.0), jet_pixels(6000.0)
    assert 0 < small < large


def test_struts_show_the_sign_of_the_actuator_force(renderer: TruckRenderer) -> None:
    """Struts are orange when pushing the body up (U > 0, eq 8), cyan when pulling."""
    for force_n, present, absent in ((30e3, PUSH_RGB, PULL_RGB), (-30e3, PULL_RGB, PUSH_RGB)):
        img = renderer.frame(snapshot(actuator_force_n=np.full(6, force_n)))
        for name in ("side", "rear"):
            view = panel(renderer, img, name)
            assert colour_mask(view, present, tol=25).sum() > 20, (force_n, name)
            assert colour_mask(view, absent, tol=25).sum() == 0, (force_n, name)
    idle = renderer.frame(snapshot())
    assert colour_mask(idle, PUSH_RGB, tol=25).sum() == 0
    assert colour_mask(idle, PULL_RGB, tol=25).sum() == 0


def test_time_changes_only_the_header(renderer: TruckRenderer) -> None:
    a = renderer.frame(snapshot(time_s=1.0))
    b = renderer.frame(snapshot(time_s=2.0))
    top = min(row0 for row0, _, _, _ in renderer.panel_bounds_px.values())
    assert not np.array_equal(a[:top], b[:top])
    np.testing.assert_array_equal(a[top:], b[top:])


def test_missing_key_raises_naming_it(renderer: TruckRenderer) -> None:
    snap = snapshot()
    del snap["roll_rad"]
    with pytest.raises(KeyError, match="roll_rad"):
        renderer.frame(snap)


def test_unknown_key_raises_naming_it(renderer: TruckRenderer) -> None:
    with pytest.raises(KeyError, match="yaw_rad"):
        renderer.frame(snapshot(yaw_rad=0.0))


def test_snapshot_keys_are_the_documented_ones() -> None:
    assert set(SNAPSHOT_KEYS) == set(snapshot())
    check_snapshot(snapshot())


@pytest.mark.parametrize(("key", "value", "match"), [
    ("wheel_z_m", np.zeros(4), "wheel_z_m.*shape"),
    ("pose_rad", np.zeros(3), "pose_rad.*shape"),
    ("road_ahead_m", np.zeros((2, 5)), "road_ahead_m.*shape"),
    ("road_ahead_x_m", np.zeros(1), "road_ahead_x_m.*shape"),
    ("roll_rad", math.nan, "roll_rad.*not finite"),
    ("actuator_force_n", np.full(6, np.inf), "actuator_force_n.*non-finite"),
    ("jet_force_n", -1.0, "jet_force_n"),
])
def test_bad_snapshot_values_raise(renderer: TruckRenderer, key: str, value: object,
                                   match: str) -> None:
    with pytest.raises(ValueError, match=match):
        renderer.frame(snapshot(**{key: value}))


@pytest.mark.parametrize(("kwargs", "match"), [
    ({"width": 10}, r"width = 10\.0 is outside the allowed range \[64, 4096\]"),
    ({"height": 5000}, r"height = 5000\.0 is outside the allowed range \[64, 4096\]"),
    ({"exaggeration": 0.0}, r"exaggeration = 0\.0 is outside the allowed range \(0\.0, 1000"),
    ({"exaggeration": -3.0}, r"exaggeration = -3\.0 is outside"),
    ({"exaggeration": math.inf}, r"exaggeration = inf is outside"),
])
def test_invalid_constructor_arguments_raise(kwargs: dict[str, float], match: str) -> None:
    with pytest.raises(ValueError, match=match):
        TruckRenderer(table1_params(), **kwargs)


@pytest.mark.parametrize(("kwargs", "match"), [({"width": 640.0}, "width must be an int"),
                                               ({"height": True}, "height must be an int"),
                                               ({"exaggeration": "20"}, "must be a number")])
def test_wrong_argument_types_raise(kwargs: dict[str, object], match: str) -> None:
    with pytest.raises(TypeError, match=match):
        TruckRenderer(table1_params(), **kwargs)


def test_params_must_be_truck_params() -> None:
    with pytest.raises(TypeError, match="TruckParams"):
        TruckRenderer(object())  # type: ignore[arg-type]
    assert isinstance(table1_params(), TruckParams)


def test_truck_env_imports_without_matplotlib() -> None:
    """truck_env (render included) imports with matplotlib unavailable; building a renderer
    then fails with an ImportError that says what to install."""
    code = (
        "import sys; sys.modules['matplotlib'] = None\n"
        "import truck_env, truck_env.render\n"
        "from truck_env.physics.params import table1_params\n"
        "try:\n"
        "    truck_env.render.TruckRenderer(table1_params())\n"
        "except ImportError as exc:\n"
        "    assert 'matplotlib' in str(exc), exc\n"
        "else:\n"
        "    raise SystemExit('no ImportError')\n"
    )
    subprocess.run([sys.executable, "-c", code], check=True, timeout=60)


def test_no_pyplot_and_global_backend_untouched() -> None:
    code = (
        "import sys, matplotlib\n"
        "before = dict.__getitem__(matplotlib.rcParams, 'backend')\n"
        "from truck_env.physics.params import table1_params\n"
        "from truck_env.render import TruckRenderer\n"
        f"sys.path.insert(0, {str(Path(__file__).parent)!r})\n"
        "import test_render as t\n"
        "TruckRenderer(table1_params()).frame(t.snapshot())\n"
        "assert 'matplotlib.pyplot' not in sys.modules\n"
        "assert dict.__getitem__(matplotlib.rcParams, 'backend') == before\n"
    )
    subprocess.run([sys.executable, "-c", code], check=True, timeout=60)


def test_road_view_spans_the_truck(renderer: TruckRenderer) -> None:
    """The side panel's road span (relative to the front axle) covers all three axles."""
    v = renderer.params.vehicle
    lo, hi = renderer.road_view_x_m
    assert lo < -(v.front_axle_m + v.rear_axle_m) and hi > 0.0
