"""test_python.py: the gaitsim Python package against the C task (run by tests/test_python.sh
in its venv, with GAITSIM_LIBRARY and GAITSIM_TRACE set). Prints one PASS/FAIL line per
test, as the C tests do (tests/gs_test.h), and exits 1 when one failed."""

import os
import struct
import subprocess
import sys
import tempfile
import traceback
import warnings
import zlib
from pathlib import Path

import gymnasium as gym
import numpy as np
from gymnasium.utils.env_checker import check_env

import gaitsim

REPO = Path(__file__).resolve().parent.parent
TRACE = os.environ.get("GAITSIM_TRACE", str(REPO / "build" / "tests" / "gym_trace"))
PLANAR, FULLBODY = "models/planar18.osim", "models/fullbody92.osim"
CONTROLLER = "data/controllers/planar18_standard.ckpt"
STATUS = {(False, False): 0, (True, False): 1, (False, True): 2}  # gs_step_status


class Failed(Exception):
    pass


def check(cond, what):
    if not cond:
        raise Failed(what)


def c_trace(args):
    """Runs tests/gym_trace.c with args; its trace as (first obs, [(obs, reward, status, fall)])."""
    with tempfile.TemporaryDirectory() as d:
        out = os.path.join(d, "trace.bin")
        r = subprocess.run([TRACE] + [str(a) for a in args] + [out], capture_output=True, text=True, cwd=REPO)
        check(r.returncode == 0, f"gym_trace failed: {r.stderr.strip()}")
        b = open(out, "rb").read()
    D, _ = struct.unpack_from("ii", b, 0)
    first = np.frombuffer(b, np.float32, D, 8)
    steps, off, rec = [], 8 + 4 * D, 4 * D + 12
    while off + rec <= len(b):
        obs = np.frombuffer(b, np.float32, D, off)
        reward, status, fall = struct.unpack_from("<fii", b, off + 4 * D)
        steps.append((obs, np.float32(reward), status, fall))
        off += rec
    return first, steps


def same_bits(a, b):
    a, b = np.asarray(a, np.float32), np.asarray(b, np.float32)
    return a.shape == b.shape and a.tobytes() == b.tobytes()


def compare(py_first, py_steps, c_first, c_steps, what):
    check(same_bits(py_first, c_first), f"{what}: first observations differ")
    check(len(py_steps) == len(c_steps), f"{what}: {len(py_steps)} steps in Python, {len(c_steps)} in C")
    for t, ((po, pr, ps, pf), (co, cr, cs, cf)) in enumerate(zip(py_steps, c_steps)):
        check(same_bits(po, co), f"{what}: step {t}: observations differ (max |d| {np.max(np.abs(po - co)):.3g})")
        check(same_bits(pr, cr), f"{what}: step {t}: reward {pr!r} in Python, {cr!r} in C")
        check(ps == cs, f"{what}: step {t}: status {ps} in Python, {cs} in C")
        check(ps != 1 or pf == gaitsim.FALL_CAUSES[cf], f"{what}: step {t}: fall {pf} in Python, {cf} in C")


def run_python(env, seed, actions=None, policy=None, noise=None):
    """An episode from reset(seed): the given actions, or the policy's (plus noise rows);
    returns first obs, steps as compare() takes them, and the actions taken."""
    obs, _ = env.reset(seed=seed)
    first, steps, taken = obs.copy(), [], []
    for t in range(len(actions) if actions is not None else len(noise) if noise is not None else 10**9):
        a = actions[t] if actions is not None else policy.act(obs, env)
        if noise is not None:
            a = (a + noise[t]).astype(np.float32)
        obs, r, term, trunc, info = env.step(a)
        taken.append(np.asarray(a, np.float32))
        steps.append((obs.copy(), np.float32(r), STATUS[(term, trunc)], info["fall_cause"]))
        if term or trunc:
            break
    return first, steps, np.array(taken, np.float32)


