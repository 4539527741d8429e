"""gaitsim.Policy: a gaitsim checkpoint's controller (docs/python.md)."""

import ctypes

import numpy as np

from ._lib import GaitsimError, as_rows, check, lib, ptr
from .env import resolve_path


class Policy:
    """The policy of a checkpoint (gaitsim-train's checkpoint.bin, data/controllers/*.ckpt).

    act(obs): the policy mean of raw observations (the checkpoint's normaliser applied),
    obs one observation or a batch of rows. act(obs, env): the deterministic action
    gaitsim-eval runs on that environment's task (each excitation the mean of what the
    clipped Gaussian delivers), which reproduces gaitsim-eval's walks."""

    def __init__(self, handle, path):
        self._handle = handle
        self.path = path
        self.obs_size = lib.gs_gym_policy_obs_size(handle)
        self.action_size = lib.gs_gym_policy_action_size(handle)

    @classmethod
    def load(cls, path):
        path = resolve_path(path)
        err = ctypes.create_string_buffer(4096)
        h = lib.gs_gym_policy_load(str(path).encode(), err, len(err))
        if not h:
            raise GaitsimError(err.value.decode(errors="replace"))
        return cls(h, path)

    def act(self, obs, env=None):
        o = np.asarray(obs, dtype=np.float32)
        single = o.ndim == 1
        rows = 1 if single else (o.shape[0] if o.ndim == 2 else -1)
        if rows < 1:
            raise ValueError(f"act: expected one observation or rows of {self.obs_size}, got shape {o.shape}")
        task = None
        if env is not None:
            task = getattr(getattr(env, "unwrapped", env), "_task", None)
            if task is None:
                raise TypeError(f"act: env must be a gaitsim environment, got {type(env).__name__}")
        # rows of the env's observations: the C library says when they are not the policy's
        o = as_rows(o, np.float32, rows, task.obs_size if task else self.obs_size, "act: observations")
        out = np.empty((rows, self.action_size), dtype=np.float32)
        check(lib.gs_gym_policy_act(self._handle, task.handle if task else None, ptr(o, ctypes.c_float), rows,
                                    ptr(out, ctypes.c_float)), self._handle, lib.gs_gym_policy_error)
        return out[0] if single else out

    def close(self):
        if getattr(self, "_handle", None):
            lib.gs_gym_policy_free(self._handle)
            self._handle = None

    __del__ = close
