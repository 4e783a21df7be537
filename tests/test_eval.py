"""eval.py end to end (a quick run) and its JSON schema."""

import json
import math
from pathlib import Path

import pytest

from nss_gym import evaluation as nss_eval


@pytest.fixture(scope="module")
def quick_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("eval")
    assert (
        nss_eval.main(["--policy", "passive-optimum", "--quick", "--out", str(out), "--json", str(out / "x.json")]) == 0
    )
    return out


def test_eval_on_ray_gives_the_serial_json(quick_run, tmp_path):
    """--ray on a local Ray started in the process: the same results.json, byte for byte, as the serial run."""
    import subprocess
    import sys
    from pathlib import Path

    pytest.importorskip("ray.tune")
    root = Path(__file__).resolve().parents[1]
    cmd = [sys.executable, str(root / "eval.py"), "--policy", "passive-optimum", "--quick", "--no-figures", "--ray",
           "--out", str(tmp_path / "ray")]  # fmt: skip
    res = subprocess.run(cmd, cwd=tmp_path, capture_output=True, text=True, timeout=600)
    assert res.returncode == 0, res.stderr[-2000:]
    assert (tmp_path / "ray" / "results.json").read_bytes() == (quick_run / "results.json").read_bytes()


def test_json_schema(quick_run):
    data = json.loads((quick_run / "x.json").read_text())
    assert data == json.loads((quick_run / "results.json").read_text())
    assert data["policy"] == "passive-optimum"
    road_keys = {
        "road_class",
        "speed_kmh",
        "mass_kg",
        "conventional_rms",
        "policy_rms",
        "change_pct",
        "paper_change_pct",
        "end_stop_hits",
    }
    bump_keys = {"speed_kmh", "mass_kg", "conventional_peak", "policy_peak", "change_pct", "paper_change_pct"}
    assert [r["road_class"] for r in data["road"]] == ["A", "B", "C", "D"]
    assert [r["speed_kmh"] for r in data["road"]] == [120, 100, 90, 70]
    for r in data["road"]:
        assert road_keys <= set(r)
        assert isinstance(r["end_stop_hits"], int) and r["conventional_rms"] > 0 and r["policy_rms"] > 0
        assert math.isclose(r["change_pct"], 100 * (r["policy_rms"] / r["conventional_rms"] - 1), rel_tol=1e-9)
    assert [r["speed_kmh"] for r in data["bump"]] == [30, 40, 50]
    for r in data["bump"]:
        assert bump_keys <= set(r)
        assert r["conventional_peak"] > 0.5  # a 70 mm bump is felt: m/s^2, not mm
        assert math.isclose(r["change_pct"], 100 * (r["policy_peak"] / r["conventional_peak"] - 1), rel_tol=1e-9)


def test_csv_and_figures_are_written(quick_run):
    assert (quick_run / "table2.csv").read_text().splitlines()[0].startswith("road_class,speed_kmh,mass_kg")
    assert len((quick_run / "table3.csv").read_text().splitlines()) == 1 + 3
    for name in (
        "fig6_road_psd",
        "fig7_aw_psd_roads",
        "fig8_aw_psd_masses",
        "fig9_aw_trace",
        "fig10_bump_masses",
        "fig11_bump_speeds",
    ):
        assert (quick_run / f"{name}.png").read_bytes()[:4] == b"\x89PNG"


