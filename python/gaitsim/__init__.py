"""gaitsim: Gymnasium environments over libgaitsim, the C gait simulator (docs/python.md).

    import gymnasium as gym, gaitsim
    env = gym.make("gaitsim/Planar18Walk-v0", episode_s=10)
    vec = gym.make_vec("gaitsim/Planar18Walk-v0", num_envs=8, vectorization_mode="vector_entry_point")
    policy = gaitsim.Policy.load("data/controllers/planar18_standard.ckpt")
"""

import gymnasium as gym

from ._lib import FALL_CAUSES, REWARD_NAMES, GaitsimError, data_root, library_path
from .env import GaitEnv
from .png import save_png
from .policy import Policy
from .vector import GaitVectorEnv

__version__ = "0.1.0"
__all__ = ["GaitEnv", "GaitVectorEnv", "Policy", "GaitsimError", "save_png", "REWARD_NAMES", "FALL_CAUSES",
           "data_root", "library_path"]

for _id, _model in (("gaitsim/Planar18Walk-v0", "models/planar18.osim"),
                    ("gaitsim/FullBody92Walk-v0", "models/fullbody92.osim")):
    if _id not in gym.registry:
        gym.register(_id, entry_point="gaitsim.env:GaitEnv", vector_entry_point="gaitsim.vector:GaitVectorEnv",
                     kwargs={"model": _model})
