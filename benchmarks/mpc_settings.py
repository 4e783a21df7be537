"""The preview MPC's settings on a small grid: how the gain against passive-optimum moves with the optimiser.

    python benchmarks/mpc_settings.py                                   # the defaults
    python benchmarks/mpc_settings.py "samples=16" "horizon_s=1.0" "optimizer='mppi',samples=16"

Each argument is one setting of :class:`agents.PreviewMPC` (keyword=value, comma-separated). Every setting runs
the four Table 2 cells at 75 kg on 12 s roads (seed base 2020, seed 0, the first 2 s left out): about 1-2.5 min
each on 2 cores. The grid is small, so its cells carry a few points of noise between optimiser settings that
find plans of the same cost (the closed loop's trajectories part, and 10 s of them is a short sample); what it
shows is which settings matter by more than that. Convergence of the bound itself is checked on the full grid
(``eval.py --policy preview-mpc``; ``docs/bound.md``).
"""

from __future__ import annotations

import ast
import sys
import time
from dataclasses import replace

from agents import PreviewMPC, get_policy
from nss_gym import study
from nss_gym.envs import rollout
from nss_gym.sim import PlantParams

MASSES_KG = (75.0,)


def parse(spec: str) -> dict:
    """ "samples=32,horizon_s=1.0" -> {"samples": 32, "horizon_s": 1.0}; ValueError on anything else."""
    out = {}
    for item in filter(None, spec.split(",")):
        key, sep, value = item.partition("=")
        if not sep:
            raise ValueError(f"a setting is keyword=value, got {item!r}")
        out[key.strip()] = ast.literal_eval(value.strip())
    return out


def main(argv=None) -> int:
    specs = (sys.argv[1:] if argv is None else argv) or [""]
    params = PlantParams()
    cfg = replace(study.StudyConfig(seeds=1, duration_s=12.0, base_seed=2020), discard_s=2.0)
    passive = rollout.run_road_study(get_policy("passive-optimum"), cfg, params, masses=MASSES_KG)
    print(f"{'setting':>44} {'A':>7} {'B':>7} {'C':>7} {'D':>7} {'mean %':>7} {'hits':>5} {'wall s':>7}")
    for spec in specs:
        policy = PreviewMPC(params.isolator, **parse(spec))
        t0 = time.perf_counter()
        r = rollout.run_road_study(policy, cfg, params, masses=MASSES_KG)
        gain = 100.0 * (r["rms"] / passive["rms"] - 1.0)
        cells = " ".join(f"{g:+7.1f}" for g in gain)
        hits = int(r["end_stop_hits"].sum())
        print(f"{spec or 'defaults':>44} {cells} {gain.mean():+7.2f} {hits:5d} {time.perf_counter() - t0:7.1f}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
