"""FireTruckAttitude: a 13-DOF water-tower fire truck with spray and active suspension.

Importing the package registers ``FireTruckAttitude-v0`` (single env and its native vector
twin) with Gymnasium; the env modules themselves are imported only when an env is made.
"""

from gymnasium.envs.registration import register, registry

ENV_ID = "FireTruckAttitude-v0"
MAX_EPISODE_STEPS = 1000
"""10 s at the default 10 ms control step: the paper's simulation time."""

if ENV_ID not in registry:
    register(
        id=ENV_ID,
        entry_point="truck_env.env:FireTruckAttitudeEnv",
        vector_entry_point="truck_env.vector_env:FireTruckAttitudeVectorEnv",
        max_episode_steps=MAX_EPISODE_STEPS,
    )

__all__ = ["ENV_ID", "MAX_EPISODE_STEPS"]
