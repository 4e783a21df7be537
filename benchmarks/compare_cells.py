"""Two trained agents' eval.py results side by side, per Table 2 cell: each one's change of the Wk rms against
passive-optimum on the same roads, and the difference (the first's gain over the second's, in points).

    python eval.py --policy ppo-preview --seed-base 2021 --out results/ppo-preview-2021
    python eval.py --policy ppo-pretrained --seed-base 2021 --out results/ppo-2021
    python benchmarks/compare_cells.py results/ppo-preview-2021/results.json results/ppo-2021/results.json

The two runs must be on the same roads (the same seed base, seeds and duration: passive-optimum's rms on every
cell equal), else the comparison is refused. Prints a markdown table: cell, first, second, difference.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path


def cells(doc: dict) -> dict:
    """{(class, mass): (change %, passive-optimum's rms)} of one eval.py results.json of a trained agent."""
    v = doc.get("vs_passive_optimum")
    if v is None:
        raise ValueError("not the results of a trained agent (no 'vs_passive_optimum')")
    return {(c["road_class"], c["mass_kg"]): (c["change_vs_passive_optimum_pct"], c["passive_optimum_rms"])
            for c in v["road"]}  # fmt: skip


def table(first: dict, second: dict, labels: tuple[str, str]) -> str:
    a, b = cells(first), cells(second)
    if set(a) != set(b) or any(a[k][1] != b[k][1] for k in a):
        raise ValueError("the two runs are not on the same roads (passive-optimum's rms differs): same --seed-base, "
                         "--seeds and --duration")  # fmt: skip
    lines = [f"| cell | {labels[0]} | {labels[1]} | difference |", "|---|---|---|---|"]
    for k in sorted(a):
        lines.append(f"| {k[0]} {k[1]:.0f} kg | {a[k][0]:+.2f} % | {b[k][0]:+.2f} % | {a[k][0] - b[k][0]:+.2f} |")
    ma = first["vs_passive_optimum"]["mean_change_vs_passive_optimum_pct"]
    mb = second["vs_passive_optimum"]["mean_change_vs_passive_optimum_pct"]
    lines.append(f"| 12-cell mean | {ma:+.2f} % | {mb:+.2f} % | {ma - mb:+.2f} |")
    return "\n".join(lines)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("first", type=Path, help="eval.py's results.json of the first agent")
    ap.add_argument("second", type=Path, help="eval.py's results.json of the second agent, on the same roads")
    ap.add_argument("--labels", nargs=2, default=("first", "second"), help="the two columns' names")
    args = ap.parse_args(argv)
    try:
        docs = [json.loads(p.read_text()) for p in (args.first, args.second)]
        print(table(*docs, tuple(args.labels)))
    except (OSError, ValueError, KeyError) as e:
        ap.error(str(e))
    return 0


if __name__ == "__main__":
    sys.exit(main())
