"""Per-step timings through the public API only, so the same script times any two commits of nss-gym.

    python benchmarks/step_timings.py
    # an older commit beside this one, alternated (the machine is shared: alternate, repeat, keep the best):
    git worktree add /tmp/old <commit> && PYTHONPATH=/tmp/old python benchmarks/step_timings.py

Prints the single env's step via ``gym.make`` (resets excluded) and reset, the vector env's step of 1024 plants
per env-step, and the SB3 VecEnv's step of 4 envs (the PPO benchmark's), each the best of 15 repeats [us].
"""

from __future__ import annotations

import argparse
import time

import gymnasium as gym
import numpy as np

import nss_gym
from nss_gym.envs import NSSSeatSB3VecEnv


def best_us(fn, n: int, repeats: int = 15) -> float:
    best = float("inf")
    for _ in range(repeats):
        t0 = time.perf_counter()
        for _ in range(n):
            fn()
        best = min(best, (time.perf_counter() - t0) / n)
    return best * 1e6


def main(argv=None) -> None:
    argparse.ArgumentParser(description=__doc__.split("\n")[0]).parse_args(argv)  # --help; no other argument
    env = gym.make("NSSSeat-v0")
    env.reset(seed=0)
    action = np.array([0.41], dtype=np.float32)
    count = [0]

    def step():
        count[0] += 1
        if count[0] % 990 == 0:  # well inside the 1000-step episode
            env.reset()
        env.step(action)

    single = best_us(step, 1000)
    reset = best_us(env.reset, 10, 5)
    venv = gym.make_vec("NSSSeat-v0", num_envs=1024)
    venv.reset(seed=0)
    va = np.full((1024, 1), 0.41, dtype=np.float32)
    vector = best_us(lambda: venv.step(va), 5, 5) / 1024
    sb3 = NSSSeatSB3VecEnv(num_envs=4)
    sb3.reset()
    sa = np.full((4, 1), 0.41, dtype=np.float32)

    def sb3_step():
        sb3.step_async(sa)
        sb3.step_wait()

    print(
        f"nss_gym from {nss_gym.__file__}\n"
        f"single env step {single:.1f} us | reset {reset:.0f} us | vector N=1024 {vector:.2f} us per env-step | "
        f"SB3 4 envs {best_us(sb3_step, 1000):.1f} us per step"
    )


if __name__ == "__main__":
    main()
