"""The truck's physics, pure: parameters, plant, spray, prescribed profiles, roads, sensors and
their errors, the servo lag, and the paper's calibration.

Functions of numbers and numpy arrays only: nothing here imports Gymnasium, the batched
simulation (:mod:`truck_env.core`) or the env layer (``tests/test_layers.py`` checks it).
"""