@pytest.mark.parametrize(
    ("argv", "msg"),
    [
        (["--policy", "magic"], "valid choices: no-nss, passive-optimum, preview-mpc, zero-stiffness"),
        (["--policy", "no-nss", "--samples", "8"], "--samples set the preview MPC: they need --policy preview-mpc"),
        (["--policy", "no-nss", "--preview-s", "0.1"], "--preview-s set the preview MPC"),
        (["--policy", "no-nss", "--knot-s", "0.2"], "--knot-s set the preview MPC"),
        (["--policy", "no-nss", "--residual-range-bar", "2"], "--residual-range-bar set the preview MPC"),
        (["--policy", "preview-mpc", "--engine", "direct"], "preview-mpc plans in the env core"),
        (["--policy", "no-nss", "--bound", "x.json"], "--bound is for a trained agent"),
        (["--policy", "no-nss", "--guard"], "--guard is for a trained agent"),
        (["--policy", "no-nss", "--no-guard"], "--no-guard is for a trained agent"),
        (["--policy", "m.zip", "--guard", "--no-guard"], "not allowed with argument"),
        (["--policy", "no-nss", "--seeds", "0"], "--seeds must be within"),
        (["--policy", "no-nss", "--duration", "nan"], "--duration must be within"),
        (["--policy", "no-nss", "--duration", "60.01"], "--duration must be a whole number of 0.02 s control steps"),
    ],
)
def test_bad_arguments_are_usage_errors(argv, msg, capsys):
    with pytest.raises(SystemExit) as e:
        nss_eval.main(argv)
    assert e.value.code == 2
    assert msg in capsys.readouterr().err


