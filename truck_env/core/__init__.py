"""The batched simulation: N trucks stepped together on precomputed maps and inputs.

:class:`truck_env.core.sim.TruckSim` and the machinery that makes numpy fast (fused and lean
control-step maps, the N = 1 fast path, chunked input refills with a compiled road
interpolation, BLAS thread limits; a base controller may run whole steps in its own compiled
loop, Contract 2), with what it computes per step: the reward terms, the termination causes, the
observation layout and the sensor chain. It imports :mod:`truck_env.physics` and nothing of
the env layer or of Gymnasium (``tests/test_layers.py`` checks it).
"""
