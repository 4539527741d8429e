"""The ctypes binding of libgaitsim's gym.h: finding the library and its data, prototypes."""

import ctypes
import ctypes.util
import os
import subprocess
from pathlib import Path

import numpy as np

_HERE = Path(__file__).resolve().parent
_REPO = _HERE.parent.parent  # python/gaitsim -> the repository, when run from the source tree


class GaitsimError(ValueError):
    """A failure reported by libgaitsim; the message is the C library's."""


def _candidates():
    """Where the library may be, in the order it is looked for."""
    env = os.environ.get("GAITSIM_LIBRARY")
    if env:
        yield env, "GAITSIM_LIBRARY"
        return
    yield str(_REPO / "build" / "libgaitsim.so"), "the build tree"
    found = ctypes.util.find_library("gaitsim")
    if found:
        yield found, "the installed prefix (ctypes.util.find_library)"
    try:
        libdir = subprocess.run(["pkg-config", "--variable=libdir", "gaitsim"], capture_output=True, text=True,
                                timeout=10).stdout.strip()
    except (OSError, subprocess.SubprocessError):
        libdir = ""
    if libdir:
        yield str(Path(libdir) / "libgaitsim.so"), "pkg-config gaitsim"


def _load():
    tried = []
    for path, origin in _candidates():
        if origin != "GAITSIM_LIBRARY" and "/" in path and not Path(path).exists():
            tried.append(f"{path} ({origin}: absent)")
            continue
        try:
            return ctypes.CDLL(path), path
        except OSError as e:
            tried.append(f"{path} ({origin}: {e})")
    raise ImportError("gaitsim: libgaitsim.so not found; build it (`make shared` in the gaitsim repository) or set "
                      "GAITSIM_LIBRARY to its path. Tried: " + "; ".join(tried))


lib, library_path = _load()


def data_root():
    """The folder holding models/ and data/: GAITSIM_DATA, else the repository the library
    was built in (build/..), else the installed prefix's share/gaitsim."""
    env = os.environ.get("GAITSIM_DATA")
    if env:
        return Path(env)
    libdir = Path(library_path).resolve().parent
    for root in (libdir.parent, _REPO, libdir.parent / "share" / "gaitsim"):
        if (root / "models" / "planar18.osim").exists():
            return root
    return libdir.parent / "share" / "gaitsim"


_c_float_p = ctypes.POINTER(ctypes.c_float)
_c_double_p = ctypes.POINTER(ctypes.c_double)
_c_ubyte_p = ctypes.POINTER(ctypes.c_ubyte)
_c_int32_p = ctypes.POINTER(ctypes.c_int32)
_c_uint64_p = ctypes.POINTER(ctypes.c_uint64)
_vp = ctypes.c_void_p


def _proto(name, restype, *argtypes):
    f = getattr(lib, name)
    f.restype = restype
    f.argtypes = list(argtypes)


_proto("gs_gym_create", _vp, ctypes.POINTER(ctypes.c_char_p), ctypes.POINTER(ctypes.c_char_p), ctypes.c_int,
       ctypes.c_int, ctypes.c_int, ctypes.c_int, ctypes.c_char_p, ctypes.c_size_t)
_proto("gs_gym_free", None, _vp)
_proto("gs_gym_error", ctypes.c_char_p, _vp)
for _n in ("num_envs", "obs_size", "action_size", "muscle_count"):
    _proto("gs_gym_" + _n, ctypes.c_int, _vp)
_proto("gs_gym_control_dt", ctypes.c_double, _vp)
_proto("gs_gym_episode_s", ctypes.c_double, _vp)
_proto("gs_gym_setting", ctypes.c_char_p, _vp, ctypes.c_char_p)
_proto("gs_gym_obs_name", ctypes.c_char_p, _vp, ctypes.c_int, ctypes.c_char_p, ctypes.c_size_t)
_proto("gs_gym_action_name", ctypes.c_char_p, _vp, ctypes.c_int, ctypes.c_char_p, ctypes.c_size_t)
_proto("gs_gym_reset", ctypes.c_int, _vp, _c_uint64_p, _c_ubyte_p, _c_float_p)
_proto("gs_gym_step", ctypes.c_int, _vp, _c_float_p, _c_float_p, _c_float_p, _c_ubyte_p, _c_ubyte_p, _c_double_p,
       _c_int32_p)
_proto("gs_gym_render", ctypes.c_int, _vp, ctypes.c_int, ctypes.c_int, ctypes.c_int, _c_ubyte_p)
_proto("gs_gym_policy_load", _vp, ctypes.c_char_p, ctypes.c_char_p, ctypes.c_size_t)
_proto("gs_gym_policy_free", None, _vp)
_proto("gs_gym_policy_error", ctypes.c_char_p, _vp)
_proto("gs_gym_policy_obs_size", ctypes.c_int, _vp)
_proto("gs_gym_policy_action_size", ctypes.c_int, _vp)
_proto("gs_gym_policy_act", ctypes.c_int, _vp, _vp, _c_float_p, ctypes.c_int, _c_float_p)

