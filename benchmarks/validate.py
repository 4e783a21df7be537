"""Out-of-sample validation: eval.py on seed bases the calibration never used, against the paper's tables.

    python benchmarks/validate.py                        # seed bases 2020, 777, 31415; 6 roads x 120 s per cell
    python benchmarks/validate.py --bases 9 10 --seeds 3 --duration 60

Prints, per seed base and over all of them, how far each cell's % change is from the paper's (points), how far
the conventional levels are (%), whether the NSS seat beats the conventional one in all 21 cells, and the
end-stop contacts; figures, not assertions.
"""

from __future__ import annotations

import argparse
import json
import sys
import tempfile
from pathlib import Path

import numpy as np

from nss_gym import calibrate, ensemble
from nss_gym import evaluation as nss_eval


def run(base: int, seeds: int, duration: float, out: Path) -> dict:
    argv = ["--policy", "passive-optimum", "--seeds", str(seeds), "--duration", str(duration), "--seed-base"]
    argv += [str(base), "--no-figures", "--out", str(out / f"base{base}")]
    assert nss_eval.main(argv) == 0
    return json.loads((out / f"base{base}" / "results.json").read_text())


def summary(results: dict[int, dict]) -> dict:
    rows = {}
    for base, data in results.items():
        d2 = np.array([r["change_pct"] - r["paper_change_pct"] for r in data["road"]])
        d3 = np.array([r["change_pct"] - r["paper_change_pct"] for r in data["bump"]])
        lv2 = np.array([100 * (r["conventional_rms"] / r["paper_conventional_rms"] - 1) for r in data["road"]])
        lv3 = np.array([100 * (r["conventional_peak"] / r["paper_conventional_peak"] - 1) for r in data["bump"]])
        better = all(r["change_pct"] < 0 for r in data["road"] + data["bump"])
        rows[base] = {
            "t2_mean_pp": float(np.abs(d2).mean()),
            "t2_max_pp": float(np.abs(d2).max()),
            "t2_worst_cell": data["road"][int(np.argmax(np.abs(d2)))]["road_class"]
            + f" {data['road'][int(np.argmax(np.abs(d2)))]['mass_kg']:.0f} kg",
            "t3_mean_pp": float(np.abs(d3).mean()),
            "t3_max_pp": float(np.abs(d3).max()),
            "conventional_level_max_pct": float(max(np.abs(lv2).max(), np.abs(lv3).max())),
            "nss_better_in_all_21": better,
            "nss_end_stop_hits": int(sum(r["end_stop_hits"] for r in data["road"])),
            "max_change_sd_pp": float(max(r["change_pct_sd"] for r in data["road"])),
        }
    return rows


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--bases", type=int, nargs="+", default=[2020, 777, 31415], help="seed bases, >= 0")
    ap.add_argument("--seeds", type=int, default=6, help="road realisations per cell")
    ap.add_argument("--duration", type=float, default=120.0, help="seconds per road cell [s]")
    ap.add_argument("--json", type=Path, help="also write the summary as JSON")
    args = ap.parse_args(argv)
    fitted = {calibrate.CALIBRATION_SEED_BASE, *ensemble.SEED_BASES}
    if any(b < 0 for b in args.bases):
        ap.error(f"--bases must be >= 0, got {args.bases}")
    if args.json is not None:
        from nss_gym.io import check_output_file

        try:  # before the simulations, not after them
            check_output_file(args.json, "--json")
        except ValueError as e:
            ap.error(str(e))
    if fitted & set(args.bases):
        print(f"note: seed bases {sorted(fitted & set(args.bases))} were used by the calibration (in sample)")
    with tempfile.TemporaryDirectory() as tmp:
        results = {b: run(b, args.seeds, args.duration, Path(tmp)) for b in args.bases}
    rows = summary(results)
    print(f"\nOut-of-sample validation, {args.seeds} roads x {args.duration:g} s per cell (points off the paper):")
    print(f"{'base':>6} {'T2 mean':>8} {'T2 max':>7} {'worst':>9} {'T3 mean':>8} {'T3 max':>7} {'levels %':>9} "
          f"{'all better':>10} {'hits':>5} {'max sd':>7}")  # fmt: skip
    for b, r in rows.items():
        print(
            f"{b:6d} {r['t2_mean_pp']:8.2f} {r['t2_max_pp']:7.2f} {r['t2_worst_cell']:>9} {r['t3_mean_pp']:8.2f} "
            f"{r['t3_max_pp']:7.2f} {r['conventional_level_max_pct']:9.1f} {r['nss_better_in_all_21']!s:>10} "
            f"{r['nss_end_stop_hits']:5d} {r['max_change_sd_pp']:7.2f}"
        )
    if args.json:
        from nss_gym.io import write_json

        write_json(args.json, {"seeds": args.seeds, "duration_s": args.duration, "bases": rows})
    return 0


if __name__ == "__main__":
    sys.exit(main())
