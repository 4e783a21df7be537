"""The paper's Tables 2 and 3, pinned.

Two kinds of check, named for what they are:

- **A regression alarm** (fast): a short fixed grid (every Table 2 cell on one 12 s road, Table 3's bump) gives
  the figures stored in ``tests/golden/short_grid.json``. That file was written by this code (``python
  tests/test_tables.py --write``), so agreement says *nothing changed*, not that the model is right; a change
  that is meant must rewrite it, and say why in its commit.
- **The paper** (the bump in the fast part; the full grid marked ``slow``, run by default and in CI): the README's
  main command gives the README's figures against the paper's Tables 2 and 3.
"""

from __future__ import annotations

import json
import re
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parents[1]
GOLDEN = Path(__file__).resolve().parent / "golden" / "short_grid.json"
#: The short grid: every Table 2 cell on one road of its class, 12 s (the first 5 s left out), seed base 2020
#: (eval.py's default), and Table 3's nine bump cells (deterministic: the same as the full grid's).
SHORT = {"duration_s": 12.0, "seeds": 1, "base_seed": 2020}
#: Relative tolerance of the pinned rms and peaks [-]. The figures' own noise is rounding: the compiled kernel
#: and the numpy reference, two arithmetic orders of the same plant, give this grid's rms 7.0e-14 apart at most
#: and its peaks 3.2e-15 (measured: both backends on this grid); the bound's passive rms differ across machines
#: by ~1e-14 (docs/bound.md). 1e-11 leaves 100x that for other machines; the conventional seat's damping moved
#: by 0.1 % (1000 -> 999 N s/m) moves its rms by 1.0e-4 to 2.6e-4 (measured), 1000 -> 800 by 1.5-4.8 %.
REL_TOL = 1e-11
#: The % changes are 100 x (a ratio of two such figures - 1): their tolerance in points.
PCT_TOL = 100 * 2 * REL_TOL


def short_grid() -> dict:
    """Both seats on the short grid, as eval.py runs them: the conventional seat in the direct simulation, the
    NSS seat at the fixed optimum pressure through the env core. Per cell: the conventional rms / peak [m/s^2]
    and the NSS seat's change against it [%]."""
    from agents import controller_factory, get_policy
    from nss_gym import rollout, study
    from nss_gym.sim import PlantParams

    params, cfg = PlantParams(), study.StudyConfig(**SHORT)
    policy = get_policy("passive-optimum", params.isolator)
    conv_r = study.run_road_study(controller_factory(policy), cfg, params, seats=("conventional",))
    nss_r = rollout.run_road_study(policy, cfg, params)
    conv_b = study.run_bump_study(controller_factory(policy), cfg, params, seats=("conventional",))
    nss_b = rollout.run_bump_study(policy, cfg, params)
    for key in ("class", "mass_kg", "seed"):
        assert np.array_equal(conv_r[key], nss_r[key])
    for key in ("speed_kmh", "mass_kg"):
        assert np.array_equal(conv_b[key], nss_b[key])
    road = {
        f"{c} {m:.0f}": {"conventional_rms": float(cr), "change_pct": float(100 * (nr / cr - 1))}
        for c, m, cr, nr in zip(conv_r["class"], conv_r["mass_kg"], conv_r["rms"], nss_r["rms"], strict=True)
    }
    bump = {
        f"{v:.0f} {m:.0f}": {"conventional_peak": float(cp), "change_pct": float(100 * (npk / cp - 1))}
        for v, m, cp, npk in zip(conv_b["speed_kmh"], conv_b["mass_kg"], conv_b["peak"], nss_b["peak"], strict=True)
    }
    return {"road": road, "bump": bump}


@pytest.fixture(scope="module")
def grid():
    return short_grid()


def test_regression_alarm_the_short_grid_gives_the_stored_figures(grid):
    """Every cell's conventional rms (or bump peak) and NSS change, against the stored run, within rounding."""
    stored = json.loads(GOLDEN.read_text())
    assert stored["grid"] == SHORT
    for table, level in (("road", "conventional_rms"), ("bump", "conventional_peak")):
        assert set(grid[table]) == set(stored[table])
        for cell, want in stored[table].items():
            got = grid[table][cell]
            assert got[level] == pytest.approx(want[level], rel=REL_TOL, abs=0), (table, cell, level)
            assert got["change_pct"] == pytest.approx(want["change_pct"], rel=0, abs=PCT_TOL), (table, cell)