NREWARD = 8
REWARD_NAMES = tuple(v.decode() for v in (ctypes.c_char_p * NREWARD).in_dll(lib, "gs_gym_reward_names"))
FALL_CAUSES = ("none", "pelvis_low", "body_contact", "unstable")  # gs_fall_cause's values


def ptr(a, ctype):
    """The buffer of a C-contiguous NumPy array of the right dtype, as ctype (no copy)."""
    return a.ctypes.data_as(ctypes.POINTER(ctype))


def as_rows(x, dtype, rows, cols, what):
    """x as a C-contiguous (rows, cols) array of dtype: the caller's own buffer when it is
    one already (no copy), else a converted copy; a wrong shape raises ValueError."""
    a = np.ascontiguousarray(x, dtype=dtype)
    if a.size != rows * cols or (a.ndim > 1 and a.shape[-1] != cols):
        raise ValueError(f"{what}: expected {rows} x {cols} values, got shape {np.shape(x)}")
    return a.reshape(rows, cols)


def check(rc, handle, error_fn):
    if rc != 0:
        raise GaitsimError(error_fn(handle).decode(errors="replace"))


class Task:
    """Owner of a gs_gym handle: N environments of one task (gym.h)."""

    def __init__(self, keys, num_envs, threads, autoreset):
        items = [(str(k), _value_text(v)) for k, v in keys.items() if v is not None]
        ks = (ctypes.c_char_p * max(len(items), 1))(*[k.encode() for k, _ in items])
        vs = (ctypes.c_char_p * max(len(items), 1))(*[v.encode() for _, v in items])
        err = ctypes.create_string_buffer(4096)
        self.handle = lib.gs_gym_create(ks, vs, len(items), int(num_envs), int(threads), int(bool(autoreset)), err,
                                        len(err))
        if not self.handle:
            raise GaitsimError(err.value.decode(errors="replace"))
        h = self.handle
        self.num_envs = lib.gs_gym_num_envs(h)
        self.obs_size = lib.gs_gym_obs_size(h)
        self.action_size = lib.gs_gym_action_size(h)
        self.muscle_count = lib.gs_gym_muscle_count(h)
        self.dt = lib.gs_gym_control_dt(h)
        self.episode_s = lib.gs_gym_episode_s(h)
        self.settings = {k: lib.gs_gym_setting(h, k.encode()).decode() for k in ("model", "reference", "objective",
                                                                                  "terrain")}
        buf = ctypes.create_string_buffer(256)
        self.obs_names = [lib.gs_gym_obs_name(h, i, buf, len(buf)).decode() for i in range(self.obs_size)]
        self.action_names = [lib.gs_gym_action_name(h, i, buf, len(buf)).decode() for i in range(self.action_size)]

    def reset(self, seeds=None, mask=None, obs=None):
        n = self.num_envs
        if obs is None:
            obs = np.zeros((n, self.obs_size), dtype=np.float32)
        s = None if seeds is None else np.ascontiguousarray(seeds, dtype=np.uint64)
        m = None if mask is None else np.ascontiguousarray(mask, dtype=np.uint8)
        check(lib.gs_gym_reset(self.handle, None if s is None else ptr(s, ctypes.c_uint64),
                               None if m is None else ptr(m, ctypes.c_ubyte), ptr(obs, ctypes.c_float)),
              self.handle, lib.gs_gym_error)
        return obs

    def step(self, actions):
        """One step of every environment; fresh output arrays (none aliases an earlier step's)."""
        n = self.num_envs
        a = as_rows(actions, np.float32, n, self.action_size, "actions")
        obs = np.empty((n, self.obs_size), dtype=np.float32)
        rew = np.empty(n, dtype=np.float32)
        term = np.empty(n, dtype=np.uint8)
        trunc = np.empty(n, dtype=np.uint8)
        comp = np.empty((n, NREWARD), dtype=np.float64)
        fall = np.empty(n, dtype=np.int32)
        check(lib.gs_gym_step(self.handle, ptr(a, ctypes.c_float), ptr(obs, ctypes.c_float), ptr(rew, ctypes.c_float),
                              ptr(term, ctypes.c_ubyte), ptr(trunc, ctypes.c_ubyte), ptr(comp, ctypes.c_double),
                              ptr(fall, ctypes.c_int32)), self.handle, lib.gs_gym_error)
        return obs, rew, term.astype(bool), trunc.astype(bool), comp, fall

    def render(self, i, width, height):
        rgb = np.empty((height, width, 3), dtype=np.uint8)
        check(lib.gs_gym_render(self.handle, int(i), int(width), int(height), ptr(rgb, ctypes.c_ubyte)), self.handle,
              lib.gs_gym_error)
        return rgb

    def close(self):
        if getattr(self, "handle", None):
            lib.gs_gym_free(self.handle)
            self.handle = None

    __del__ = close


def _value_text(v):
    """A task key's value as gaitsim-train reads it: lists comma-separated, booleans 0/1."""
    if isinstance(v, (bool, np.bool_)):
        return "1" if v else "0"
    if isinstance(v, (list, tuple, np.ndarray)):
        return ",".join(_value_text(x) for x in v)
    if isinstance(v, (float, np.floating)):
        return repr(float(v))  # the shortest text that reads back to the same double
    if isinstance(v, np.integer):
        return str(int(v))
    return str(v)
