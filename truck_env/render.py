"""RGB frames of the truck for ``render_mode="rgb_array"``: side view, rear view and numbers.

:class:`TruckRenderer` turns one *snapshot* (a dict of the env's current state, keys in
:data:`SNAPSHOT_KEYS`) into an ``(height, width, 3)`` ``uint8`` image drawn with matplotlib's
Agg backend (a private ``Figure`` + ``FigureCanvasAgg``; no pyplot, the global backend is left
alone), imported only when a renderer is built, so :mod:`truck_env` imports without it.

What is drawn (body frame x forward, y left, z up; pitch nose-down positive, roll left-up
positive, as everywhere in the project):

* SIDE panel (front to the right): the sprung body rotated by ``pitch·e`` about its CG and
  raised by ``heave·e``; the left wheels (1, 3, 5) on the left-track road profile; the boom
  from its hinge ``d`` behind the CG to the monitor, and a blue arrow along the water jet
  whose length is proportional to the jet force.
* REAR panel (seen from behind, so the truck's left is on the image's left): the body rotated
  by ``roll·e``; the rear wheels (5, 6) on their road heights; boom and jet projected likewise.
* Each panel shows only its own angle (side: heave + pitch, rear: heave + roll), so one
  panel reads one angle. All vertical *deviations* (heave, wheel and road heights) are scaled
  by the same exaggeration ``e`` as the angles, so the picture stays consistent (a wheel on a
  20 mm bump sits 0.4 m high at ``e = 20``); the geometry itself is drawn to scale.
* Struts are coloured by the applied actuator force: orange pushes the body up, cyan pulls it
  down, grey is zero; full colour at the actuator normalisation scale of
  :mod:`truck_env.physics.sensors`.

The snapshot's keys and checks are in :mod:`truck_env.render_snapshot`, the header's glyphs in
:mod:`truck_env.render_text`.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from .physics.params import TruckParams
from .physics.sensors import I_ACTUATOR, MEAS_SCALE
from .physics.spray import (
    BoomPose,
    hinge_position_m,
    jet_reaction_force_n,
    nozzle_position_m,
    reaction_direction,
)
from .physics.validation import _check_range
from .render_geometry import arrow_polygon, box, rotate_in_view
from .render_snapshot import check_snapshot
from .render_text import GlyphAtlas

# Drawing geometry that the paper does not give (only the picture depends on it) [m].
WHEEL_RADIUS_M = 0.54  # loaded radius of a 315/80 R22.5 truck tyre (≈1.08 m diameter)
CG_HEIGHT_M = 1.45  # chassis CG above the road at rest (typical of a 30 t water-tower truck)
BODY_BOTTOM_M, BODY_TOP_M = -0.55, 1.55  # body outline below/above the CG
STRUT_TOP_M = 0.0  # struts are drawn up to CG level inside the body, so they show over tyres
FRONT_OVERHANG_M, REAR_OVERHANG_M = 1.45, 1.9  # body ahead of front / behind rear axle
BODY_WIDTH_M = 2.5  # overall body width (road-legal maximum class)
TYRE_WIDTH_M = 0.55  # a rear twin-tyre set seen from behind
JET_ARROW_REF_FLOW_LPS = 120.0  # paper Fig. 5a maximum flow: its jet force draws ...
JET_ARROW_REF_LENGTH_M = 4.0  # ... an arrow this long; length is proportional to force
JET_ARROW_MAX_LENGTH_M = 3.0 * JET_ARROW_REF_LENGTH_M  # documented clip of the drawing only
ACTUATOR_FULL_COLOUR_N = float(MEAS_SCALE[I_ACTUATOR][0])
"""Strut force drawn in full colour [N]: the sensors' actuator normalisation scale."""

_MIN_SIZE_PX, _MAX_SIZE_PX = 64, 4096
_MAX_EXAGGERATION = 1000.0
_DPI = 100.0
_HEADER_FRAC = 0.12  # image height used by the two text lines
_SIDE_FRAC = 0.64  # image width of the side panel; the rear panel gets the rest
_GAP_FRAC = 0.01
_BASE_FONT_PT = 8.5  # at the default height of 480 px