def test_installed_package_and_library_lookup():
    check("site-packages" in gaitsim.__file__, f"gaitsim imported from {gaitsim.__file__}, not the venv's install")
    check(Path(gaitsim.library_path).resolve() == Path(os.environ["GAITSIM_LIBRARY"]).resolve(),
          f"library {gaitsim.library_path}")
    env = dict(os.environ, PYTHONPATH=str(REPO / "python"))
    env.pop("GAITSIM_LIBRARY", None)
    r = subprocess.run([sys.executable, "-c", "import gaitsim; print(gaitsim.library_path)"], capture_output=True,
                       text=True, env=env, cwd="/")
    check(r.returncode == 0, r.stderr)
    check(Path(r.stdout.strip()).resolve() == (REPO / "build" / "libgaitsim.so").resolve(),
          f"from the source tree: {r.stdout.strip()}, not the build tree's library")


def test_check_env_passes():
    for model in (PLANAR, FULLBODY):
        env = gaitsim.GaitEnv(model=model, render_mode="rgb_array")
        with warnings.catch_warnings(record=True) as w:
            warnings.simplefilter("always")
            check_env(env, skip_render_check=False)
        print(f"  check_env {model}: passed, {len(w)} warnings{': ' if w else ''}"
              f"{'; '.join(sorted(set(str(x.message).split('WARN: ')[-1][:60] for x in w)))}")
        env.close()


def test_make_and_make_vec():
    env = gym.make("gaitsim/Planar18Walk-v0", episode_s=10)
    check(env.unwrapped.max_episode_steps == 1000, f"episode of {env.unwrapped.max_episode_steps} steps")
    check(env.observation_space.shape == (27,) and env.action_space.shape == (18,), "planar18 sizes")
    env.close()
    env = gaitsim.GaitEnv(episode_s=np.float64(0.25), reference_obs=np.True_, friction=np.array([0.5, 0.7]))
    check(env.max_episode_steps == 25 and env.observation_space.shape == (30,), "NumPy values as task keys")
    env.close()
    env = gym.make("gaitsim/FullBody92Walk-v0")
    check(env.observation_space.shape == (72,) and env.action_space.shape == (100,),
          f"fullbody92 sizes {env.observation_space.shape} {env.action_space.shape}")
    env.close()
    vec = gym.make_vec("gaitsim/Planar18Walk-v0", num_envs=3, vectorization_mode="vector_entry_point", threads=2)
    check(isinstance(vec.unwrapped, gaitsim.GaitVectorEnv), f"make_vec gave {type(vec)}")
    obs, _ = vec.reset(seed=1)
    check(obs.shape == (3, 27) and vec.action_space.shape == (3, 18), f"vector shapes {obs.shape}")
    obs, rew, term, trunc, info = vec.step(vec.action_space.sample())
    check(rew.shape == (3,) and info["r_track"].shape == (3,) and info["fall_cause"].shape == (3,), "vector infos")
    vec.close()
    # without `import gaitsim`: Gymnasium's "module:id" form imports the package first
    r = subprocess.run([sys.executable, "-c", "import gymnasium as gym; e = gym.make('gaitsim:gaitsim/Planar18Walk-v0');"
                        " print(e.observation_space.shape)"], capture_output=True, text=True, cwd=REPO)
    check(r.returncode == 0 and r.stdout.strip() == "(27,)", f"gym.make('gaitsim:...'): {r.stdout} {r.stderr[-300:]}")


