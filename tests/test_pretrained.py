"""The shipped agents (agents/pretrained/) load on a fresh checkout and beat the fixed optimum pressure."""

import json
import sys
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from agents import get_policy
from agents.trained import PRETRAINED, trained_policy
from nss_gym import rollout, study
from nss_gym.sim import PlantParams

SHIPPED = [name for name, path in PRETRAINED.items() if path.is_file()]


def test_at_least_one_agent_is_shipped():
    assert SHIPPED, f"no model in {sorted(str(p) for p in PRETRAINED.values())}"


GOLDEN = Path(__file__).resolve().parent / "golden" / "pretrained_short_grid.json"
#: Tolerances of the regression alarm: one float32 ulp added to every observation the agent sees (what another
#: machine's rounding of its network and normalisation amounts to) moves a class's change by 7.2e-6 points at
#: most and a bump peak by 1.1e-8 of itself (measured, both agents); the two backends of the plant, 2e-12 points.
PCT_TOL, PEAK_REL_TOL = 1e-4, 1e-7


def short_grid(name: str) -> dict:
    """The agent and the passive optimum on the short grid: Table 2's classes at 75 kg, one 20 s road each (the
    study's seeds, never trained on), and Table 3's bump at its three speeds."""
    params = PlantParams()
    cfg = replace(study.StudyConfig(seeds=1, duration_s=20.0))
    agent_policy = trained_policy(name)
    passive_policy = get_policy("passive-optimum", params.isolator)
    agent = rollout.run_road_study(agent_policy, cfg, params, masses=(75.0,))
    passive = rollout.run_road_study(passive_policy, cfg, params, masses=(75.0,))
    assert list(agent["class"]) == list(passive["class"]) == list("ABCD")
    bump_agent = rollout.run_bump_study(agent_policy, cfg, params, masses=(75.0,))
    bump_passive = rollout.run_bump_study(passive_policy, cfg, params, masses=(75.0,))
    return {
        "change_pct": [float(x) for x in 100 * (agent["rms"] / passive["rms"] - 1)],
        "end_stop_hits": int(agent["end_stop_hits"].sum()),
        "passive_end_stop_hits": int(passive["end_stop_hits"].sum()),
        "bump_peak": [float(x) for x in bump_agent["peak"]],
        "passive_bump_peak": [float(x) for x in bump_passive["peak"]],
    }


@pytest.fixture(scope="module")
def grids() -> dict:
    return {name: short_grid(name) for name in SHIPPED}


@pytest.mark.parametrize("name", SHIPPED)
def test_shipped_agent_beats_the_passive_optimum_on_a_short_grid(name, grids):
    """The claim: over the classes the Wk rms is below the passive optimum's, with no more end-stop contact and
    no bump peak above the passive seat's. (How far below varies with the road: over ten other seed bases of
    this grid (2030-2039), PPO's mean is -23.1 % with a spread (sd) of 1.2 points, SAC's -17.5 % with 1.9; a
    fixed bar a few points from one road's figure would test the road, so the figure itself is pinned below.)"""
    g = grids[name]
    assert np.mean(g["change_pct"]) < 0, g["change_pct"]
    assert g["end_stop_hits"] <= g["passive_end_stop_hits"]
    assert np.all(np.array(g["bump_peak"]) <= g["passive_bump_peak"]), g


@pytest.mark.parametrize("name", SHIPPED)
def test_regression_alarm_the_shipped_agent_rides_as_its_reference_run(name, grids):
    """Each class's change and each bump peak as the reference run stored in tests/golden/ (written by this code,
    ``python tests/test_pretrained.py --write``): a loader, a normalisation or an action mapping that changes
    what the agent does moves them by far more than rounding."""
    want, got = json.loads(GOLDEN.read_text())[name], grids[name]
    np.testing.assert_allclose(got["change_pct"], want["change_pct"], rtol=0, atol=PCT_TOL)
    np.testing.assert_allclose(got["bump_peak"], want["bump_peak"], rtol=PEAK_REL_TOL, atol=0)
    assert (got["end_stop_hits"], got["passive_end_stop_hits"]) == (
        want["end_stop_hits"],
        want["passive_end_stop_hits"],
    )


def test_pretrained_names_and_bad_paths():
    with pytest.raises(ValueError, match="no model file"):
        trained_policy("/nonexistent/model.zip")


if __name__ == "__main__":  # python tests/test_pretrained.py --write: rewrite the regression alarm's file
    if sys.argv[1:] != ["--write"]:
        sys.exit("usage: python tests/test_pretrained.py --write   (rewrites tests/golden/pretrained_short_grid.json)")
    doc = {"what": "regression alarm: the shipped agents on the short grid when the file was written "
           "(python tests/test_pretrained.py --write)", **{name: short_grid(name) for name in SHIPPED}}  # fmt: skip
    from nss_gym.io import write_json

    write_json(GOLDEN, doc)  # to a temporary name, renamed
    print(f"wrote {GOLDEN}")
