"""The preview MPC's settings on a small grid: how the gain against passive-optimum moves with the optimiser.

    python benchmarks/mpc_settings.py                                   # the defaults
    python benchmarks/mpc_settings.py "samples=16" "horizon_s=1.0" "optimizer='mppi',samples=16"
    python benchmarks/mpc_settings.py --cells C60 "horizon_s=2.0" "horizon_s=2.0,iterations=8"

Each argument is one setting of :class:`agents.PreviewMPC` (keyword=value, comma-separated). Every setting runs
the four Table 2 cells at 75 kg on 12 s roads (seed base 2020, seed 0, the first 2 s left out): about 1-2.5 min
each on 2 cores. The grid is small, so its cells carry a few points of noise between optimiser settings that
find plans of the same cost (the closed loop's trajectories part, and 10 s of them is a short sample); what it
shows is which settings matter by more than that. Convergence of the bound itself is checked on the full grid
(``eval.py --policy preview-mpc``; ``docs/bound.md``).

``--cells`` runs chosen cells of that full grid instead (the bound's roads: seed base 2021, seed 0, 60 s, the
first 5 s left out), e.g. ``C60,A75`` (class and mass [kg]). The cells keep their row numbers in the whole grid,
so their planners draw what they drew there (``tests/test_mpc.py``): a setting can be tried on the cells where it
matters without the whole grid's hours. A lone cell's batches are small and run mostly on one core, so two runs
can share a 2-core machine.
"""

from __future__ import annotations

import argparse
import ast
import inspect
import time
from dataclasses import replace

import numpy as np

from agents import PreviewMPC, get_policy
from nss_gym import rollout, study
from nss_gym.sim import PlantParams

MASSES_KG = (75.0,)


def parse(spec: str) -> dict:
    """ "samples=32,horizon_s=1.0" -> {"samples": 32, "horizon_s": 1.0}; ValueError on anything else."""
    out = {}
    for item in filter(None, spec.split(",")):
        key, sep, value = item.partition("=")
        if not sep:
            raise ValueError(f"a setting is keyword=value, got {item!r}")
        try:
            out[key.strip()] = ast.literal_eval(value.strip())
        except (ValueError, SyntaxError):
            raise ValueError(f"setting {item!r}: {value.strip()!r} is not a number, string or other literal") from None
    return out


def policy_of(spec: str, params: PlantParams):
    """The PreviewMPC a setting asks for; ValueError naming a keyword PreviewMPC does not take, or a bad value."""
    kwargs = parse(spec)
    known = set(inspect.signature(PreviewMPC).parameters) - {"params"}
    unknown = sorted(set(kwargs) - known)
    if unknown:
        raise ValueError(f"setting {spec!r}: PreviewMPC takes no {unknown} (it takes {sorted(known)})")
    return PreviewMPC(params.isolator, **kwargs)


def parse_cells(spec: str) -> list[int]:
    """ "C60,A75" -> the cells' rows in the full Table 2 grid (one seed); ValueError on a cell not in it."""
    grid = study.road_grid("ABCD", study.MASSES_KG, 1)
    rows = []
    for item in filter(None, spec.split(",")):
        cls, mass = item[:1].upper(), item[1:]
        match = [i for i, (c, m, _) in enumerate(grid) if c == cls and mass.replace(".", "", 1).isdigit()
                 and float(m) == float(mass)]  # fmt: skip
        if not match:
            raise ValueError(f"a cell is a class A-D and a mass of {study.MASSES_KG} kg, like C60; got {item!r}")
        rows.append(match[0])
    if not rows:
        raise ValueError("--cells needs at least one cell, like C60")
    return rows


def run_cells(policy, rows: list[int], cfg: study.StudyConfig, params: PlantParams) -> tuple[np.ndarray, int]:
    """The Wk rms [m/s^2] of the full-grid cells ``rows`` under ``policy``, each as in the whole grid, and their
    end-stop contacts after the start-up stretch."""
    r = rollout.run_road_study(policy, cfg, params, rows=rows)
    return r["rms"], int(r["end_stop_hits"].sum())


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("settings", nargs="*", help="PreviewMPC settings, keyword=value,... (none: the defaults)")
    ap.add_argument("--cells", help="full-grid cells instead of the small grid, like C60,A75 (seed base 2021, 60 s)")
    args = ap.parse_args(argv)
    params = PlantParams()
    try:  # every setting checked before the first simulation
        policies = {spec: policy_of(spec, params) for spec in args.settings or [""]}
    except ValueError as e:
        ap.error(" ".join(str(e).split()))
    if args.cells:
        try:
            rows = parse_cells(args.cells)
        except ValueError as e:
            ap.error(str(e))
        cfg = study.StudyConfig(seeds=1, duration_s=60.0, base_seed=2021)
        grid = study.road_grid("ABCD", study.MASSES_KG, 1)
        names = [f"{grid[r][0]}{grid[r][1]:.0f}" for r in rows]

        def run(policy):
            return run_cells(policy, rows, cfg, params)
    else:
        cfg = replace(study.StudyConfig(seeds=1, duration_s=12.0, base_seed=2020), discard_s=2.0)
        names = list("ABCD")

        def run(policy):
            r = rollout.run_road_study(policy, cfg, params, masses=MASSES_KG)
            return r["rms"], int(r["end_stop_hits"].sum())

    passive, _ = run(get_policy("passive-optimum"))
    print(f"{'setting':>44} " + " ".join(f"{n:>7}" for n in names) + f" {'mean %':>7} {'hits':>5} {'wall s':>7}")
    for spec, policy in policies.items():
        t0 = time.perf_counter()
        rms, hits = run(policy)
        gain = 100.0 * (rms / passive - 1.0)
        cells = " ".join(f"{g:+7.2f}" for g in gain)
        print(f"{spec or 'defaults':>44} {cells} {gain.mean():+7.2f} {hits:5d} {time.perf_counter() - t0:7.1f}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
