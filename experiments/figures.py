"""PNG analogues of the paper's Figures 4–9 and 13–14 from recorded trajectories.

matplotlib is imported lazily (Agg backend), so importing the harness costs nothing without it.
Every figure is drawn from :class:`experiments.rollout.Trajectory` arrays in display units.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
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


def _save(fig: Any, path: Path) -> Path:
    path.parent.mkdir(parents=True, exist_ok=True)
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


def plot_quantity(trajs: Mapping[str, Trajectory], quantity: str, path: Path,
                  title: str, exclude_before_s: float = 0.0) -> Path:
    """One attitude quantity of every controller on one plot (Figs 5b, 6, 8, 9, 13, 14).

    ``exclude_before_s`` > 0 shades the start-up that the metrics leave out."""
    if quantity not in QUANTITY_AXES:
        raise ValueError(f"plot_quantity: quantity = {quantity!r}; allowed: "
                         f"{tuple(QUANTITY_AXES)}")
    if not trajs:
        raise ValueError("plot_quantity: no trajectories to plot")
    field, label, factor = QUANTITY_AXES[quantity]
    plt = _pyplot()
    fig, ax = plt.subplots(figsize=(8, 3.6))
    for name, traj in trajs.items():
        ax.plot(traj.time_s, factor * getattr(traj, field), lw=1.0, label=name)
    if exclude_before_s > 0.0:
        ax.axvspan(0.0, exclude_before_s, color="0.85", zorder=0,
                   label="start-up, not in the metrics")
    ax.set_xlabel("time [s]")
    ax.set_ylabel(label)
    ax.set_title(title, fontsize=10)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8, ncol=min(4, len(trajs)), loc="best")
    return _save(fig, path)


def plot_sensitivity(series: Mapping[str, tuple[list[float], dict[str, list[float]]]],
                     path: Path, log_x: frozenset[str] = frozenset()) -> Path:
    """MADRC-over-ADRC RMS reduction [%] per quantity against each swept parameter.

    ``series``: parameter label -> (x values, {quantity: reductions [%]}); labels in
    ``log_x`` get a logarithmic x axis."""
    plt = _pyplot()
    n = len(series)
    if n == 0:
        raise ValueError("plot_sensitivity: no series")
    fig, axes = plt.subplots(1, n, figsize=(4 * n, 3.4), squeeze=False)
    for ax, (param, (x, ys)) in zip(axes[0], series.items(), strict=True):
        for q, y in ys.items():
            ax.plot(x, y, marker="o", lw=1.2, label=q)
        ax.axhline(0.0, color="k", lw=0.6)
        if param in log_x:
            ax.set_xscale("log")
        ax.set_xlabel(param)
        ax.set_ylabel("MADRC vs ADRC RMS reduction [%]")
        ax.grid(alpha=0.3)
        ax.legend(fontsize=8)
    return _save(fig, path)
