"""gaitsim.GaitVectorEnv: N environments of the C gait task stepped in one call on the C
library's threads (docs/python.md)."""

import os

import numpy as np
from gymnasium.vector import AutoresetMode, VectorEnv
from gymnasium.vector.utils import batch_space

from ._lib import FALL_CAUSES, REWARD_NAMES, Task
from .env import check_seed, spaces, task_keys

_FALL_NAMES = np.array(FALL_CAUSES)


class GaitVectorEnv(VectorEnv):
    """num_envs environments of one task on threads threads (default: the CPUs, at most
    num_envs), stacked arrays in and out, Gymnasium's next-step autoreset: the step after
    an episode's end resets that environment (its action ignored) and returns its first
    observation with reward 0. reset(seed=s) seeds environment i with s + i, as
    SyncVectorEnv does, so environment i runs what GaitEnv reset with s + i runs.
    The other arguments are GaitEnv's; infos hold the reward components and fall_cause
    as arrays (with Gymnasium's "_key" masks)."""

    metadata = {"render_modes": ["rgb_array"], "render_fps": 100, "autoreset_mode": AutoresetMode.NEXT_STEP}

    def __init__(self, num_envs=1, threads=None, model="planar18", objective=None, terrain=None, seed=None,
                 render_mode=None, render_size=(480, 320), **keys):
        if render_mode not in (None, "rgb_array"):
            raise ValueError(f"render_mode must be None or 'rgb_array', got {render_mode!r}")
        if threads is None:
            threads = max(1, min(int(num_envs), os.cpu_count() or 1))
        self._task = Task(task_keys(model, objective, terrain, seed, keys), num_envs=num_envs, threads=threads,
                          autoreset=True)
        self.num_envs = self._task.num_envs
        self.threads = threads
        self.single_observation_space, self.single_action_space = spaces(self._task)
        self.observation_space = batch_space(self.single_observation_space, self.num_envs)
        self.action_space = batch_space(self.single_action_space, self.num_envs)
        self.render_mode = render_mode
        self.render_size = (int(render_size[0]), int(render_size[1]))
        self.dt = self._task.dt
        self.metadata = dict(self.metadata, render_fps=int(round(1.0 / self.dt)))
        self.settings = self._task.settings
        self._mask = np.ones(self.num_envs, dtype=bool)

    def reset(self, *, seed=None, options=None):
        if isinstance(seed, (list, tuple, np.ndarray)):
            if len(seed) != self.num_envs:
                raise ValueError(f"reset: {len(seed)} seeds for {self.num_envs} environments")
            for s in seed:
                check_seed(s)
            if any(s is None for s in seed):
                raise ValueError("reset: a list of seeds must give every environment one")
            seeds = [int(s) for s in seed]
        else:
            check_seed(seed)
            if seed is not None:
                super().reset(seed=seed)
            seeds = None if seed is None else [int(seed) + i for i in range(self.num_envs)]
        mask = None if options is None else options.get("reset_mask")
        if mask is not None:
            mask = np.asarray(mask, dtype=bool)
            if mask.shape != (self.num_envs,):
                raise ValueError(f"reset: reset_mask must have shape ({self.num_envs},), got {mask.shape}")
        obs = self._task.reset(seeds=seeds, mask=mask)
        return obs, {}

    def step(self, actions):
        obs, rew, term, trunc, comp, fall = self._task.step(actions)
        infos = {}
        for k, name in enumerate(REWARD_NAMES):
            infos[name] = comp[:, k]
            infos["_" + name] = self._mask.copy()
        infos["fall_cause"] = _FALL_NAMES[fall]
        infos["_fall_cause"] = self._mask.copy()
        return obs, rew, term, trunc, infos

    def render(self):
        if self.render_mode != "rgb_array":
            return None
        return tuple(self._task.render(i, *self.render_size) for i in range(self.num_envs))

    def close_extras(self, **kwargs):
        if hasattr(self, "_task"):  # absent when __init__ failed
            self._task.close()
