"""Coax behind the ego of a highway-env environment (the ``[gym]`` extra).

    import gymnasium, highway_env  # noqa: F401 (registers the envs)
    from coax_client.gym import CoaxEnv, add_follower, highway_idm

    env = gymnasium.make("highway-v0", config={"vehicles_count": 10, "simulation_frequency": 10,
                                               "policy_frequency": 10,
                                               "action": {"type": "ContinuousAction", "lateral": False}})
    env = CoaxEnv(env, "http://127.0.0.1:8080", highway_idm(),
                  watch=lambda e: add_follower(e, gap=30, speed=20, target_speed=26))
    obs, info = env.reset(seed=1)
    for _ in range(200):
        obs, reward, terminated, truncated, info = env.step()
    print(info["coax"]["estimate"]["mean"], info["coax"]["models"])

The wrapper: coax_client/gym/wrapper.py; the preset for highway-env's IDMVehicle:
preset.py; the state conversion and its gap conventions: state.py; every access to
highway-env's internals: internals.py.
"""

from .internals import add_follower
from .preset import Preset, highway_idm
from .state import coax_state
from .wrapper import CoaxEnv, Schedule, idm_mass, watch_follower

__all__ = ["CoaxEnv", "Schedule", "Preset", "highway_idm", "add_follower", "coax_state", "idm_mass", "watch_follower"]
