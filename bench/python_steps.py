"""python_steps.py: environment steps per second through the Python package (run by
scripts/bench_python.sh; docs/python.md has the figures).

    python bench/python_steps.py gaitsim [--seconds S] [--runs R]
    python bench/python_steps.py myosuite [--seconds S] [--runs R]

gaitsim: Planar18Walk-v0 and FullBody92Walk-v0, one GaitEnv stepped from Python, and the
vector env (8 environments) on 1 and 2 threads; myosuite: myoLegWalk-v0 (MuJoCo) the same
way as the single env. Actions are drawn once in advance (excitations uniform in [0, 0.2],
PD offsets 0); an episode that ends is reset inside the timing, as in training. Each figure
is the median of R runs of S seconds; one line per figure."""

import argparse
import statistics
import sys
import time

import numpy as np


def steps_per_s(step, reset, seconds):
    reset()
    n, t0 = 0, time.perf_counter()
    while True:
        for _ in range(50):
            step()
        n += 50
        dt = time.perf_counter() - t0
        if dt >= seconds:
            return n / dt


def single(env, seconds, rng):
    acts = rng.uniform(0, 0.2, (1000,) + env.action_space.shape).astype(np.float32)
    nm = getattr(env.unwrapped, "muscle_count", acts.shape[1])
    acts[:, nm:] = 0
    state = {"t": 0}

    def step():
        _, _, term, trunc, _ = env.step(acts[state["t"] % 1000])
        state["t"] += 1
        if term or trunc:
            env.reset()

    return steps_per_s(step, lambda: env.reset(seed=1), seconds)


def vector(vec, seconds, rng):
    n = vec.num_envs
    acts = rng.uniform(0, 0.2, (100,) + vec.action_space.shape).astype(np.float32)
    acts[:, :, vec.unwrapped._task.muscle_count:] = 0
    state = {"t": 0}

    def step():
        vec.step(acts[state["t"] % 100])
        state["t"] += 1

    return n * steps_per_s(step, lambda: vec.reset(seed=1), seconds)


def report(name, figures):
    print(f"{name:<50} {statistics.median(figures):10.0f} steps/s  (median of {len(figures)}: "
          f"{', '.join(f'{f:.0f}' for f in figures)})", flush=True)


def bench_gaitsim(seconds, runs):
    import gymnasium as gym

    import gaitsim

    rng = np.random.default_rng(0)
    for env_id in ("gaitsim/Planar18Walk-v0", "gaitsim/FullBody92Walk-v0"):
        env = gym.make(env_id)
        print(f"{env_id}: {env.unwrapped.dt * 1000:g} ms per step")
        report(f"{env_id} single", [single(env, seconds, rng) for _ in range(runs)])
        env.close()
        for threads in (1, 2):
            vec = gym.make_vec(env_id, num_envs=8, vectorization_mode="vector_entry_point", threads=threads)
            report(f"{env_id} vector 8 envs, {threads} thread{'s' if threads > 1 else ''}",
                   [vector(vec, seconds, rng) for _ in range(runs)])
            vec.close()
    print(f"(gaitsim {gaitsim.__version__}, library {gaitsim.library_path})")


def bench_myosuite(seconds, runs):
    import gymnasium as gym
    import myosuite  # noqa: F401  registers the myo environments

    rng = np.random.default_rng(0)
    env = gym.make("myoLegWalk-v0")
    print(f"myoLegWalk-v0: {env.unwrapped.dt * 1000:g} ms per step")
    report("myoLegWalk-v0 single (MyoSuite, MuJoCo)", [single(env, seconds, rng) for _ in range(runs)])
    env.close()
    print(f"(myosuite {getattr(myosuite, '__version__', '?')})")


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("which", choices=["gaitsim", "myosuite"])
    ap.add_argument("--seconds", type=float, default=3.0)
    ap.add_argument("--runs", type=int, default=5)
    a = ap.parse_args()
    (bench_gaitsim if a.which == "gaitsim" else bench_myosuite)(a.seconds, a.runs)
    return 0


if __name__ == "__main__":
    sys.exit(main())