def test_the_mpc_flags_reach_the_planner_and_a_bad_one_is_refused_before_any_run(tmp_path, capsys):
    """--horizon-s, --samples, --iterations and --knot-s set agents.PreviewMPC; unset, its defaults are eval.py's."""
    from agents import PreviewMPC

    argv = ["--policy", "preview-mpc", "--horizon-s", "2.0", "--knot-s", "0.2", "--out", str(tmp_path / "a")]
    settings = nss_eval.mpc_settings(nss_eval.parse_args(argv))
    assert settings == {"horizon_s": 2.0, "samples": 8, "iterations": 4, "knot_s": 0.2}
    assert PreviewMPC(**settings).settings["knot_s"] == 0.2
    default = nss_eval.mpc_settings(nss_eval.parse_args(["--policy", "preview-mpc", "--out", str(tmp_path / "b")]))
    assert default == nss_eval.MPC_DEFAULTS
    # knots further apart than the horizon: a one-line error, and no results folder
    out = tmp_path / "c"
    assert nss_eval.main(["--policy", "preview-mpc", "--knot-s", "0.9", "--quick", "--out", str(out)]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "knot_s must be within [0.02, horizon_s] s, got 0.9" in err
    assert not (out / "results.json").exists()


def test_policies_through_the_env_match_the_direct_simulation_within_1pct():
    """passive-optimum through the env core (valve, 50 Hz) against the direct simulation of the same roads."""
    from agents import controller_factory, get_policy
    from nss_gym import rollout, study
    from nss_gym.sim import PlantParams

    cfg, params = study.StudyConfig(duration_s=12.0, discard_s=3.0), PlantParams()
    policy = get_policy("passive-optimum")
    env = rollout.run_road_study(policy, cfg, params, masses=(60.0, 90.0))
    direct = study.run_road_study(controller_factory(policy), cfg, params, masses=(60.0, 90.0), seats=("nss",))
    assert list(env["class"]) == list(direct["class"]) and list(env["mass_kg"]) == list(direct["mass_kg"])
    rel = abs(env["rms"] / direct["rms"] - 1)
    assert rel.max() < 0.01, rel
    eb = rollout.run_bump_study(policy, cfg, params, masses=(75.0,))
    db = study.run_bump_study(controller_factory(policy), cfg, params, masses=(75.0,), seats=("nss",))
    assert abs(eb["peak"] / db["peak"] - 1).max() < 0.01


def test_eval_runs_a_trained_agent_beside_the_baselines(tmp_path, capsys):
    """--policy PATH.zip: the agent, passive-optimum and zero-stiffness on the same roads, and the extra outputs."""
    from agents import training as train

    run = tmp_path / "run"
    argv = ["--algo", "ppo", "--timesteps", "512", "--n-envs", "2", "--out", str(run), "--no-progress"]
    args = train.parse_args(
        [*argv, "--eval-freq", "512", "--eval-episode-s", "6", "--hyperparams", "n_steps:256", "batch_size:256"]
    )
    train.train(args)
    out = tmp_path / "eval"
    assert nss_eval.main(["--policy", str(run / "final_model.zip"), "--quick", "--out", str(out)]) == 0
    data = json.loads((out / "results.json").read_text())
    assert set(data["baselines"]) == {"passive-optimum", "zero-stiffness"}
    vs = data["vs_passive_optimum"]
    assert len(vs["road"]) == 4 and len(vs["bump"]) == 3
    for r in vs["road"]:
        assert math.isclose(
            r["change_vs_passive_optimum_pct"], 100 * (r["policy_rms"] / r["passive_optimum_rms"] - 1), rel_tol=1e-9
        )
    passive = {r["road_class"]: r["policy_rms"] for r in data["baselines"]["passive-optimum"]["road"]}
    assert all(passive[r["road_class"]] == r["passive_optimum_rms"] for r in vs["road"])
    assert (out / "agent_pressure.png").read_bytes()[:4] == b"\x89PNG"
    assert "bound" not in vs  # no shipped bound ran --quick's roads
    assert (out / "table2_vs_passive.csv").is_file()
    # --quick has one road per cell: its worst road is the cell; the evaluation's worst is the worst cell's
    for r in vs["road"]:
        worst_road = r["worst_road_change_vs_passive_optimum_pct"]
        assert math.isclose(worst_road, r["change_vs_passive_optimum_pct"], rel_tol=1e-9)
    worst = max(vs["road"], key=lambda r: r["change_vs_passive_optimum_pct"])
    assert (vs["worst_road"]["road_class"], vs["worst_road"]["seed"]) == (worst["road_class"], worst["worst_road_seed"])
    # the held-out conditions, each against passive-optimum on the same roads
    held = {r["condition"]: r for r in data["held_out"]}
    assert list(held) == [name for name, _ in nss_eval.HELD_OUT]
    assert [r["cells"] for r in held.values()] == [4, 4, 1, 4, 4]  # --quick: 75 kg, one seed
    for r in held.values():
        assert r["worst_cell_change_vs_passive_optimum_pct"] >= r["change_vs_passive_optimum_pct"]
        assert r["end_stop_hits"] >= 0 and r["passive_end_stop_hits"] >= 0
    fast, slow = held["valve 25 ms (-50 %)"], held["valve 75 ms (+50 %)"]
    assert fast["change_vs_passive_optimum_pct"] != slow["change_vs_passive_optimum_pct"]  # the valve was changed
    assert data["config"]["guard"] is False  # ppo.yml's deploy_env_kwargs leave the guard off
    out2 = tmp_path / "eval-guard"
    argv = ["--policy", str(run / "final_model.zip"), "--quick", "--no-figures", "--no-held-out"]
    assert nss_eval.main([*argv, "--guard", "--out", str(out2)]) == 0
    data2 = json.loads((out2 / "results.json").read_text())
    assert data2["config"]["guard"] is True and "held_out" not in data2
    assert [r["policy_rms"] for r in data2["road"]] != [r["policy_rms"] for r in data["road"]]
    assert nss_eval.main([*argv, "--no-guard", "--out", str(tmp_path / "eval-no-guard")]) == 0
    data3 = json.loads((tmp_path / "eval-no-guard" / "results.json").read_text())
    assert data3["config"]["guard"] is False
    assert [r["policy_rms"] for r in data3["road"]] == [r["policy_rms"] for r in data["road"]]  # as deployed
    argv = [*argv, "--no-guard"]
    # against the preview-MPC bound on the same roads (a small MPC: the bound's settings are for eval.py)
    mpc = tmp_path / "mpc"
    small = ["--samples", "8", "--horizon-s", "0.2", "--iterations", "1"]
    assert nss_eval.main(["--policy", "preview-mpc", "--quick", "--no-figures", *small, "--out", str(mpc)]) == 0
    bound = json.loads((mpc / "results.json").read_text())
    assert bound["config"]["mpc"]["samples"] == 8 and bound["config"]["mpc"]["preview_s"] is None
    assert [r["passive_optimum_rms"] for r in bound["vs_passive_optimum"]["road"]] == list(passive.values())
    argv = [*argv, "--bound", str(mpc / "results.json"), "--out", str(tmp_path / "eval-bound")]
    assert nss_eval.main(argv) == 0
    vb = json.loads((tmp_path / "eval-bound" / "results.json").read_text())["vs_passive_optimum"]["bound"]
    agent = {r["road_class"]: r["change_vs_passive_optimum_pct"] for r in data3["vs_passive_optimum"]["road"]}
    gain = {r["road_class"]: r["change_vs_passive_optimum_pct"] for r in bound["vs_passive_optimum"]["road"]}
    assert [c["road_class"] for c in vb["cells"]] == list("ABCD")
    for c in vb["cells"]:
        assert c["seeds"] == [0]
        assert math.isclose(c["agent_change_vs_passive_optimum_pct"], agent[c["road_class"]], rel_tol=1e-9)
        assert math.isclose(c["bound_change_vs_passive_optimum_pct"], gain[c["road_class"]], rel_tol=1e-9)
        assert gain[c["road_class"]] < 0  # the MPC beats passive-optimum in every cell
        assert math.isclose(c["fraction_of_bound"], agent[c["road_class"]] / gain[c["road_class"]], rel_tol=1e-9)
    # a bound on other roads is refused before anything runs, in one line
    argv[argv.index("--out") + 1] = str(tmp_path / "eval-other")
    assert nss_eval.main([*argv, "--seed-base", "7"]) == 2
    assert not (tmp_path / "eval-other").exists()
    # so is a malformed one (it was a TypeError after the whole simulation)
    bound["vs_passive_optimum"]["per_seed"][0]["policy_rms"] = "0.3"
    (tmp_path / "bad.json").write_text(json.dumps(bound))
    argv[argv.index("--bound") + 1] = str(tmp_path / "bad.json")
    assert nss_eval.main(argv) == 2
    assert "per_seed[0] is not a row" in capsys.readouterr().err and not (tmp_path / "eval-other").exists()


@pytest.mark.parametrize(
    ("policy", "message"),
    [("no-such-policy", "unknown --policy"), ("/nonexistent/model.zip", "no model file")],
)
def test_eval_rejects_unknown_policies(policy, message, tmp_path, capsys):
    try:
        code = nss_eval.main(["--policy", policy, "--quick", "--out", str(tmp_path)])
    except SystemExit as e:
        code = e.code
    assert code == 2
    assert message in capsys.readouterr().err


def test_eval_default_roads_were_never_used_to_fit(quick_run):
    from nss_gym import calibrate, ensemble

    assert nss_eval.EVAL_SEED_BASE not in {calibrate.CALIBRATION_SEED_BASE, *ensemble.SEED_BASES}
    data = json.loads((quick_run / "results.json").read_text())
    assert data["config"]["seed_base"] == nss_eval.EVAL_SEED_BASE
    assert "PREDICTIONS" in data["provenance"]["table2"] and "FIT RESIDUALS" in data["provenance"]["table3"]


def test_seed_base_chooses_the_roads_and_a_calibration_base_is_labelled_in_sample(tmp_path, quick_run):
    out = tmp_path / "b1"
    argv = ["--policy", "passive-optimum", "--quick", "--no-figures", "--seed-base", "1", "--out", str(out)]
    assert nss_eval.main(argv) == 0
    data = json.loads((out / "results.json").read_text())
    default = json.loads((quick_run / "results.json").read_text())
    assert "FIT RESIDUALS" in data["provenance"]["table2"]
    assert [r["conventional_rms"] for r in data["road"]] != [r["conventional_rms"] for r in default["road"]]
    assert [r["conventional_peak"] for r in data["bump"]] == [r["conventional_peak"] for r in default["bump"]]


@pytest.mark.parametrize("value", ["-1", "x", "1.5"])
def test_eval_rejects_a_bad_seed_base(value, tmp_path, capsys):
    with pytest.raises(SystemExit) as e:
        nss_eval.main(["--policy", "passive-optimum", "--quick", "--seed-base", value, "--out", str(tmp_path)])
    assert e.value.code == 2
    assert "--seed-base" in capsys.readouterr().err


def test_ensemble_reports_every_member_and_the_range(tmp_path):
    from nss_gym import ensemble

    out = tmp_path / "ens"
    argv = ["--policy", "passive-optimum", "--quick", "--no-figures", "--ensemble", "--out", str(out)]
    assert nss_eval.main(argv) == 0
    ens = json.loads((out / "results.json").read_text())["ensemble"]
    assert [m["index"] for m in ens["members"]] == list(range(ensemble.size()))
    assert len(ens["table2"]) == 4 and len(ens["table3"]) == 3
    for cell in ens["table2"] + ens["table3"]:
        assert cell["change_pct_min"] <= cell["change_pct_mean"] <= cell["change_pct_max"]
    t2 = [m["table2_mean_change_pct"] for m in ens["members"]]
    assert len(set(t2)) == len(t2)  # the members are different plants


def test_ensemble_summary_gives_each_cell_the_agents_mean_and_worst_member():
    """Per cell, the agent's change against passive-optimum over the members: its mean and the worst (the
    largest, i.e. least negative) member; per member, its 12-cell mean."""

    def grid(gains):
        road = [{"road_class": c, "speed_kmh": 90.0, "mass_kg": 75.0, "change_pct": -10.0, "paper_change_pct": -9.0,
                 "end_stop_hits": 0} for c in "AB"]  # fmt: skip
        bump = [{"speed_kmh": 30.0, "mass_kg": 75.0, "change_pct": -30.0, "paper_change_pct": -31.0}]
        vs = {
            "road": [{"change_vs_passive_optimum_pct": g} for g in gains],
            "bump": [{"change_vs_passive_optimum_pct": -1.0}],
            "mean_change_vs_passive_optimum_pct": sum(gains) / len(gains),
            "passive_optimum_end_stop_hits": 0,
        }
        return {"road": road, "bump": bump, "vs": vs}

    s = nss_eval.ensemble_summary([grid([-30.0, -10.0]), grid([-20.0, -2.0])], [1, 2])
    a, b = s["table2"]
    assert (a["change_vs_passive_optimum_pct_mean"], a["change_vs_passive_optimum_pct_worst"]) == (-25.0, -20.0)
    assert (b["change_vs_passive_optimum_pct_mean"], b["change_vs_passive_optimum_pct_worst"]) == (-6.0, -2.0)
    assert [m["mean_change_vs_passive_optimum_pct"] for m in s["members"]] == [-20.0, -11.0]
    assert s["mean_change_vs_passive_optimum_pct"] == -15.5
    assert s["worst_member_change_vs_passive_optimum_pct"] == -11.0


def test_a_grid_split_by_road_class_gives_the_whole_grids_tables():
    """eval.py --ray on more CPUs than tasks splits the row-wise policies' road studies by class: assembled, the
    tables (and raw runs) are those of the unsplit calls, bit for bit."""
    from dataclasses import replace

    import numpy as np

    from agents import get_policy
    from nss_gym import study
    from nss_gym.sim import PlantParams

    class Bar:
        def update(self, n):
            pass

    params = PlantParams()
    cfg = replace(study.StudyConfig(seeds=1, duration_s=10.0), discard_s=2.0)
    policy, compare = get_policy("zero-stiffness", params.isolator), ("passive-optimum",)
    tables = []
    for split in (False, True):
        calls = nss_eval.grid_calls(policy, params, cfg, (75.0,), "env", compare, split=split)
        assert sum("/" in name for name in calls) == (8 if split else 0)  # the policy's and the baseline's roads
        res = dict(zip(calls, nss_eval.run_calls(list(calls.values()), Bar()), strict=True))
        tables.append(nss_eval.assemble_grid(res, cfg, (75.0,), "env", compare))
    whole, parts = tables
    assert parts["road"] == whole["road"] and parts["bump"] == whole["bump"] and parts["vs"] == whole["vs"]
    for key in ("rms", "aw", "end_stop_hits"):
        assert np.array_equal(parts["r_pol"][key], whole["r_pol"][key])


def test_worst_road_is_the_single_road_made_most_worse_not_the_cell_mean():
    """Two roads of a cell, one made 10 % better and one 4 % worse: the cell's mean hides what the worst shows."""

    def road(c, m, seed, pol, pas):
        return {"road_class": c, "mass_kg": m, "seed": seed, "policy_rms": pol, "passive_optimum_rms": pas}

    vs = {
        "road": [{"road_class": "A", "mass_kg": 60.0}, {"road_class": "B", "mass_kg": 60.0}],
        "per_seed": [road("A", 60.0, 7, 0.9, 1.0), road("A", 60.0, 8, 1.04, 1.0), road("B", 60.0, 7, 0.5, 0.5)],
    }
    nss_eval.add_worst_roads(vs)
    a, b = vs["road"]
    assert math.isclose(a["worst_road_change_vs_passive_optimum_pct"], 4.0) and a["worst_road_seed"] == 8
    assert math.isclose(b["worst_road_change_vs_passive_optimum_pct"], 0.0, abs_tol=1e-12)
    assert vs["worst_road"] == {"change_vs_passive_optimum_pct": a["worst_road_change_vs_passive_optimum_pct"],
                                "road_class": "A", "mass_kg": 60.0, "seed": 8}  # fmt: skip


def test_each_seed_base_gets_its_own_default_folder():
    """Results on another seed base than the default do not land in (and replace) the default base's folder."""
    base = nss_eval.parse_args(["--policy", "passive-optimum"]).out
    other = nss_eval.parse_args(["--policy", "passive-optimum", "--seed-base", "2021"]).out
    assert base == Path("results/passive-optimum") and other == Path("results/passive-optimum-base2021")
    assert nss_eval.parse_args(["--policy", "no-nss", "--quick", "--seed-base", "7"]).out.name == "no-nss-base7-quick"


@pytest.mark.parametrize("after", [0, 1])
def test_an_interrupted_eval_says_which_files_it_wrote(after, tmp_path, monkeypatch, capsys):
    """Ctrl-C while the files are written: the message names the ones in place (it said none were); a killed
    run's temporary file in --out is removed by the next run."""
    from nss_gym import evaluation

    out = tmp_path / "out"
    out.mkdir()
    stale = out / ".results.json.abc.tmp"
    stale.write_text("half")
    real, calls = evaluation.write_csv, []

    def csv_then_stop(path, rows):
        if len(calls) == after:
            raise KeyboardInterrupt
        calls.append(path)
        real(path, rows)

    monkeypatch.setattr(evaluation, "write_csv", csv_then_stop)
    assert nss_eval.main(["--policy", "passive-optimum", "--quick", "--no-figures", "--out", str(out)]) == 130
    err = capsys.readouterr().err
    assert f"written are {out / 'results.json'}" in err and ("table2.csv" in err) == (after == 1)
    assert "table3.csv" not in err and not stale.exists()


def test_an_eval_the_machine_cannot_hold_is_refused_before_it_starts(tmp_path, monkeypatch, capsys):
    """--duration 3600 --seeds 100 reached 13 GB and died of a MemoryError; now the estimate comes first."""
    from nss_gym import evaluation, study
    from nss_gym.envs import checks

    cfg = study.StudyConfig(seeds=3, duration_s=60.0)
    small = evaluation.memory_needed(cfg, study.MASSES_KG, (), False, 1)
    big = evaluation.memory_needed(study.StudyConfig(seeds=100, duration_s=3600.0), study.MASSES_KG, (), False, 1)
    assert 350 * 2**20 < small < 1000 * 2**20 and big > 100 * 2**30  # the main job's ~0.5 GB; the case
    monkeypatch.setattr(checks, "available_memory_bytes", lambda: 200 * 2**20)
    out = tmp_path / "out"
    assert nss_eval.main(["--policy", "passive-optimum", "--quick", "--out", str(out)]) == 2
    assert "more than the 0.2 GB this machine has available" in capsys.readouterr().err and not out.exists()
