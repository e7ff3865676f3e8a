"""The jet geometry of ``docs/model.md`` drawn from the code (both ``BoomParams.geometry``).

``python -m experiments.geometry_figure [PATH]`` (default ``docs/figures/jet_geometry.png``):
side view (x–z) and top view (x–y) of the axles, the boom hinge, the boom, the nozzle and the
direction of the water and of the reaction on the truck, at the Table 1 pose, for the default
``"paper"`` geometry (eqs 3–5) and the ``"rear_hinge"`` option. Everything drawn comes from
:mod:`truck_env.physics.spray` and the parameters, so the figure cannot disagree with the physics.
"""

from __future__ import annotations

import sys
from pathlib import Path

from truck_env.physics.params import BoomParams, VehicleParams
from truck_env.physics.spray import (
    BoomPose,
    hinge_position_m,
    jet_lever_arms,
    nozzle_position_m,
    reaction_direction,
)

ARROW_M = 4.0
"""Drawn length of the water and reaction arrows [m] (directions only)."""
DEFAULT_PATH = Path("docs/figures/jet_geometry.png")


def plot_jet_geometry(path: Path = DEFAULT_PATH) -> Path:
    import matplotlib

    matplotlib.use("Agg", force=True)
    import matplotlib.pyplot as plt

    v = VehicleParams()
    fig, axes = plt.subplots(2, 2, figsize=(11.0, 9.0), layout="constrained",
                             height_ratios=(2.2, 1.0))
    for col, geometry in enumerate(("paper", "rear_hinge")):
        boom = BoomParams(geometry=geometry)
        pose = BoomPose.nominal(boom)
        hinge, nozzle = hinge_position_m(boom), nozzle_position_m(boom, pose)
        react = reaction_direction(boom, pose)
        arms = jet_lever_arms(boom, pose)
        for row, (i, j, ylabel) in enumerate(((0, 2, "z up [m]"), (0, 1, "y left [m]"))):
            ax = axes[row, col]
            axle_x = sorted(set(v.wheel_x_m))
            if j == 2:
                ax.plot(axle_x, [-1.0] * 3, "ks", ms=9, label="axles")
            else:
                for x in axle_x:
                    ax.plot([x, x], [-v.track_m / 2, v.track_m / 2], "k-", lw=3)
            ax.plot([0.0], [0.0], "k+", ms=14, mew=2, label="chassis CG")
            ax.plot([hinge[i], nozzle[i]], [hinge[j], nozzle[j]], "-", color="tab:orange", lw=3,
                    label="boom")
            ax.plot([hinge[i]], [hinge[j]], "o", color="tab:orange", ms=8, label="hinge")
            ax.annotate("", xy=(nozzle[i] - ARROW_M * react[i], nozzle[j] - ARROW_M * react[j]),
                        xytext=(nozzle[i], nozzle[j]),
                        arrowprops={"arrowstyle": "->", "color": "tab:blue", "lw": 2})
            ax.annotate("", xy=(nozzle[i] + ARROW_M * react[i], nozzle[j] + ARROW_M * react[j]),
                        xytext=(nozzle[i], nozzle[j]),
                        arrowprops={"arrowstyle": "->", "color": "tab:red", "lw": 2})
            ends = [nozzle - ARROW_M * react, nozzle + ARROW_M * react]
            ax.plot([e[i] for e in ends], [e[j] for e in ends], alpha=0.0)  # into the limits
            ax.plot([], [], color="tab:blue", label="water")
            ax.plot([], [], color="tab:red", label="reaction on the truck")
            ax.set(xlabel="x forward [m]", ylabel=ylabel)
            ax.set_aspect("equal", adjustable="datalim")
            ax.grid(alpha=0.3)
            view = "side view" if j == 2 else "top view"
            ax.set_title(f'{geometry!r} ({view}): per N  F_z {arms[0]:+.3f}, '
                         f'M_θ {arms[1]:+.3f} m, M_φ {arms[2]:+.3f} m', fontsize=9)
        axes[0, col].legend(fontsize=7, loc="upper right", frameon=False)
    fig.suptitle("Jet geometry at the Table 1 pose (δ 85°, γ 0°, α 20°, β 45°): default "
                 "'paper' = eqs 3–5; option 'rear_hinge'", fontsize=10)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=100)
    plt.close(fig)
    return path


def main(argv: list[str] | None = None) -> int:
    args = sys.argv[1:] if argv is None else argv
    if len(args) > 1 or (args and args[0].startswith("-")):
        print(__doc__.strip().splitlines()[2], file=sys.stderr)
        return 2
    print(plot_jet_geometry(Path(args[0]) if args else DEFAULT_PATH))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
