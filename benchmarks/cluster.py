"""Ray's cost and gain on this machine: eval.py --ray against the serial run, and sweep.py's trial throughput
with 2 trials at once against 1 (the [cluster] extra).

    python benchmarks/cluster.py                         # both, with passive-optimum's full grid
    python benchmarks/cluster.py --policy ppo-pretrained # the eval part with a trained agent (and its held-out set)
    python benchmarks/cluster.py --skip-eval             # the sweep part only

Each command runs in a fresh process, one at a time (the machine's 2 cores are the thing measured), timed by
its wall clock, start-up included. Prints the serial and Ray wall times of eval.py and their ratio, whether the
two JSONs are byte for byte equal, and, for 4 trials of the same sweep at --max-concurrent 1 and 2, the wall time
and the trials per minute.
"""

from __future__ import annotations

import argparse
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import yaml

ROOT = Path(__file__).resolve().parents[1]
SPACE = {"NSSSeat-v0": {"learning_rate": {"loguniform": [1.0e-4, 1.0e-3]}}}


def timed(cmd: list[str], cwd: Path) -> float:
    t0 = time.perf_counter()
    res = subprocess.run(cmd, cwd=cwd, capture_output=True, text=True)
    wall = time.perf_counter() - t0
    if res.returncode != 0:
        sys.exit(f"failed ({res.returncode}): {' '.join(cmd)}\n{res.stderr[-3000:]}")
    return wall


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--policy", default="passive-optimum", help="eval.py's --policy (default passive-optimum)")
    ap.add_argument("--quick", action="store_true", help="eval.py --quick")
    ap.add_argument("--skip-eval", action="store_true")
    ap.add_argument("--skip-sweep", action="store_true")
    ap.add_argument("--timesteps", type=int, default=16384, help="env steps of each sweep trial (default 16384)")
    args = ap.parse_args(argv)
    if args.timesteps < 2:  # each trial evaluates at half its steps
        ap.error(f"--timesteps must be >= 2 env steps, got {args.timesteps}")
    py = sys.executable
    with tempfile.TemporaryDirectory(prefix="nss-bench-cluster-") as d:
        d = Path(d)
        if not args.skip_eval:
            base = [py, str(ROOT / "eval.py"), "--policy", args.policy, "--no-figures", *(["--quick"] * args.quick)]
            serial = timed([*base, "--out", str(d / "serial")], d)
            on_ray = timed([*base, "--ray", "--out", str(d / "ray")], d)
            same = (d / "serial" / "results.json").read_bytes() == (d / "ray" / "results.json").read_bytes()
            print(f"eval.py --policy {args.policy}{' --quick' * args.quick}: serial {serial:.1f} s, --ray "
                  f"{on_ray:.1f} s, ratio {on_ray / serial:.2f}; JSON identical: {same}")  # fmt: skip
        if not args.skip_sweep:
            space = d / "space.yml"
            space.write_text(yaml.safe_dump(SPACE))
            walls = {}
            sweep = [py, str(ROOT / "sweep.py"), "--algo", "ppo", "--samples", "2", "--seeds", "2", "--space",
                     str(space), "--timesteps", str(args.timesteps), "--n-envs", "8", "--eval-freq",
                     str(args.timesteps // 2), "--eval-episode-s", "6"]  # fmt: skip
            for conc in (1, 2):
                walls[conc] = timed([*sweep, "--max-concurrent", str(conc), "--storage", str(d / f"s{conc}")], d)
                print(f"sweep.py, 4 trials of {args.timesteps} steps, --max-concurrent {conc}: {walls[conc]:.1f} s, "
                      f"{4 * 60 / walls[conc]:.2f} trials/min")  # fmt: skip
            print(f"throughput, 2 concurrent / 1: {walls[1] / walls[2]:.2f}x")
    return 0


if __name__ == "__main__":
    sys.exit(main())