_SKY, _GROUND, _ROAD = "#eef3f8", "#b9ad98", "#4a4a4a"
_BODY, _GLASS, _TYRE, _HUB = "#c8102e", "#9cc7e6", "#222222", "#9a9a9a"
_BOOM, _JET, _REF = "#6b6f76", "#1565c0", "#7f7f7f"
# Strut colours contrast with the red body and the black tyres they are drawn over.
_PUSH, _PULL, _IDLE = (1.0, 0.62, 0.0), (0.0, 0.75, 1.0), (0.85, 0.85, 0.85)


def _strut_colour(force_n: float) -> tuple[float, ...]:
    frac = min(abs(force_n) / ACTUATOR_FULL_COLOUR_N, 1.0)
    end = _PUSH if force_n > 0.0 else _PULL
    return tuple(i + frac * (e - i) for i, e in zip(_IDLE, end, strict=True))


class TruckRenderer:
    """Side and rear view of the truck as an RGB array; one matplotlib figure reused per frame.

    ``exaggeration`` multiplies heave, pitch, roll and the wheel/road height deviations in the
    picture (the header says so). Panel limits are fixed at construction from the geometry at
    the nominal boom pose, so a video does not jump; whatever leaves a panel is cut at its edge.
    The static parts are drawn once and restored each frame (blitting); the header numbers
    are pasted from a glyph atlas.
    """

    def __init__(self, params: TruckParams, width: int = 640, height: int = 480,
                 exaggeration: float = 20.0) -> None:
        if not isinstance(params, TruckParams):
            raise TypeError(f"TruckRenderer.params must be a TruckParams, "
                            f"got {type(params).__name__}")
        for name, value in (("width", width), ("height", height)):
            if isinstance(value, bool) or not isinstance(value, (int, np.integer)):
                raise TypeError(f"TruckRenderer.{name} must be an int number of pixels, "
                                f"got {value!r}")
            _check_range("TruckRenderer", name, float(value), _MIN_SIZE_PX, _MAX_SIZE_PX)
        if isinstance(exaggeration, bool) or not isinstance(exaggeration, (int, float, np.number)):
            raise TypeError(f"TruckRenderer.exaggeration must be a number, got {exaggeration!r}")
        _check_range("TruckRenderer", "exaggeration", float(exaggeration), 0.0,
                     _MAX_EXAGGERATION, lo_open=True)
        try:
            from matplotlib.backends.backend_agg import FigureCanvasAgg
            from matplotlib.figure import Figure
        except ImportError as exc:  # pragma: no cover - depends on the installation
            raise ImportError("TruckRenderer needs matplotlib: "
                              "pip install 'firetruck-attitude[plot]'") from exc
        self.params = params
        self.width, self.height = int(width), int(height)
        self.exaggeration = float(exaggeration)
        v, b = params.vehicle, params.boom
        self._wheel_x = np.asarray(v.wheel_x_m)
        self._half_track = 0.5 * v.track_m
        self._jet_m_per_n = JET_ARROW_REF_LENGTH_M / float(jet_reaction_force_n(
            JET_ARROW_REF_FLOW_LPS, b.outlet_area_m2, params.water.density_kg_m3))
        x_front, x_rear = v.front_axle_m + FRONT_OVERHANG_M, -(v.rear_axle_m + REAR_OVERHANG_M)
        self._side_body = box(x_rear, x_front, BODY_BOTTOM_M, BODY_TOP_M)
        # Cab window near the front top: marks where the front is at a glance.
        self._side_glass = box(x_front - 1.1, x_front - 0.12, BODY_TOP_M - 0.9, BODY_TOP_M - 0.2)
        hw = 0.5 * BODY_WIDTH_M
        self._rear_body = box(-hw, hw, BODY_BOTTOM_M, BODY_TOP_M)
        self.fig = Figure(figsize=(self.width / _DPI, self.height / _DPI), dpi=_DPI,
                          facecolor="white")
        self.canvas = FigureCanvasAgg(self.fig)
        self._size_scale = min(self.height / 480.0, self.width / 640.0)  # 1 at the default
        font_pt = _BASE_FONT_PT * self._size_scale
        self._glyphs = GlyphAtlas(1.15 * font_pt, _DPI)
        self._build(x_front, x_rear, font_pt)
        self.canvas.draw()  # static parts only: the dynamic artists are "animated"
        self._background = self.canvas.copy_from_bbox(self.fig.bbox)

    # ------------------------------------------------------------------ layout (once)

    def _limits(self, x_front: float, x_rear: float) -> tuple[float, tuple, tuple, tuple]:
        """Common scale [px/m] and the side (x), rear (u) and shared z limits [m]."""
        b = self.params.boom
        pose = BoomPose.nominal(b)
        r = nozzle_position_m(b, pose)
        jet = -reaction_direction(b, pose) * JET_ARROW_REF_LENGTH_M
        tip = r + jet
        # Margins [m]: 1 m of air round the drawing, 3 m of road visible ahead of the bumper,
        # 1.2 m of ground below the level road (room for exaggerated dips).
        z_hi = CG_HEIGHT_M + max(BODY_TOP_M, r[2], tip[2]) + 1.0
        z_lo = -1.2
        hinge_x = float(hinge_position_m(b)[0])
        x_lo = min(x_rear, hinge_x, r[0], tip[0]) - 1.0
        x_hi = max(x_front + 3.0, hinge_x + 1.0, r[0] + 1.0, tip[0] + 1.0)
        u_half = max(0.5 * BODY_WIDTH_M, self._half_track + 0.5 * TYRE_WIDTH_M,
                     abs(r[1]), abs(tip[1])) + 1.0
        panel_h = self.height * (1.0 - _HEADER_FRAC - 2 * _GAP_FRAC)
        side_w = self.width * (_SIDE_FRAC - 1.5 * _GAP_FRAC)
        rear_w = self.width * (1.0 - _SIDE_FRAC - 1.5 * _GAP_FRAC)
        scale = min(panel_h / (z_hi - z_lo), side_w / (x_hi - x_lo), rear_w / (2 * u_half))
        # Grow every range to fill its panel at the common scale (equal aspect everywhere).
        xc = 0.5 * (x_hi + x_lo)
        z_lim = (z_lo, z_lo + panel_h / scale)  # spare height goes to the sky
        x_lim = (xc - 0.5 * side_w / scale, xc + 0.5 * side_w / scale)
        u_lim = (-0.5 * rear_w / scale, 0.5 * rear_w / scale)
        return scale, x_lim, u_lim, z_lim

    def _build(self, x_front: float, x_rear: float, fs: float) -> None:
        """Create the axes, the static parts and the (animated) dynamic artists."""
        from matplotlib.lines import Line2D
        from matplotlib.patches import Circle, Polygon, Rectangle

        self._scale, x_lim, u_lim, z_lim = self._limits(x_front, x_rear)
        self._x_lim, self._u_lim, self._z_lim = x_lim, u_lim, z_lim
        self._px_m = max(1.0, self._size_scale) / self._scale  # one (scaled) pixel [m]
        lw = max(0.6, self._size_scale)
        g, top = _GAP_FRAC, 1.0 - _HEADER_FRAC - _GAP_FRAC
        side_rect = (g, g, _SIDE_FRAC - 1.5 * g, top - g)
        rear_rect = (_SIDE_FRAC + 0.5 * g, g, 1.0 - _SIDE_FRAC - 1.5 * g, top - g)
        self._panel_rects = {"side": side_rect, "rear": rear_rect}
        axes = {}
        for name, rect, lim in (("side", side_rect, x_lim), ("rear", rear_rect, u_lim)):
            ax = self.fig.add_axes(rect)
            ax.set(xlim=lim, ylim=z_lim, facecolor=_SKY, xticks=[], yticks=[])
            ax.spines[:].set(color=_REF, linewidth=lw)
            # Reference lines: the level road (solid) and the CG at equilibrium (dashed).
            ax.axhline(0.0, color=_REF, lw=0.8 * lw, zorder=1)
            ax.axhline(CG_HEIGHT_M, color=_REF, lw=0.8 * lw, ls=(0, (6, 4)), zorder=1)
            axes[name] = ax
        side, rear = axes["side"], axes["rear"]
        side.text(0.02, 0.985, "SIDE  (left track, front →)", transform=side.transAxes,
                  ha="left", va="top", fontsize=fs, color="#333333")
        rear.text(0.5, 0.985, "REAR  (from behind: left | right)", transform=rear.transAxes,
                  ha="center", va="top", fontsize=fs, color="#333333")
        side.text(0.98, 0.985 - 1.7 * fs / (72.0 * side_rect[3] * self.height / _DPI),
                  "blue arrow: water jet, length ∝ force\nstruts: orange pushes up, cyan pulls",
                  transform=side.transAxes, ha="right", va="top", fontsize=0.8 * fs,
                  color=_REF, linespacing=1.3)
        side.text(x_lim[1] - 0.3, CG_HEIGHT_M + 0.15, "CG at rest", ha="right",
                  va="bottom", fontsize=0.85 * fs, color=_REF)

        dynamic: list[Any] = []  # in drawing order (blitting ignores zorder)

        def add(ax: Any, artist: Any) -> Any:
            artist.set_animated(True)
            (ax.add_line if isinstance(artist, Line2D) else ax.add_patch)(artist)
            dynamic.append((ax, artist))
            return artist

        def poly(ax: Any, colour: str, **kw: Any) -> Any:
            return add(ax, Polygon(np.zeros((3, 2)), closed=True, facecolor=colour, **kw))

        def strut(ax: Any) -> Any:
            return add(ax, Line2D([], [], lw=3.0 * lw, solid_capstyle="butt"))

        a: dict[str, Any] = {}
        a["side_ground"] = poly(side, _GROUND, edgecolor=_ROAD, lw=1.2 * lw)
        a["rear_ground"] = poly(rear, _GROUND, edgecolor=_ROAD, lw=1.2 * lw)
        a["side_body"] = poly(side, _BODY, edgecolor="#5a0010", lw=lw)
        a["side_glass"] = poly(side, _GLASS, edgecolor="#5a0010", lw=0.6 * lw)
        a["rear_body"] = poly(rear, _BODY, edgecolor="#5a0010", lw=lw)
        tyres = [add(side, Circle((0, 0), WHEEL_RADIUS_M, facecolor=_TYRE)) for _ in range(3)]
        a["rear_wheels"] = [add(rear, Rectangle((0, 0), TYRE_WIDTH_M, 2 * WHEEL_RADIUS_M,
                                                facecolor=_TYRE)) for _ in range(2)]
        a["side_struts"] = [strut(side) for _ in range(3)]
        a["rear_struts"] = [strut(rear) for _ in range(2)]
        hubs = [add(side, Circle((0, 0), 0.35 * WHEEL_RADIUS_M, facecolor=_HUB))
                for _ in range(3)]
        a["side_wheels"] = list(zip(tyres, hubs, strict=True))
        for view, ax in (("side", side), ("rear", rear)):
            a[f"{view}_boom"] = add(ax, Line2D([], [], lw=3.2 * lw, color=_BOOM,
                                               solid_capstyle="round"))
            a[f"{view}_hinge"] = add(ax, Line2D([], [], ls="none", marker="o", ms=5 * lw,
                                                color="#333333"))
            a[f"{view}_jet"] = poly(ax, _JET, edgecolor="none")
            a[f"{view}_monitor"] = add(ax, Line2D([], [], ls="none", marker="s", ms=5 * lw,
                                                  color="#111111"))
        self._art = a
        self._dynamic = dynamic

    @property
    def panel_bounds_px(self) -> dict[str, tuple[int, int, int, int]]:
        """Pixel box ``(row0, row1, col0, col1)`` of each panel in the frame (rows from top)."""
        out = {}
        for name, (left, bottom, w, h) in self._panel_rects.items():
            row0 = round((1.0 - bottom - h) * self.height)
            row1 = round((1.0 - bottom) * self.height)
            out[name] = (row0, row1, round(left * self.width), round((left + w) * self.width))
        return out

    @property
    def road_view_x_m(self) -> tuple[float, float]:
        """Span of the side panel relative to the front axle [m]: the ``road_ahead_x_m`` range
        worth sending (outside the samples the road is drawn flat at the end values)."""
        a = self.params.vehicle.front_axle_m
        return float(self._x_lim[0] - a), float(self._x_lim[1] - a)

    # ------------------------------------------------------------------ per frame

    def frame(self, snapshot: dict[str, Any]) -> np.ndarray:
        """Draw one snapshot (keys :data:`SNAPSHOT_KEYS`) -> (height, width, 3) uint8."""
        s = check_snapshot(snapshot)
        e = self.exaggeration
        pitch, roll = e * s["pitch_rad"], e * s["roll_rad"]
        cg_z = CG_HEIGHT_M + e * s["heave_m"]
        pose = BoomPose(*(float(p) for p in s["pose_rad"]))
        b = self.params.boom
        nozzle = nozzle_position_m(b, pose)
        water = -reaction_direction(b, pose)  # the water leaves along −(reaction direction)
        jet_len = min(self._jet_m_per_n * s["jet_force_n"], JET_ARROW_MAX_LENGTH_M)
        self._draw_side(s, pitch, cg_z, nozzle, water, jet_len)
        self._draw_rear(s, roll, cg_z, nozzle, water, jet_len)
        self.canvas.restore_region(self._background)
        for ax, artist in self._dynamic:
            ax.draw_artist(artist)
        rgba = np.asarray(self.canvas.buffer_rgba())
        if rgba.shape[:2] != (self.height, self.width):  # pragma: no cover - matplotlib bug
            raise RuntimeError(f"canvas is {rgba.shape[:2]}, expected "
                               f"{(self.height, self.width)}")
        img = rgba[..., :3].copy()  # a new array: RecordVideo keeps every frame
        self._draw_header(img, s)
        return img

    def _draw_header(self, img: np.ndarray, s: dict[str, Any]) -> None:
        """The numbers: two monospace lines in the white strip above the panels."""
        glyphs, dark, red = self._glyphs, (25, 25, 25), (200, 16, 46)  # red = _BODY
        line_h = glyphs.height_px
        strip = round(_HEADER_FRAC * self.height)
        row0 = max(0, (strip - 2 * line_h) // 2)
        col = round(0.012 * self.width)
        glyphs.paste(img, row0, col,
                     f"t {s['time_s']:6.2f} s   v {3.6 * s['speed_m_s']:5.1f} km/h   "
                     f"jet {s['jet_force_n'] / 1e3:5.2f} kN   flow {s['flow_lps']:5.1f} L/s",
                     dark)
        line = (f"heave {1e3 * s['heave_m']:+6.1f} mm   "
                f"pitch {math.degrees(s['pitch_rad']):+5.2f}°   "
                f"roll {math.degrees(s['roll_rad']):+5.2f}°   ")
        glyphs.paste(img, row0 + line_h, col, line, dark)
        glyphs.paste(img, row0 + line_h, col + len(line) * glyphs.advance_px,
                     f"attitude ×{self.exaggeration:g}", red)

    def _ground(self, u: np.ndarray, z: np.ndarray, lim: tuple[float, float]) -> np.ndarray:
        """Ground polygon under the polyline (u, z), extended flat to the panel edges."""
        bottom = self._z_lim[0] - 1.0
        u = np.concatenate(([min(lim[0], u[0]) - 1.0], u, [max(lim[1], u[-1]) + 1.0]))
        z = np.concatenate(([z[0]], z, [z[-1]]))
        return np.column_stack((np.concatenate((u, [u[-1], u[0]])),
                                np.concatenate((z, [bottom, bottom]))))

    def _draw_side(self, s: dict[str, Any], pitch: float, cg_z: float, nozzle: np.ndarray,
                   water: np.ndarray, jet_len: float) -> None:
        a, e, b = self._art, self.exaggeration, self.params.boom
        x_road = self.params.vehicle.front_axle_m + s["road_ahead_x_m"]
        order = np.argsort(x_road)
        a["side_ground"].set_xy(self._ground(x_road[order], e * s["road_ahead_m"][0][order],
                                             self._x_lim))

        def to_view(x: Any, z: Any) -> tuple[np.ndarray, np.ndarray]:
            xr, zr = rotate_in_view(np.asarray(x, float), np.asarray(z, float), pitch, 1.0)
            return xr, zr + cg_z

        a["side_body"].set_xy(np.column_stack(to_view(*self._side_body.T)))
        a["side_glass"].set_xy(np.column_stack(to_view(*self._side_glass.T)))
        wheels = (0, 2, 4)  # left wheels: front, middle, rear
        hx, hz = to_view(self._wheel_x[list(wheels)], np.full(3, STRUT_TOP_M))
        for k, i in enumerate(wheels):
            centre = (self._wheel_x[i], WHEEL_RADIUS_M + e * s["wheel_z_m"][i])
            tyre, hub = a["side_wheels"][k]
            tyre.set_center(centre)
            hub.set_center(centre)
            strut = a["side_struts"][k]
            strut.set_data([centre[0], hx[k]], [centre[1], hz[k]])
            strut.set_color(_strut_colour(s["actuator_force_n"][i]))
        (hinge_x, nozzle_x), (hinge_z, nozzle_z) = to_view(
            [hinge_position_m(b)[0], nozzle[0]], [b.hinge_height_m, nozzle[2]])
        self._draw_boom("side", hinge_x, hinge_z, nozzle_x, nozzle_z,
                        rotate_in_view(np.asarray(water[0]), np.asarray(water[2]), pitch, 1.0),
                        jet_len)

    def _draw_rear(self, s: dict[str, Any], roll: float, cg_z: float, nozzle: np.ndarray,
                   water: np.ndarray, jet_len: float) -> None:
        a, e, b = self._art, self.exaggeration, self.params.boom
        h = self._half_track
        road_l, road_r = e * s["road_height_m"][4], e * s["road_height_m"][5]
        # Image u = −y (seen from behind, the truck's left is on the left); straight road line
        # through the two rear contact points.
        slope = (road_r - road_l) / (2 * h)
        u_edge = np.array(self._u_lim) + np.array([-1.0, 1.0])
        a["rear_ground"].set_xy(self._ground(u_edge, road_l + slope * (u_edge + h),
                                             self._u_lim))

        def to_view(y: Any, z: Any) -> tuple[np.ndarray, np.ndarray]:
            yr, zr = rotate_in_view(np.asarray(y, float), np.asarray(z, float), roll, -1.0)
            return -yr, zr + cg_z

        a["rear_body"].set_xy(np.column_stack(to_view(*self._rear_body.T)))
        hu, hz = to_view(np.array([h, -h]), np.full(2, STRUT_TOP_M))
        for k, (i, y) in enumerate(((4, h), (5, -h))):
            zc = WHEEL_RADIUS_M + e * s["wheel_z_m"][i]
            a["rear_wheels"][k].set_xy((-y - 0.5 * TYRE_WIDTH_M, zc - WHEEL_RADIUS_M))
            strut = a["rear_struts"][k]
            strut.set_data([-y, hu[k]], [zc, hz[k]])
            strut.set_color(_strut_colour(s["actuator_force_n"][i]))
        (hinge_u, nozzle_u), (hinge_z, nozzle_z) = to_view([0.0, nozzle[1]],
                                                           [b.hinge_height_m, nozzle[2]])
        wy, wz = rotate_in_view(np.asarray(water[1]), np.asarray(water[2]), roll, -1.0)
        self._draw_boom("rear", hinge_u, hinge_z, nozzle_u, nozzle_z, (-wy, wz), jet_len)

    def _draw_boom(self, view: str, u0: float, z0: float, u1: float, z1: float,
                   direction: tuple[Any, Any], jet_len: float) -> None:
        a = self._art
        a[f"{view}_boom"].set_data([u0, u1], [z0, z1])
        a[f"{view}_hinge"].set_data([u0], [z0])
        a[f"{view}_monitor"].set_data([u1], [z1])
        du, dz = jet_len * float(direction[0]), jet_len * float(direction[1])
        jet = a[f"{view}_jet"]
        # An arrow shorter than its own width (no flow, or the jet along the view) is hidden.
        visible = math.hypot(du, dz) > 3.0 * self._px_m
        jet.set_visible(visible)
        if visible:
            jet.set_xy(arrow_polygon(u1, z1, du, dz, 3.0 * self._px_m))

