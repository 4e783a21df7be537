"""The shipped agents (agents/pretrained/) load on a fresh checkout and beat the fixed optimum pressure."""

from dataclasses import replace

import numpy as np
import pytest

from agents import get_policy
from agents.trained import PRETRAINED, trained_policy
from nss_gym import study
from nss_gym.envs import rollout
from nss_gym.sim import PlantParams

SHIPPED = [name for name, path in PRETRAINED.items() if path.is_file()]


def test_at_least_one_agent_is_shipped():
    assert SHIPPED, f"no model in {sorted(str(p) for p in PRETRAINED.values())}"


@pytest.mark.parametrize("name", SHIPPED)
def test_shipped_agent_beats_the_passive_optimum_on_a_short_grid(name):
    """The issue's result on a short grid: Table 2's classes at 75 kg, one 20 s road each (the study's seeds,
    never trained on), and Table 3's bump at its three speeds. The Wk rms averaged over the classes is >= 10 %
    below the passive optimum's (the issue's lowest bar), with no more end-stop contact and no bump peak above
    the passive seat's. (Per class, the gain on class D is a few % on the full grid, less than a 20 s road's
    spread, so it is the mean that is held here.)"""
    params = PlantParams()
    cfg = replace(study.StudyConfig(seeds=1, duration_s=20.0))
    agent_policy = trained_policy(name)
    passive_policy = get_policy("passive-optimum", params.isolator)
    agent = rollout.run_road_study(agent_policy, cfg, params, masses=(75.0,))
    passive = rollout.run_road_study(passive_policy, cfg, params, masses=(75.0,))
    assert list(agent["class"]) == list(passive["class"]) == list("ABCD")
    change = 100 * (agent["rms"] / passive["rms"] - 1)
    assert change.mean() <= -10.0, change
    assert agent["end_stop_hits"].sum() <= passive["end_stop_hits"].sum()
    bump_agent = rollout.run_bump_study(agent_policy, cfg, params, masses=(75.0,))
    bump_passive = rollout.run_bump_study(passive_policy, cfg, params, masses=(75.0,))
    assert np.all(bump_agent["peak"] <= bump_passive["peak"]), (bump_agent["peak"], bump_passive["peak"])


def test_pretrained_names_and_bad_paths():
    with pytest.raises(ValueError, match="no model file"):
        trained_policy("/nonexistent/model.zip")
