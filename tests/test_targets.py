"""benchmarks/targets.py and compare_cells.py: each target of the agents' issue is read off eval.py's results.json
as it says, and two agents set side by side."""

import copy
import importlib.util
import json
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
spec = importlib.util.spec_from_file_location("targets", ROOT / "benchmarks" / "targets.py")
targets = importlib.util.module_from_spec(spec)
spec.loader.exec_module(targets)


def cell(cls, mass, change, hits=0, passive_hits=0):
    return {"road_class": cls, "mass_kg": mass, "change_vs_passive_optimum_pct": change, "end_stop_hits": hits,
            "passive_optimum_end_stop_hits": passive_hits}  # fmt: skip


#: results.json of an agent that meets every target, with each figure just inside its bound
PASSING = {
    "vs_passive_optimum": {
        "road": [cell("A", 60.0, -30.0), cell("D", 90.0, -3.0, hits=2, passive_hits=2)],
        "bump": [{"change_vs_passive_optimum_pct": 0.0}, {"change_vs_passive_optimum_pct": -2.0}],
        "mean_change_vs_passive_optimum_pct": -16.5,
        "end_stop_hits": 2,
        "passive_optimum_end_stop_hits": 2,
        "worst_road": {"change_vs_passive_optimum_pct": 1.0, "road_class": "D", "mass_kg": 90.0, "seed": 1},
    },
    "held_out": [
        {
            "condition": "mass 105 kg",
            "change_vs_passive_optimum_pct": -0.01,
            "worst_cell_change_vs_passive_optimum_pct": 3.0,
        }
    ],
}

#: one figure moved just past its bound, and the target that must then be missed
MISSES = {
    "mean": (("vs_passive_optimum", "mean_change_vs_passive_optimum_pct"), -16.49, "12-cell mean"),
    "cell": (("vs_passive_optimum", "road", 1, "change_vs_passive_optimum_pct"), -2.99, "every cell"),
    "road": (("vs_passive_optimum", "worst_road", "change_vs_passive_optimum_pct"), 1.01, "every road"),
    "contacts": (("vs_passive_optimum", "road", 1, "end_stop_hits"), 3, "end-stop contacts"),
    "bump": (("vs_passive_optimum", "bump", 0, "change_vs_passive_optimum_pct"), 0.01, "bump peaks"),
    "held-out mean": (("held_out", 0, "change_vs_passive_optimum_pct"), 0.0, "held out mass 105 kg"),
    "held-out cell": (("held_out", 0, "worst_cell_change_vs_passive_optimum_pct"), 3.01, "held out mass 105 kg"),
}


def test_an_agent_at_every_bound_meets_every_target(tmp_path, capsys):
    assert all(met for _, met, _ in targets.checks(PASSING))
    (tmp_path / "r.json").write_text(json.dumps(PASSING))
    assert targets.main([str(tmp_path / "r.json")]) == 0
    assert "every target met" in capsys.readouterr().out


@pytest.mark.parametrize("which", list(MISSES))
def test_one_figure_past_its_bound_misses_that_target_alone(which, tmp_path):
    path, value, target = MISSES[which]
    doc = copy.deepcopy(PASSING)
    node = doc
    for key in path[:-1]:
        node = node[key]
    node[path[-1]] = value
    missed = [t for t, met, _ in targets.checks(doc) if not met]
    assert len(missed) == 1 and missed[0].startswith(target), missed
    (tmp_path / "r.json").write_text(json.dumps(doc))
    assert targets.main([str(tmp_path / "r.json")]) == 1


def test_the_look_ahead_agents_targets_are_its_own(tmp_path):
    """``--preview``: mean <= -22 % and every cell <= -5 % (issue: the road look-ahead), end stops and bump peaks
    as for the agents; the worst road and the held-out conditions are not its targets."""
    doc = copy.deepcopy(PASSING)
    assert [t for t, met, _ in targets.checks(doc, preview=True) if not met] == [
        "12-cell mean <= -22.0 %",
        "every cell <= -5.0 %",
    ]
    v = doc["vs_passive_optimum"]
    v["mean_change_vs_passive_optimum_pct"], v["road"][1]["change_vs_passive_optimum_pct"] = -22.0, -5.0
    v["worst_road"]["change_vs_passive_optimum_pct"], doc["held_out"][0]["change_vs_passive_optimum_pct"] = 9.0, 9.0
    assert all(met for _, met, _ in targets.checks(doc, preview=True))
    v["mean_change_vs_passive_optimum_pct"] = -21.99
    (tmp_path / "r.json").write_text(json.dumps(doc))
    assert targets.main(["--preview", str(tmp_path / "r.json")]) == 1
    v["mean_change_vs_passive_optimum_pct"], v["road"][1]["end_stop_hits"] = -22.0, 3
    assert [t for t, met, _ in targets.checks(doc, preview=True) if not met] == [
        "end-stop contacts <= passive's in every cell"
    ]


def test_results_of_a_baseline_are_refused(tmp_path):
    (tmp_path / "r.json").write_text(json.dumps({"road": []}))
    with pytest.raises(SystemExit):
        targets.main([str(tmp_path / "r.json")])


def test_compare_cells_sets_two_agents_side_by_side_on_the_same_roads_only(tmp_path, capsys):
    """benchmarks/compare_cells.py: per cell the first's change, the second's and their difference; runs on other
    roads (passive-optimum's rms differs) are refused."""
    spec = importlib.util.spec_from_file_location("compare_cells", ROOT / "benchmarks" / "compare_cells.py")
    cc = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(cc)

    def run(changes, passive=0.3):
        road = [{"road_class": c, "mass_kg": 75.0, "change_vs_passive_optimum_pct": x, "passive_optimum_rms": passive}
                for c, x in zip("AB", changes, strict=True)]  # fmt: skip
        return {"vs_passive_optimum": {"road": road, "mean_change_vs_passive_optimum_pct": sum(changes) / 2}}

    paths = []
    for name, doc in (("a", run([-20.0, -10.0])), ("b", run([-15.0, -12.5])), ("c", run([-15.0, -12.5], 0.31))):
        paths.append(tmp_path / f"{name}.json")
        paths[-1].write_text(json.dumps(doc))
    assert cc.main([str(paths[0]), str(paths[1]), "--labels", "preview", "none"]) == 0
    out = capsys.readouterr().out
    assert "| A 75 kg | -20.00 % | -15.00 % | -5.00 |" in out and "| B 75 kg | -10.00 % | -12.50 % | +2.50 |" in out
    assert "| 12-cell mean | -15.00 % | -13.75 % | -1.25 |" in out and "| cell | preview | none |" in out
    with pytest.raises(SystemExit):
        cc.main([str(paths[0]), str(paths[2])])
