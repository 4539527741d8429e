"""gaitsim.GaitEnv: the C gait task as a gymnasium.Env (docs/python.md)."""

import math
from pathlib import Path

import gymnasium as gym
import numpy as np

from ._lib import FALL_CAUSES, REWARD_NAMES, Task, data_root

MODELS = {"planar18": "models/planar18.osim", "fullbody92": "models/fullbody92.osim"}


def resolve_path(p):
    """A model, reference or checkpoint path: as given when it exists, else under the data
    root (the repository or the installed share/gaitsim); a bare model name is its .osim."""
    p = MODELS.get(str(p), str(p))
    if Path(p).exists() or Path(p).is_absolute():
        return p
    under = data_root() / p
    return str(under) if under.exists() else p


def task_keys(model, objective, terrain, seed, keys):
    """The gaitsim-train task keys of an environment (None: the task's default)."""
    out = {"model": resolve_path(model), "objective": objective, "terrain": terrain, "seed": seed}
    for k, v in keys.items():
        out[k] = resolve_path(v) if k == "reference" and v is not None else v
    return out


def spaces(task):
    """Observation and action spaces of one environment: excitations in [0, 1] (the task
    clips them there), PD target offsets in [-1, 1] rad (the task takes any value)."""
    obs = gym.spaces.Box(-np.inf, np.inf, shape=(task.obs_size,), dtype=np.float32)
    low = np.full(task.action_size, -1.0, dtype=np.float32)
    high = np.ones(task.action_size, dtype=np.float32)
    low[:task.muscle_count] = 0.0
    return obs, gym.spaces.Box(low, high, dtype=np.float32)


def check_seed(seed):
    if seed is not None and (not isinstance(seed, (int, np.integer)) or isinstance(seed, bool) or not 0 <= seed < 2**64):
        raise ValueError(f"seed must be an integer from 0 to 2**64 - 1 or None, got {seed!r}")


class GaitEnv(gym.Env):
    """One environment of gaitsim's gait task (the C task of gaitsim-train, through ctypes).

    model: "planar18", "fullbody92" or an .osim path; objective, terrain, seed and every
    other keyword: gaitsim-train's task keys (docs/training.md), e.g. episode_s=10,
    friction=(0.2, 0.8), reference_obs=1. seed is the seed key: it picks the episodes of
    reset() without a seed; reset(seed=s) always starts the same episode.
    info of a step: the reward components (r_pos ... r_total) and fall_cause."""

    metadata = {"render_modes": ["rgb_array"], "render_fps": 100}

    def __init__(self, model="planar18", objective=None, terrain=None, seed=None, render_mode=None,
                 render_size=(480, 320), **keys):
        if render_mode not in (None, "rgb_array"):
            raise ValueError(f"render_mode must be None or 'rgb_array', got {render_mode!r}")
        self._task = Task(task_keys(model, objective, terrain, seed, keys), num_envs=1, threads=1, autoreset=False)
        self.observation_space, self.action_space = spaces(self._task)
        self.render_mode = render_mode
        self.render_size = (int(render_size[0]), int(render_size[1]))
        self.dt = self._task.dt
        self.metadata = dict(self.metadata, render_fps=int(round(1.0 / self.dt)))
        self.settings = self._task.settings
        self.obs_names = self._task.obs_names
        self.action_names = self._task.action_names
        self.muscle_count = self._task.muscle_count
        self.max_episode_steps = int(math.ceil(self._task.episode_s / self.dt - 1e-9))

    def reset(self, *, seed=None, options=None):
        check_seed(seed)
        super().reset(seed=seed)
        obs = self._task.reset(seeds=None if seed is None else [seed])
        return obs[0], {}

    def step(self, action):
        obs, rew, term, trunc, comp, fall = self._task.step(np.asarray(action, dtype=np.float32).reshape(1, -1))
        info = {name: float(comp[0, k]) for k, name in enumerate(REWARD_NAMES)}
        info["fall_cause"] = FALL_CAUSES[fall[0]]
        return obs[0], float(rew[0]), bool(term[0]), bool(trunc[0]), info

    def render(self):
        if self.render_mode != "rgb_array":
            return None
        return self._task.render(0, *self.render_size)

    def close(self):
        self._task.close()
        super().close()
