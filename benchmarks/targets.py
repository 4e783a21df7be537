"""An agent's eval.py results against the targets of the agents' issue (docs/training.md), one line a target.

    python eval.py --policy runs/ppo-s1 --seed-base 2021 --out results/ppo-s1-2021
    python benchmarks/targets.py results/ppo-s1-2021/results.json [more results.json ...]

Per results.json (one seed base, as deployed): the 12-cell mean against passive-optimum (<= -16.5 %), every cell
(<= -3 %), the worst single road (<= +1 %), end-stop contacts per cell (<= passive-optimum's), bump peaks
(<= passive-optimum's), and, if the run had them, the held-out conditions (each mean < 0, worst cell <= +3 %).
Exits 1 if a target is missed, so that a script can ask.

``--preview``: the targets of the look-ahead agent instead (docs/training.md, the road look-ahead): the 12-cell
mean <= -22 % (0.9 of the 0.1 s look-ahead MPC's -24.49 %), every cell <= -5 %, end-stop contacts and bump peaks
<= passive-optimum's.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

MEAN_PCT, CELL_PCT, ROAD_PCT, HELD_OUT_WORST_CELL_PCT = -16.5, -3.0, 1.0, 3.0
#: the look-ahead agent's (``--preview``): mean and every cell
PREVIEW_MEAN_PCT, PREVIEW_CELL_PCT = -22.0, -5.0


def checks(doc: dict, preview: bool = False) -> list[tuple[str, bool, str]]:
    """(target, met, what was measured) of one eval.py results.json of a trained agent; ``preview``: the
    look-ahead agent's targets (mean, every cell, end stops, bump peaks)."""
    v = doc.get("vs_passive_optimum")
    if v is None:
        raise ValueError("not the results of a trained agent (no 'vs_passive_optimum'): run eval.py --policy RUN")
    cells = v["road"]
    worst = max(cells, key=lambda c: c["change_vs_passive_optimum_pct"])
    over = [c for c in cells if c["end_stop_hits"] > c["passive_optimum_end_stop_hits"]]
    bump = max(b["change_vs_passive_optimum_pct"] for b in v["bump"])
    road = v["worst_road"]
    mean_pct, cell_pct = (PREVIEW_MEAN_PCT, PREVIEW_CELL_PCT) if preview else (MEAN_PCT, CELL_PCT)
    out = [
        (
            f"12-cell mean <= {mean_pct} %",
            v["mean_change_vs_passive_optimum_pct"] <= mean_pct,
            f"{v['mean_change_vs_passive_optimum_pct']:+.2f} %",
        ),
        (
            f"every cell <= {cell_pct} %",
            worst["change_vs_passive_optimum_pct"] <= cell_pct,
            f"worst {worst['change_vs_passive_optimum_pct']:+.2f} % ({worst['road_class']} {worst['mass_kg']:.0f} kg)",
        ),
    ]
    if not preview:
        out.append(
            (
                f"every road <= +{ROAD_PCT} %",
                road["change_vs_passive_optimum_pct"] <= ROAD_PCT,
                f"worst {road['change_vs_passive_optimum_pct']:+.2f} % ({road['road_class']} {road['mass_kg']:.0f} kg, "
                f"seed {road['seed']})",
            )
        )
    out += [
        ("end-stop contacts <= passive's in every cell", not over,
         f"{v['end_stop_hits']} (passive {v['passive_optimum_end_stop_hits']})"
         + "".join(f"; {c['road_class']} {c['mass_kg']:.0f} kg {c['end_stop_hits']} > "
                   f"{c['passive_optimum_end_stop_hits']}" for c in over)),
        ("bump peaks <= passive's", bump <= 0.0, f"highest {bump:+.2f} % against passive"),
    ]  # fmt: skip
    for h in [] if preview else doc.get("held_out") or []:
        mean, cell = h["change_vs_passive_optimum_pct"], h["worst_cell_change_vs_passive_optimum_pct"]
        out.append(
            (f"held out {h['condition']}: mean < 0, worst cell <= +{HELD_OUT_WORST_CELL_PCT} %",
             mean < 0 and cell <= HELD_OUT_WORST_CELL_PCT, f"{mean:+.2f} % / {cell:+.2f} %")
        )  # fmt: skip
    return out


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("results", nargs="+", type=Path, help="eval.py's results.json of a trained agent, one or more")
    ap.add_argument("--preview", action="store_true", help="the look-ahead agent's targets (mean -22 %%, cells -5 %%)")
    args = ap.parse_args(argv)
    missed = 0
    for path in args.results:
        try:
            rows = checks(json.loads(path.read_text()), preview=args.preview)
        except (OSError, ValueError, KeyError) as e:
            ap.error(f"{path}: {e}")
        print(path)
        for target, met, measured in rows:
            print(f"  {'met   ' if met else 'MISSED'}  {target}: {measured}")
            missed += not met
    print(f"{missed} target(s) missed" if missed else "every target met")
    return 1 if missed else 0


if __name__ == "__main__":
    sys.exit(main())