def test_python_env_equals_c_env_over_200_steps():
    # planar18: the shipped controller plus noise, 200 steps; fullbody92: small random actions
    rng = np.random.default_rng(17)
    policy = gaitsim.Policy.load(CONTROLLER)
    env = gaitsim.GaitEnv(model=PLANAR, reference_obs=1, episode_s=2.5)
    noise = rng.normal(0, 0.05, (200, 18)).astype(np.float32)
    first, steps, actions = run_python(env, 42, policy=policy, noise=noise)
    steps, actions = steps[:200], actions[:200]
    check(len(steps) == 200, f"planar18 ended after {len(steps)} steps")
    with tempfile.NamedTemporaryFile(suffix=".bin") as f:
        actions.tofile(f.name)
        c_first, c_steps = c_trace(["actions", PLANAR, "data/walk_planar18.mot", 2.5, 42, 1, f.name])
    check(len(c_steps) == 200, f"C: {len(c_steps)} steps")
    compare(first, steps, c_first, c_steps, "planar18")
    env.close()
    env = gaitsim.GaitEnv(model=FULLBODY)
    a = np.concatenate([rng.uniform(0, 0.1, (200, 92)), rng.normal(0, 0.05, (200, 8))], axis=1).astype(np.float32)
    first, steps, actions = run_python(env, 7, actions=a)
    with tempfile.NamedTemporaryFile(suffix=".bin") as f:
        actions.tofile(f.name)
        c_first, c_steps = c_trace(["actions", FULLBODY, "data/walk_fullbody92.mot", 2.0, 7, 0, f.name])
    compare(first, steps, c_first, c_steps, "fullbody92")
    print(f"  planar18: 200 steps, fullbody92: {len(steps)} steps ({'fell' if steps[-1][2] == 1 else 'time limit'}),"
          " observations and rewards equal bit for bit")
    env.close()


def test_vector_env_equals_single_envs():
    n, T = 3, 130
    vec = gaitsim.GaitVectorEnv(num_envs=n, threads=2, model=PLANAR, episode_s=0.5, seed=5)
    singles = [gaitsim.GaitEnv(model=PLANAR, episode_s=0.5, seed=5) for _ in range(n)]
    rng = np.random.default_rng(3)
    actions = rng.uniform(0, 0.3, (T, n, 18)).astype(np.float32)
    vobs, _ = vec.reset(seed=100)
    done = [False] * n
    for i, e in enumerate(singles):
        o, _ = e.reset(seed=100 + i)
        check(same_bits(o, vobs[i]), f"env {i}: first observation differs")
    resets = 0
    for t in range(T):
        vobs, vrew, vterm, vtrunc, vinfo = vec.step(actions[t])
        for i, e in enumerate(singles):
            if done[i]:  # next-step autoreset: the single env starts its next episode
                o, _ = e.reset()
                r, term, trunc, info = 0.0, False, False, {"r_track": 0.0}
                resets += 1
            else:
                o, r, term, trunc, info = e.step(actions[t, i])
            check(same_bits(o, vobs[i]), f"step {t}, env {i}: observations differ")
            check(same_bits(r, vrew[i]) and term == vterm[i] and trunc == vtrunc[i], f"step {t}, env {i}: rewards/flags")
            check(info["r_track"] == vinfo["r_track"][i], f"step {t}, env {i}: r_track")
            done[i] = term or trunc
    check(resets >= n * 2, f"only {resets} autoresets in {T} steps")
    print(f"  {n} envs on 2 threads, {T} steps, {resets} autoresets: equal to {n} single envs bit for bit")
    vec.close()


def test_controller_walks_10_s_and_equals_the_c_loop():
    policy = gaitsim.Policy.load(CONTROLLER)
    env = gym.make("gaitsim/Planar18Walk-v0", reference_obs=1, episode_s=10, render_mode="rgb_array")
    first, steps, _ = run_python(env, 11, policy=policy)
    check(len(steps) == 1000 and steps[-1][2] == 2, f"fell after {len(steps)} steps ({steps[-1][3]})")
    r_mean = float(np.mean([s[1] for s in steps]))
    check(r_mean > 0.9, f"mean reward {r_mean:.3f}")
    c_first, c_steps = c_trace(["policy", PLANAR, "data/walk_planar18.mot", CONTROLLER, 10, 11])
    compare(first, steps, c_first, c_steps, "controller")
    frame = env.render()
    check(frame.shape == (320, 480, 3) and frame.dtype == np.uint8 and len(np.unique(frame.reshape(-1, 3), axis=0)) > 3,
          f"frame {frame.shape} {frame.dtype}")
    with tempfile.TemporaryDirectory() as d:
        p = os.path.join(d, "strip.png")
        gaitsim.save_png(p, [frame, frame])
        b = open(p, "rb").read()
        w, h = struct.unpack(">II", b[16:24])
        idat = b[b.index(b"IDAT") + 4:b.index(b"IEND") - 8]
        check(b[:8] == b"\x89PNG\r\n\x1a\n" and (w, h) == (960, 320) and len(zlib.decompress(idat)) == 320 * (1 + 960 * 3),
              "PNG strip")
    print(f"  walked 10 s (1000 steps, mean reward {r_mean:.3f}), the same trajectory as the C loop bit for bit")
    env.close()


