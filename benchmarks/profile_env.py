"""Profile of the env's step (pyinstrument): where the wall time of the single and the vector env goes.

    pip install -e ".[profile]"
    python benchmarks/profile_env.py                 # single env via gym.make, 20,000 steps
    python benchmarks/profile_env.py --vector 1024   # NSSSeatVectorEnv of 1024 plants, 200 steps

The compiled kernel is one frame here (pyinstrument sees Python frames only); ``benchmarks/bench.py``'s
section 7 splits it into the call, the linear plant and the seat-force evaluations.
"""

from __future__ import annotations

import argparse
import sys

import numpy as np


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--vector", type=int, default=0, help="profile the vector env of this many plants instead")
    ap.add_argument("--steps", type=int, default=0, help="steps to profile (default 20,000 single, 200 vector)")
    args = ap.parse_args(argv)
    if not 0 <= args.vector <= 4096:
        ap.error(f"--vector must be within [0, 4096] plants (0: the single env), got {args.vector}")
    if args.steps < 0:
        ap.error(f"--steps must be >= 0 (0: the default), got {args.steps}")
    try:
        from pyinstrument import Profiler
    except ImportError:
        print("needs pyinstrument: pip install -e '.[profile]'", file=sys.stderr)
        return 2
    import gymnasium as gym

    import nss_gym  # noqa: F401

    if args.vector:
        env = gym.make_vec("NSSSeat-v0", num_envs=args.vector)
        action = np.full((args.vector, 1), 0.41, dtype=np.float32)
        steps = args.steps or 200
    else:
        env = gym.make("NSSSeat-v0")
        action = np.array([0.41], dtype=np.float32)
        steps = args.steps or 20_000
    env.reset(seed=0)

    def run(n: int) -> None:
        for _ in range(n):
            out = env.step(action)
            if not args.vector and (out[2] or out[3]):
                env.reset()

    run(max(1, steps // 10))  # warm-up: compilation, caches
    profiler = Profiler(interval=0.0002)
    profiler.start()
    run(steps)
    profiler.stop()
    print(profiler.output_text(unicode=False, color=False))
    return 0


if __name__ == "__main__":
    sys.exit(main())
