"""Short demo of the physics core: the passive truck under a 120 L/s jet switched on at 1 s.

Prints the attitude every second and the static solution it settles to. Run with
``python -m experiments.demo``.
"""

from __future__ import annotations

import argparse

import numpy as np

from truck_env.physics import plant, spray
from truck_env.physics.params import table1_params
from truck_env.physics.profiles import StepFlow


def main(argv: list[str] | None = None) -> None:
    argparse.ArgumentParser(prog="python -m experiments.demo",
                            description=__doc__.splitlines()[0]).parse_args(argv)
    params = table1_params()
    dp = plant.discretise(params)
    pose = spray.BoomPose.nominal(params.boom)
    flow = StepFlow(max_flow_lps=120.0, on_s=1.0, ramp_s=0.5)
    t = np.arange(0.0, 8.0, params.sim.plant_dt_s)
    force_n = spray.jet_reaction_force_n(flow(t), params.boom.outlet_area_m2,
                                         params.water.density_kg_m3)
    w = spray.jet_generalised_force(force_n, params.boom, pose)
    x = np.zeros(plant.N_STATE)
    zeros6 = np.zeros(6)
    print(" t [s]   heave [mm]   pitch [deg]   roll [deg]   jet [kN]")
    for k, tk in enumerate(t):
        x = dp.step(x, zeros6, zeros6, w[k])
        if k % 1000 == 999:
            print(f"{tk:5.1f}   {1e3 * x[0]:10.3f}   {np.degrees(x[1]):11.4f}   "
                  f"{np.degrees(x[2]):10.4f}   {force_n[k] / 1e3:8.3f}")
    _, _, f_jet = plant.input_matrices(params)
    q_static = np.linalg.solve(plant.stiffness_matrix(params), f_jet @ w[-1])
    print(f"static solution: heave {1e3 * q_static[0]:.3f} mm, pitch "
          f"{np.degrees(q_static[1]):.4f} deg, roll {np.degrees(q_static[2]):.4f} deg")


if __name__ == "__main__":
    main()
