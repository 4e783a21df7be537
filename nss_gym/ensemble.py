"""A small set of plausible plants: the calibration refitted on other road realisations.

    python -m nss_gym.ensemble                         # refit on seed bases 1-5, write ./plant_ensemble.json
    python -m nss_gym.ensemble --bases 1 2 3 --out ensemble.json
    python -m nss_gym.ensemble --replace-shipped       # ... and, at the end, nss_gym/data/plant_ensemble.json

The parameters the paper leaves out are known only to the precision its tables allow: a fit on one set of road
realisations lands somewhere, a fit on another lands elsewhere, and each fits the paper within its residual.
Each member is the full calibration (:func:`nss_gym.calibrate.calibrate`) on its own seed base; member 0 is the
nominal plant, the package's defaults (``params.py``, ``road.PAPER_ROAD_SCALE``). The seat position r_bx and
the bump reading come from the deterministic bump (no seeds), so they are the same in every member; the road
scales and the three seat parameters move.

The members are data (``nss_gym/data/plant_ensemble.json``), read by :mod:`nss_gym.members` (which the env core
uses without this fitting code); :func:`member` turns one into the simulator's parameters, the env takes them
with ``plant="ensemble"`` and ``eval.py --ensemble`` runs its grids on each.
"""

from __future__ import annotations

import argparse
import sys
import time
from dataclasses import replace
from pathlib import Path

from . import calibrate, study
from .members import ENSEMBLE_FILE, SEAT_KEYS, check_index, members, plant_values, seat_values, size, with_values
from .sim import PlantParams

#: Calibration seed bases of the shipped members, the nominal one first. eval.py's default (2020) is not one.
SEED_BASES = (calibrate.CALIBRATION_SEED_BASE, 2, 3, 4, 5)
__all__ = ["ENSEMBLE_FILE", "SEAT_KEYS", "SEED_BASES", "check_index", "member", "members", "seat_values", "size",
           "with_values"]  # fmt: skip


def member(index: int, base: PlantParams | None = None, path=None) -> tuple[PlantParams, study.StudyConfig]:
    """Member ``index`` as (plant parameters, study configuration with its road scales and bump reading)."""
    p = base or PlantParams()
    iso, mount, scales, bump_form = plant_values(index, p.isolator, p.mount, path)
    return replace(p, isolator=iso, mount=mount), study.StudyConfig(road_scale=scales, bump_form=bump_form)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="python -m nss_gym.ensemble", description=__doc__.split("\n")[0])
    ap.add_argument("--bases", type=int, nargs="+", default=list(SEED_BASES), help="calibration seed bases, >= 0")
    ap.add_argument(
        "--out",
        type=Path,
        default=Path("plant_ensemble.json"),
        help="the ensemble file to write, at the end (default ./plant_ensemble.json); each member is kept in "
        "OUT.partial.json as it is fitted",
    )
    ap.add_argument("--overwrite", action="store_true", help="replace an existing --out")
    ap.add_argument(
        "--replace-shipped",
        action="store_true",
        help=f"also replace the package's {ENSEMBLE_FILE.name}, once, at the end (the env's plant='ensemble')",
    )
    ap.add_argument("--max-nfev", type=int, default=20, help="iteration budget of each fit")
    args = ap.parse_args(argv)
    if any(b < 0 for b in args.bases) or len(set(args.bases)) != len(args.bases):
        ap.error(f"--bases must be distinct integers >= 0, got {args.bases}")
    from .io import check_output_file, write_json

    try:  # before any fit: the outputs can be written
        check_output_file(args.out, "--out")
    except ValueError as e:
        ap.error(str(e))
    if args.out.exists() and not args.overwrite:
        ap.error(f"--out {args.out} exists: give --overwrite to replace it, or another --out")
    if args.out.resolve() == ENSEMBLE_FILE.resolve() and not args.replace_shipped:
        ap.error(f"--out is the package's {ENSEMBLE_FILE}: replacing it takes --replace-shipped")
    partial = args.out.with_name(args.out.stem + ".partial.json")
    made_by = ("python -m nss_gym.ensemble " + " ".join(sys.argv[1:] if argv is None else argv)).strip()
    out = []
    t0 = time.perf_counter()
    for b in args.bases:
        print(f"seed base {b}:", flush=True)
        cfg = study.StudyConfig(seeds=3, duration_s=60.0, base_seed=b)
        params, cfg, obj, theta = calibrate.calibrate(PlantParams(), cfg, max_nfev=args.max_nfev, verbose=False)
        e = obj.evaluate(theta)
        values = calibrate.fitted_values(params, cfg)
        out.append({"seed_base": b, "params": values, "in_sample": calibrate.errors(e)})
        print(f"  {values}\n  in sample: {out[-1]['in_sample']}  ({time.perf_counter() - t0:.0f} s)", flush=True)
        write_json(partial, {"made_by": made_by, "members": out, "partial": True})  # an interrupted run keeps these
    doc = {"made_by": made_by, "members": out}
    write_json(args.out, doc)
    print(f"wrote {args.out}")
    if args.replace_shipped:
        write_json(ENSEMBLE_FILE, doc)
        print(f"replaced {ENSEMBLE_FILE}")
    partial.unlink(missing_ok=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