def test_table3_is_the_papers_within_the_documented_fit_residual(grid):
    """The bump has no seeds: these are the full grid's Table 3 figures. README and docs/eval.md give them as a
    fit residual: NSS changes -30.9 to -33.0 %, mean 0.65 and max 1.51 points off the paper's (printed to 2
    decimals, so held to half the last digit); every cell better than the conventional seat by more than 30 %."""
    from nss_gym import study

    change = {(int(k.split()[0]), int(k.split()[1])): v["change_pct"] for k, v in grid["bump"].items()}
    diff = np.array([abs(change[key] - paper[2]) for key, paper in study.PAPER_TABLE3.items()])
    assert diff.mean() == pytest.approx(0.65, abs=0.005)
    assert diff.max() == pytest.approx(1.51, abs=0.005)
    values = np.array(list(change.values()))
    assert values.max() == pytest.approx(-30.9, abs=0.05) and values.min() == pytest.approx(-33.0, abs=0.05)
    # the conventional seat's peaks, the fit's other target: within 7 % of the paper's (the documented 5 % rms)
    conv = np.array([grid["bump"][f"{v} {m}"]["conventional_peak"] for v, m in study.PAPER_TABLE3])
    paper = np.array([p[0] for p in study.PAPER_TABLE3.values()])
    assert np.sqrt(np.mean((conv / paper - 1) ** 2)) == pytest.approx(0.05, abs=0.005)


def readme_table2() -> dict:
    """The README's Table 2, ours / the paper's: (class, mass) -> (ours %, paper %)."""
    text = (ROOT / "README.md").read_text()
    rows = re.findall(r"^\| ([ABCD]), \d+ \|(.*)\|$", text, re.M)
    assert len(rows) == 4, "the README's Table 2 was not found"
    out = {}
    for cls, cells in rows:
        for mass, cell in zip((60, 75, 90), cells.split("|"), strict=True):
            ours, paper = re.fullmatch(r"\s*([-+]?\d+\.\d) / ([-+]?\d+\.\d) %\s*", cell).groups()
            out[(cls, mass)] = (float(ours), float(paper))
    return out


def readme_diff_figures() -> tuple[float, float]:
    """The README's mean and max distance of Table 2 from the paper [points]."""
    m = re.search(r"(\d+\.\d\d) points off the paper on average \(max (\d+\.\d)", (ROOT / "README.md").read_text())
    assert m, "the README's Table 2 distance from the paper was not found"
    return float(m.group(1)), float(m.group(2))


@pytest.mark.slow
def test_the_readmes_main_command_gives_the_readmes_tables(tmp_path):
    """``python eval.py --policy passive-optimum`` (figures off; the full grid, 3 roads x 60 s per cell, seed base
    2020) in a fresh interpreter: every Table 2 cell of the README to its printed digit (0.05 points), the
    README's distance from the paper (1.56 points mean, 3.2 max: to half their last digit), the paper's own
    column as the package holds it, and Table 3's range. ~6 s here: it runs in CI with the rest."""
    from nss_gym import study

    out = tmp_path / "po"
    cmd = [sys.executable, str(ROOT / "eval.py"), "--policy", "passive-optimum", "--no-figures", "--out", str(out)]
    res = subprocess.run(cmd, cwd=tmp_path, capture_output=True, text=True, timeout=900)
    assert res.returncode == 0, res.stderr[-2000:]
    data = json.loads((out / "results.json").read_text())
    assert data["config"]["seeds"] == 3 and data["config"]["duration_s"] == 60.0
    assert data["config"]["seed_base"] == 2020
    readme = readme_table2()
    diffs = []
    for r in data["road"]:
        key = (r["road_class"], int(r["mass_kg"]))
        ours, paper = readme[key]
        assert r["paper_change_pct"] == study.PAPER_TABLE2[key][2]
        assert paper == pytest.approx(r["paper_change_pct"], abs=0.05 + 1e-9), key
        assert r["change_pct"] == pytest.approx(ours, abs=0.05 + 1e-9), key
        diffs.append(abs(r["change_pct"] - r["paper_change_pct"]))
    mean, worst = readme_diff_figures()
    assert np.mean(diffs) == pytest.approx(mean, abs=0.005)
    assert np.max(diffs) == pytest.approx(worst, abs=0.05)
    assert f"|diff| Table 2: mean {mean:.2f}" in res.stdout
    bump = np.array([r["change_pct"] for r in data["bump"]])
    assert bump.max() == pytest.approx(-30.9, abs=0.05) and bump.min() == pytest.approx(-33.0, abs=0.05)


if __name__ == "__main__":  # python tests/test_tables.py --write: rewrite the regression alarm's file
    if sys.argv[1:] != ["--write"]:
        sys.exit("usage: python tests/test_tables.py --write   (rewrites tests/golden/short_grid.json)")
    figures = short_grid()
    doc = {
        "what": "regression alarm: the figures this code gave on the short grid when the file was written "
        "(python tests/test_tables.py --write); not the paper's numbers",
        "grid": SHORT,
        **figures,
    }
    GOLDEN.parent.mkdir(exist_ok=True)
    from nss_gym.io import write_json

    write_json(GOLDEN, doc)  # to a temporary name, renamed
    print(f"wrote {GOLDEN}")