def raises(fn, exc, *fragments):
    try:
        fn()
    except exc as e:
        msg = str(e)
        for f in fragments:
            check(f in msg, f"message {msg!r} lacks {f!r}")
        return msg
    raise Failed(f"{fn} raised nothing")


def test_bad_arguments_raise_with_the_c_message():
    E = gaitsim.GaitsimError
    msgs = [
        raises(lambda: gaitsim.GaitEnv(episode_s="abc"), E, "episode_s expects a number"),
        raises(lambda: gaitsim.GaitEnv(model="no/such.osim"), E, "no/such.osim"),
        raises(lambda: gaitsim.GaitEnv(objective="FAST"), E, "objective expects standard"),
        raises(lambda: gaitsim.GaitEnv(terrain="lava"), E, "terrain expects"),
        raises(lambda: gaitsim.GaitEnv(friction=(0.8, 0.2)), E, "lo <= hi"),
        raises(lambda: gaitsim.GaitEnv(colour="red"), E, "unknown key \"colour\""),
        raises(lambda: gaitsim.GaitEnv(lr=0.1), E, "lr is a training setting"),
        raises(lambda: gaitsim.GaitVectorEnv(num_envs=0), E, "num_envs must be"),
        raises(lambda: gaitsim.Policy.load("no_such.ckpt"), E, "no_such.ckpt"),
        raises(lambda: gaitsim.Policy.load("models/planar18.osim"), E, "planar18.osim"),
    ]
    env = gaitsim.GaitEnv(model=PLANAR)
    msgs.append(raises(lambda: env.step(np.zeros(18)), E, "never reset"))
    env.reset(seed=1)
    msgs.append(raises(lambda: env.step(np.zeros(5)), ValueError, "expected 1 x 18"))
    msgs.append(raises(lambda: env.reset(seed=-1), ValueError, "seed must be"))
    policy = gaitsim.Policy.load(CONTROLLER)
    msgs.append(raises(lambda: policy.act(np.zeros(27, np.float32), env), E, "observation 30", "reference_obs = 0"))
    msgs.append(raises(lambda: policy.act(np.zeros(27, np.float32)), ValueError, "expected 1 x 30"))
    short = gaitsim.GaitEnv(model=PLANAR, episode_s=0.02)
    short.reset(seed=1)
    short.step(np.zeros(18))
    _, _, _, trunc, _ = short.step(np.zeros(18))
    check(trunc, "a 0.02 s episode not truncated after 2 steps")
    msgs.append(raises(lambda: short.step(np.zeros(18)), E, "call reset before stepping again"))
    check(issubclass(E, ValueError), "GaitsimError is a ValueError")
    print("  e.g. " + msgs[0])


TESTS = [test_installed_package_and_library_lookup, test_check_env_passes, test_make_and_make_vec,
         test_python_env_equals_c_env_over_200_steps, test_vector_env_equals_single_envs,
         test_controller_walks_10_s_and_equals_the_c_loop, test_bad_arguments_raise_with_the_c_message]


def main():
    failed = 0
    for t in TESTS:
        try:
            t()
            print(f"PASS python_{t.__name__[5:]}", flush=True)
        except Exception as e:  # a failed check or a crash of the test: both fail it
            failed += 1
            detail = str(e) if isinstance(e, Failed) else traceback.format_exc()
            print(f"  {detail}\nFAIL python_{t.__name__[5:]}", flush=True)
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
