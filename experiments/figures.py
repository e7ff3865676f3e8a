"""PNG analogues of the paper's Figures 4–9 and 13–14 from recorded trajectories.

matplotlib is imported lazily (Agg backend), so importing the harness costs nothing without it.
Every figure is drawn from :class:`experiments.rollout.Trajectory` arrays in display units.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

from .rollout import Trajectory

QUANTITY_AXES: dict[str, tuple[str, str, float]] = {
    "heave": ("heave_m", "vertical displacement [mm]", 1e3),
    "pitch": ("pitch_rad", "pitch angle [deg]", 180.0 / math.pi),
    "roll": ("roll_rad", "roll angle [deg]", 180.0 / math.pi),
}
"""Quantity -> (Trajectory field, axis label, SI -> display factor)."""

DPI = 100
"""Resolution of every PNG [dots per inch]: 8×3.6 in -> 800×360 px, enough for a README."""


def _pyplot() -> Any:
    import matplotlib

    matplotlib.use("Agg", force=True)
    import matplotlib.pyplot as plt

    return plt


def matplotlib_formatter() -> Any:
    """Tick labels with 3 significant digits (e.g. 1.19, 4.74, 19)."""
    from matplotlib.ticker import FuncFormatter

    return FuncFormatter(lambda v, _pos: f"{v:.3g}")


def _save(fig: Any, path: Path, layout: bool = True) -> Path:
    path.parent.mkdir(parents=True, exist_ok=True)
    if layout:
        fig.tight_layout()
    fig.savefig(path, dpi=DPI)
    _pyplot().close(fig)
    return path


def plot_road(traj: Trajectory, path: Path, title: str) -> Path:
    """Road height under the front-left and front-right wheels over time (Figs 4, 7): (a) left
    track, (b) right track [mm]."""
    plt = _pyplot()
    fig, axes = plt.subplots(2, 1, figsize=(8, 4.8), sharex=True)
    for ax, wheel, side in ((axes[0], 0, "(a) left"), (axes[1], 1, "(b) right")):
        ax.plot(traj.time_s, 1e3 * traj.road_height_m[:, wheel], lw=0.9)
        ax.set_ylabel("road height [mm]")
        ax.set_title(f"{side} track, {title}", fontsize=10)
        ax.grid(alpha=0.3)
    axes[-1].set_xlabel("time [s]")
    return _save(fig, path)


def plot_flow(traj: Trajectory, path: Path) -> Path:
    """Spray flow [L/s] and jet reaction force [kN] over time (Fig. 5a)."""
    plt = _pyplot()
    fig, ax = plt.subplots(figsize=(8, 3.6))
    ax.plot(traj.time_s, traj.flow_lps, lw=1.2, color="tab:blue")
    ax.set_xlabel("time [s]")
    ax.set_ylabel("flow [L/s]", color="tab:blue")
    ax.grid(alpha=0.3)
    ax2 = ax.twinx()
    ax2.plot(traj.time_s, 1e-3 * traj.jet_force_n, lw=0.9, ls="--", color="tab:red")
    ax2.set_ylabel("jet reaction force [kN]", color="tab:red")
    ax.set_title("Spray flow (paper Fig. 5a: 0–120 L/s per errata 13)", fontsize=10)
    return _save(fig, path)


ZOOM_EXCLUDES = ("Passive",)
"""Curves left out of the zoomed panel, whose scale they would set."""


def plot_quantity(trajs: Mapping[str, Trajectory], quantity: str, path: Path,
                  title: str, exclude_before_s: float = 0.0,
                  marks: Sequence[tuple[float, str]] = (), zoom: bool = True) -> Path:
    """One attitude quantity of every controller (Figs 5b, 6, 8, 9, 13, 14): all of them, and
    beside it (``zoom``) the active ones alone on their own scale, where ADRC and MADRC can be
    told apart; the legend below the axes, off the data.

    ``exclude_before_s`` > 0 shades the start-up that the metrics leave out; ``marks`` are
    (time [s], label) vertical lines, e.g. when each axle reaches an obstacle."""
    if quantity not in QUANTITY_AXES:
        raise ValueError(f"plot_quantity: quantity = {quantity!r}; allowed: "
                         f"{tuple(QUANTITY_AXES)}")
    if not trajs:
        raise ValueError("plot_quantity: no trajectories to plot")
    field, label, factor = QUANTITY_AXES[quantity]
    active = {k: v for k, v in trajs.items() if k not in ZOOM_EXCLUDES}
    zoom = zoom and 0 < len(active) < len(trajs)
    plt = _pyplot()
    fig, axes = plt.subplots(1, 2 if zoom else 1, figsize=(11 if zoom else 8, 4.2),
                             squeeze=False)
    panels = [(axes[0, 0], trajs, title)]
    if zoom:
        panels.append((axes[0, 1], active, "zoom: active controllers"))
    colours = {name: f"C{i}" for i, name in enumerate(trajs)}
    for ax, group, heading in panels:
        for name, traj in group.items():
            ax.plot(traj.time_s, factor * getattr(traj, field), lw=1.0, label=name,
                    color=colours[name])
        if exclude_before_s > 0.0:
            ax.axvspan(0.0, exclude_before_s, color="0.85", zorder=0,
                       label="start-up, not in the metrics")
        for t, text in marks:
            ax.axvline(t, color="0.4", lw=0.8, ls=":")
            ax.annotate(text, (t, 1.0), xycoords=("data", "axes fraction"), fontsize=7,
                        rotation=90, va="top", ha="right", color="0.3")
        ax.set_xlabel("time [s]")
        ax.set_ylabel(label)
        ax.set_title(heading, fontsize=10)
        ax.grid(alpha=0.3)
    handles, labels = axes[0, 0].get_legend_handles_labels()
    fig.legend(handles, labels, fontsize=8, ncol=min(5, len(labels)), loc="lower center",
               frameon=False)
    fig.tight_layout(rect=(0.0, 0.1 if len(labels) <= 5 else 0.16, 1.0, 1.0))
    return _save(fig, path, layout=False)


def plot_sensitivity(series: Mapping[str, tuple[list[float], dict[str, list[float]]]],
                     path: Path, log_x: frozenset[str] = frozenset(),
                     nominal: Mapping[str, float] | None = None) -> Path:
    """MADRC-over-ADRC RMS reduction [%] per quantity against each swept parameter.

    ``series``: parameter label -> (x values, {quantity: reductions [%]}); labels in
    ``log_x`` get a logarithmic x axis (ticks at the swept values, no overlapping minor
    labels); ``nominal``: label -> the Table 2 value, marked by a dashed line."""
    from matplotlib.ticker import FixedLocator, NullFormatter, NullLocator

    plt = _pyplot()
    n = len(series)
    if n == 0:
        raise ValueError("plot_sensitivity: no series")
    fig, axes = plt.subplots(1, n, figsize=(4 * n, 3.4), squeeze=False)
    for ax, (param, (x, ys)) in zip(axes[0], series.items(), strict=True):
        for q, y in ys.items():
            ax.plot(x, y, marker="o", lw=1.2, label=q)
        ax.axhline(0.0, color="k", lw=0.6)
        if nominal and param in nominal:
            ax.axvline(nominal[param], color="0.3", lw=0.9, ls="--", label="Table 2 value")
        if param in log_x:
            ax.set_xscale("log")
            positive = [v for v in x if v > 0]
            ax.xaxis.set_major_locator(FixedLocator(positive))
            ax.xaxis.set_major_formatter(matplotlib_formatter())
            ax.xaxis.set_minor_locator(NullLocator())
            ax.xaxis.set_minor_formatter(NullFormatter())
        ax.set_xlabel(param)
        ax.set_ylabel("MADRC vs ADRC RMS reduction [%]")
        ax.grid(alpha=0.3)
        ax.legend(fontsize=8)
    return _save(fig, path)
