"""train.py end to end on tiny runs: what a run folder holds, resuming, Ctrl-C, and the errors for bad files."""

import shutil
import zipfile
from pathlib import Path

import numpy as np
import pytest
import yaml

from agents import trained
from agents import training as train

TINY = ["--n-envs", "4", "--eval-freq", "1000", "--checkpoint-freq", "1000", "--eval-episode-s", "6", "--no-progress"]
SHORT_ENV = ["env_kwargs:{action_mode: residual, weighted_obs: true, episode_s: 6.0}"]


def tiny(algo, out, steps=2048, extra=(), hp=None):
    on_policy = algo in ("ppo", "ppo_lstm")
    hp = hp or (["n_steps:256", "batch_size:256"] if on_policy else ["learning_starts:300", "batch_size:64"])
    argv = ["--algo", algo, "--timesteps", str(steps), "--out", str(out), *TINY, "--hyperparams", *hp, *SHORT_ENV]
    return train.parse_args([*argv, *extra])


@pytest.fixture(scope="module")
def ppo_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("runs") / "ppo"
    summary = train.train(tiny("ppo", out))
    return out, summary


def test_run_folder_holds_models_with_their_statistics(ppo_run):
    out, summary = ppo_run
    assert summary["steps"] >= 2048 and not summary["interrupted"]
    for name in ("best_model", "final_model"):
        assert zipfile.is_zipfile(out / f"{name}.zip")
        meta = trained.model_meta(out / f"{name}.zip")  # the statistics travel inside the zip, as plain numbers
        assert len(meta["vecnormalize"]["obs_rms"]["mean"]) == 7 and meta["env_kwargs"]["episode_s"] == 6.0
    assert not list(out.rglob("*.pkl")), "a pickle in the run folder"
    ckpts = sorted((out / "checkpoints").glob("rl_model_*_steps.zip"))
    assert ckpts, "no periodic checkpoint"
    for c in ckpts:
        assert trained.model_meta(c)["num_timesteps"] == int(c.stem.split("_")[2])
    assert (out / "learning_curve.png").read_bytes()[:4] == b"\x89PNG"
    assert list((out / "tb").rglob("events.out.tfevents.*"))
    heldout = np.genfromtxt(out / "heldout.csv", delimiter=",", names=True)
    assert "mean_change_pct" in heldout.dtype.names and "D90" in heldout.dtype.names
    assert list(heldout["timesteps"]) == [1000, 2000, 2048]  # every --eval-freq steps, and at the end
    assert np.all(np.abs(heldout["mean_change_pct"]) < 100)  # Wk rms within +-100 % of the passive optimum's
    ev = np.load(out / "evaluations.npz")
    assert ev["results"].shape[1] == 12  # the 12 held-out Table 2 cells, one episode each
    run = yaml.safe_load((out / "run.yml").read_text())
    assert run["env_id"] == "NSSSeat-v0" and run["algo"] == "ppo"
    assert run["env_kwargs"]["action_mode"] == "residual"
    assert run["validation"]["passive_return"] < 0


def test_trained_policy_loads_and_acts_within_the_pressure_range(ppo_run):
    from nss_gym.envs.core import EnvConfig, SeatCore

    out, _ = ppo_run
    pol = trained.TrainedPolicy(out / "best_model.zip")
    assert pol.vecnorm is not None and not pol.vecnorm.training
    core = SeatCore(3, EnvConfig(**pol.env_kwargs))
    for i in range(3):
        core.rngs[i] = np.random.default_rng(i)
    core.reset_plants([0, 1, 2])
    pol.bind(core)
    p = pol.act(core.observe())
    assert p.shape == (3,) and np.all((p >= core.pa) & (p <= core.pmax))


def test_eval_takes_a_run_folder_for_its_best_model(ppo_run, tmp_path):
    from nss_gym import evaluation as evaluate

    out, _ = ppo_run
    assert trained.is_model_path(str(out)) and trained.trained_policy(str(out)).path == out / "best_model.zip"
    empty = tmp_path / "empty"
    empty.mkdir()
    (empty / "run.yml").write_text((out / "run.yml").read_text())
    with pytest.raises(ValueError, match="without a model"):
        trained.trained_policy(str(empty))
    assert evaluate.parse_args(["--policy", str(out), "--quick"]).policy == str(out)
    # one run, one results folder: the run folder and its best model's zip are named alike
    by_folder = evaluate.default_out(str(out), False)
    assert by_folder == evaluate.default_out(str(out / "best_model.zip"), False) == Path("results/ppo-best_model")


def test_resume_continues_the_run(ppo_run, tmp_path):
    out, _ = ppo_run
    run = tmp_path / "resumed"
    shutil.copytree(out, run)
    ckpt = sorted((run / "checkpoints").glob("rl_model_*_steps.zip"))[-1]
    at = trained.model_meta(ckpt)["num_timesteps"]
    before = np.load(run / "evaluations.npz")["timesteps"]
    before = before[before <= at]  # the evaluations after the checkpoint are of a branch the resume abandons
    best_before = (run / "best_model.zip").read_bytes()
    best_at = trained.model_meta(run / "best_model.zip")["num_timesteps"]
    args = train.parse_args(["--resume", str(ckpt), "--timesteps", "4096", *TINY])
    res = train.train(args)
    assert res["steps"] >= 4096
    after = np.load(run / "evaluations.npz")["timesteps"]
    assert list(after[: len(before)]) == list(before) and len(after) > len(before)  # carried on, not restarted
    assert np.all(np.diff(after) > 0)  # one history, no step count twice
    if best_at > at:  # the abandoned branch's best is kept aside, not lost
        assert (run / "checkpoints" / f"abandoned_best_model_{best_at}_steps.zip").read_bytes() == best_before
    elif res["best_at_steps"] in before:  # the old best still stands: its file was not overwritten
        assert (run / "best_model.zip").read_bytes() == best_before
    assert yaml.safe_load((run / "run.yml").read_text())["result"]["steps"] == res["steps"]


def test_resume_keeps_the_runs_frequencies_and_counts_its_own_segment(ppo_run, tmp_path):
    """Resumed without --eval-freq/--checkpoint-freq, a run keeps its own (run.yml); steps/s is this segment's;
    heldout.csv's wall time goes on from where the run was."""
    out, _ = ppo_run
    run = tmp_path / "resumed"
    shutil.copytree(out, run)
    ckpt = run / "checkpoints" / "rl_model_1000_steps.zip"
    assert yaml.safe_load((run / "run.yml").read_text())["freqs"] == {"eval_freq": 1000, "checkpoint_freq": 1000}
    h0 = np.genfromtxt(run / "heldout.csv", delimiter=",", names=True)
    walls = h0["wall_s"][h0["timesteps"] <= 1000]  # the rows of the run up to the checkpoint
    res = train.train(train.parse_args(["--resume", str(ckpt), "--timesteps", "3072", "--eval-episode-s", "6",
                                        "--no-progress"]))  # fmt: skip
    steps = res["steps"]  # PPO ends on a whole rollout (1024 steps here): at or past 3072
    assert steps >= 3072 and res["steps_this_segment"] == steps - 1000
    # wall_s and steps_per_s are rounded to 0.1: the rate is the segment over a wall within 0.05 s of wall_s, to
    # 0.05 steps/s (a 1 s segment on a fast machine moved it by 2.3 %, past the 1 % this held before)
    seg, wall = res["steps_this_segment"], res["wall_s"]
    assert seg / (wall + 0.05) - 0.05 <= res["steps_per_s"] <= seg / max(wall - 0.05, 1e-9) + 0.05
    h = np.genfromtxt(run / "heldout.csv", delimiter=",", names=True)
    every = list(range(2000, steps + 1, 1000))  # the run's 1000-step interval, then the end
    assert list(h["timesteps"][: len(walls)]) == [1000] * len(walls)
    assert list(h["timesteps"][len(walls) :]) == every + ([steps] if steps % 1000 else [])
    assert np.all(np.diff(h["wall_s"]) >= 0) and h["wall_s"][len(walls)] >= walls[-1]
    assert max(int(c.stem.split("_")[2]) for c in (run / "checkpoints").glob("rl_model_*.zip")) == every[-1]


def test_a_run_shorter_than_the_evaluation_interval_still_ends_judged(tmp_path, capsys):
    out = tmp_path / "short"
    res = train.train(tiny("ppo", out, steps=512, extra=["--eval-freq", "50000"]))
    assert res["steps"] < 50000 and res["best_at_steps"] == res["steps"]  # one rollout, then judged
    assert (out / "best_model.zip").is_file() and (out / "learning_curve.png").is_file()
    h = np.atleast_1d(np.genfromtxt(out / "heldout.csv", delimiter=",", names=True))
    assert list(h["timesteps"]) == [res["steps"]]
    # the summary gives the judged figure, not only returns; and the steps past --timesteps are announced
    assert res["judged_change_pct"] == res["best_model_judged_change_pct"] == round(h["mean_change_pct"][0], 2)
    printed = capsys.readouterr()
    assert "judged_change_pct" in printed.out
    assert f"asked for 512, it runs to {res['steps']:,}" in printed.err and res["steps"] == 1024  # 4 envs x 256


def test_help_shows_the_evaluation_and_checkpoint_defaults(capsys):
    with pytest.raises(SystemExit):
        train.parse_args(["--help"])
    text = " ".join(capsys.readouterr().out.split())
    assert f"default: {train.EVAL_FREQ}" in text and f"default: {train.CHECKPOINT_FREQ}" in text


def test_torch_threads_default_to_the_cores_this_process_may_use_at_most_two(monkeypatch):
    monkeypatch.setattr(train.os, "sched_getaffinity", lambda pid: {3}, raising=False)
    assert train.parse_args(["--algo", "ppo"]).threads == 1  # one core allowed: one thread, whatever the machine has
    monkeypatch.setattr(train.os, "sched_getaffinity", lambda pid: set(range(16)), raising=False)
    assert train.parse_args(["--algo", "ppo"]).threads == train.MAX_DEFAULT_THREADS == 2
    assert train.parse_args(["--algo", "ppo", "--threads", "5"]).threads == 5


@pytest.mark.parametrize("algo", ["ppo", "sac"])
def test_envs_are_stepped_on_one_torch_thread_and_the_updates_on_the_asked_threads(algo, tmp_path):
    import torch
    from stable_baselines3.common.callbacks import BaseCallback

    seen = {"step": set(), "update": set()}

    class Threads(BaseCallback):  # after train.py's own callbacks: sees the threads each phase runs with
        def _on_step(self):
            seen["step"].add(torch.get_num_threads())
            return True

        def _on_rollout_end(self):
            seen["update"].add(torch.get_num_threads())

    train.train(tiny(algo, tmp_path / algo, steps=1024, extra=["--threads", "2"]), extra_callbacks=[Threads()])
    assert seen == {"step": {1}, "update": {2}}
    assert torch.get_num_threads() == 2  # the asked threads again once the run has ended


def test_the_evaluation_pass_gives_the_judges_own_figure(tmp_path, monkeypatch):
    """heldout.csv's Wk change comes from the EvalCallback's own pass over the held-out roads (one pass, not two):
    at every evaluation it equals what the judge measures in a pass of its own with the same model."""
    judges, seen = [], []
    made = train.HeldOutComfort.__init__

    def keep(self, *a, **k):
        made(self, *a, **k)
        judges.append(self)

    def on_evaluation(model, change):
        seen.append((np.array(change), judges[0].change_pct(model, model.get_vec_normalize_env())))

    monkeypatch.setattr(train.HeldOutComfort, "__init__", keep)
    train.train(tiny("ppo", tmp_path / "ppo", steps=2048), on_evaluation=on_evaluation)
    assert len(judges) == 1 and len(seen) >= 2
    for change, own in seen:
        assert change.shape == (12,) and np.abs(own).max() > 0.01
        np.testing.assert_allclose(change, own, rtol=0, atol=1e-9)


def test_sac_warns_before_learning_starts_and_keeps_only_the_newest_buffer(tmp_path, capsys):
    out = tmp_path / "sac"
    args = tiny("sac", out, steps=800, extra=["--checkpoint-freq", "200"], hp=["learning_starts:1000", "batch_size:64"])
    train.train(args)
    assert "nothing will be learned" in capsys.readouterr().err
    ckpts = sorted((out / "checkpoints").glob("rl_model_*_steps.zip"), key=lambda p: int(p.stem.split("_")[2]))
    assert len(ckpts) == 4
    assert [p.name for p in (out / "checkpoints").glob("*.npz")] == [trained.replay_buffer_path(ckpts[-1]).name]


def test_init_from_starts_a_new_run_from_another_models_weights_and_statistics(ppo_run, tmp_path):
    """--init-from: the source's weights (unchanged by a learning rate of 0) and its VecNormalize statistics,
    which go on counting; a new run folder and step count; another algorithm is refused."""
    import torch
    from stable_baselines3 import PPO

    out, _ = ppo_run
    src = out / "final_model.zip"
    new = tmp_path / "fine"
    hp = ["n_steps:256", "batch_size:256", "learning_rate:0.0", *SHORT_ENV]
    argv = ["--algo", "ppo", "--timesteps", "1024", "--out", str(new), *TINY, "--init-from", str(src)]
    res = train.train(train.parse_args([*argv, "--hyperparams", *hp]))
    assert res["steps"] == 1024  # counted from 0: a new run
    a = PPO.load(src, device="cpu").policy.state_dict()  # the test's own file: SB3's own loader as the reference
    b = trained.load_model(new / "final_model.zip", trained.read_run(new / "final_model.zip")).policy.state_dict()
    assert a.keys() == b.keys() and all(torch.equal(a[k], b[k]) for k in a)
    n0 = trained.model_meta(src)["vecnormalize"]["obs_rms"]["count"]
    n1 = trained.model_meta(new / "final_model.zip")["vecnormalize"]["obs_rms"]["count"]
    assert n1 == pytest.approx(n0 + 1024, abs=8)
    assert yaml.safe_load((new / "run.yml").read_text())["init_from"] == str(src)
    with pytest.raises(ValueError, match="is a PPO model, not SAC"):
        train.train(train.parse_args(["--algo", "sac", "--out", str(tmp_path / "s"), *TINY, "--init-from", str(src)]))
    with pytest.raises(SystemExit):
        train.parse_args(["--resume", str(src), "--init-from", str(src)])


def test_ctrl_c_saves_a_checkpoint_that_resumes(tmp_path):
    from stable_baselines3.common.callbacks import BaseCallback

    class CtrlC(BaseCallback):
        def _on_step(self):
            if self.num_timesteps >= 600:
                raise KeyboardInterrupt
            return True

    out = tmp_path / "sac"
    res = train.train(tiny("sac", out, steps=5000), extra_callbacks=[CtrlC()])
    assert res["interrupted"] and 600 <= res["steps"] < 5000
    saved = out / "checkpoints" / f"interrupted_{res['steps']}_steps.zip"
    assert saved.is_file() and trained.model_meta(saved)["vecnormalize"] is not None
    assert trained.replay_buffer_path(saved).suffix == ".npz"  # SAC resumes with its replay buffer: plain arrays
    with np.load(trained.replay_buffer_path(saved), allow_pickle=False) as z:
        # every transition up to the interrupted step (the callback runs before that step's is stored), 4 plants
        assert res["steps"] - 4 <= int(z["pos"]) * 4 <= res["steps"] and z["observations"].shape[1:] == (4, 7)
    res2 = train.train(train.parse_args(["--resume", str(saved), "--timesteps", "1200", *TINY]))
    assert res2["steps"] >= 1200 and not res2["interrupted"]


def test_bad_files_give_clear_errors(ppo_run, tmp_path, capsys):
    out, _ = ppo_run
    assert train.main(["--resume", str(tmp_path / "missing.zip")]) == 2
    assert "no model file" in capsys.readouterr().err
    assert train.main(["--resume", str(out / "best_model.zip"), "--algo", "sac"]) == 2
    assert "is a PPO model" in capsys.readouterr().err

    # a model of another env (Pendulum-v1, 3 observations) in a run folder that claims NSSSeat-v0
    import gymnasium as gym
    from stable_baselines3 import PPO

    other = tmp_path / "other"
    other.mkdir()
    shutil.copy(out / "run.yml", other / "run.yml")
    PPO("MlpPolicy", gym.make("Pendulum-v1"), n_steps=64, batch_size=64, device="cpu").save(other / "m.zip")
    with pytest.raises(ValueError, match=r"observations of shape \(3,\)"):
        trained.TrainedPolicy(other / "m.zip")

    # the right model with statistics of another observation size inside
    from stable_baselines3.common.env_util import make_vec_env
    from stable_baselines3.common.vec_env import VecNormalize

    mixed = tmp_path / "mixed"
    mixed.mkdir()
    shutil.copy(out / "run.yml", mixed / "run.yml")
    meta = trained.model_meta(out / "best_model.zip")
    pendulum = VecNormalize(make_vec_env("Pendulum-v1", n_envs=1))
    trained.write_model_zip(
        (out / "best_model.zip").read_bytes(),
        mixed / "m.zip",
        {**meta, "vecnormalize": trained.vecnormalize_state(pendulum)},
    )
    with pytest.raises(ValueError, match=r"VecNormalize statistics .* shape \(3,\)"):
        trained.TrainedPolicy(mixed / "m.zip")
    bad = {**meta["vecnormalize"], "obs_rms": {**meta["vecnormalize"]["obs_rms"], "var": [-1.0] * 7}}
    trained.write_model_zip((out / "best_model.zip").read_bytes(), mixed / "m.zip", {**meta, "vecnormalize": bad})
    with pytest.raises(ValueError, match="variance is < 0"):
        trained.TrainedPolicy(mixed / "m.zip")

    # an older run's layout: the statistics a pickle beside a zip without them, read only with allow_pickle
    with zipfile.ZipFile(out / "best_model.zip") as z, zipfile.ZipFile(mixed / "m.zip", "w") as w:
        for name in z.namelist():
            if name != trained.META:
                w.writestr(name, z.read(name))
    with pytest.raises(ValueError, match="no VecNormalize statistics"):
        trained.TrainedPolicy(mixed / "m.zip")
    stats = trained.load_vecnormalize(out / "best_model.zip", trained.load_agent(out / "best_model.zip")[1].venv)
    stats.save(mixed / "m_vecnormalize.pkl")
    with pytest.raises(ValueError, match="allow-pickle"):
        trained.TrainedPolicy(mixed / "m.zip")
    old = trained.TrainedPolicy(mixed / "m.zip", allow_pickle=True)
    assert np.array_equal(old.vecnorm.obs_rms.mean, stats.obs_rms.mean)
    (mixed / "m_vecnormalize.pkl").write_bytes(b"not a pickle")
    with pytest.raises(ValueError, match="not a VecNormalize file"):
        trained.TrainedPolicy(mixed / "m.zip", allow_pickle=True)
    (mixed / "m.zip").write_bytes(b"not a zip")
    with pytest.raises(ValueError, match="not a stable-baselines3 model zip"):
        trained.TrainedPolicy(mixed / "m.zip")


@pytest.mark.parametrize(
    ("argv", "message"),
    [
        (["--algo", "ppo", "--hyperparams", "no_such_thing:1"], "unknown hyperparameters for PPO"),
        (["--algo", "ppo", "--hyperparams", "learning_rate"], "KEY:VALUE"),
        (["--algo", "sac", "--hyperparams", "env_kwargs:{road_classes: Z}"], "road_classes must be letters"),
        (["--algo", "ppo", "--hyperparams-file", "/nonexistent.yml"], "no hyperparameter file"),
    ],
)
def test_bad_hyperparameters_give_clear_errors(argv, message, tmp_path, capsys):
    assert train.main([*argv, "--out", str(tmp_path / "x"), "--timesteps", "10", "--no-progress"]) == 2
    assert message in capsys.readouterr().err


#: values SB3 takes and then fails on mid-run (NaN actions, an UnboundLocalError) or trains nonsense with
MEANINGLESS = [
    ("ppo", "gamma:2.5", "gamma"), ("ppo", "gamma:.nan", "gamma"), ("ppo", "gamma:0", "gamma"),
    ("ppo", "clip_range:-1", "clip_range"), ("ppo", "clip_range:lin_-0.2", "clip_range"),
    ("ppo", "n_epochs:0", "n_epochs"), ("ppo", "n_steps:2.5", "n_steps"), ("ppo", "gae_lambda:1.5", "gae_lambda"),
    ("ppo", "ent_coef:-1", "ent_coef"), ("ppo", "learning_rate:lin_x", "learning_rate"),
    ("ppo", "learning_rate:-0.001", "learning_rate"),
    ("sac", "tau:.nan", "tau"), ("sac", "buffer_size:0", "buffer_size"), ("sac", "ent_coef:auto_-1", "ent_coef"),
    ("sac", "gradient_steps:0", "gradient_steps"), ("tqc", "top_quantiles_to_drop_per_net:-1", "top_quantiles"),
    ("crossq", "policy_delay:0", "policy_delay"), ("ppo_lstm", "gamma:1.01", "gamma"),
]  # fmt: skip


@pytest.mark.parametrize(("algo", "word", "name"), MEANINGLESS)
def test_a_meaningless_hyperparameter_is_refused_before_anything_is_made(algo, word, name, tmp_path, capsys):
    out = tmp_path / "run"
    argv = ["--algo", algo, "--hyperparams", word, "--out", str(out), "--timesteps", "300", *TINY]
    assert train.main(argv) == 2
    err = capsys.readouterr().err
    assert f"hyperparameter {name}" in err and err.count("\n") == 1
    assert not out.exists()  # no half-made run folder


@pytest.mark.parametrize("algo", trained.ALGOS)
def test_every_shipped_yml_means_what_it_says(algo):
    hp = train.load_hyperparams(train.HYPERPARAMS[algo], algo, trained.ENV_ID)
    train.check_meanings({k: v for k, v in hp.items() if k not in train.OWN_KEYS})


@pytest.mark.parametrize(
    "argv", [["--timesteps", "0"], ["--n-envs", "0"], ["--seed", "-1"], ["--eval-episode-s", "1"], []]
)
def test_bad_arguments_exit_with_usage(argv):
    with pytest.raises(SystemExit) as e:
        train.parse_args(argv if argv == [] else ["--algo", "ppo", *argv])
    assert e.value.code == 2


def test_hyperparams_files_have_rl_zoo_layout():
    import stable_baselines3 as sb3

    for algo in ("ppo", "sac"):
        doc = yaml.safe_load(train.HYPERPARAMS[algo].read_text())
        assert set(doc) == {"NSSSeat-v0", "nss-gym"}  # rl-zoo3 reads the env id's section, train.py both
        hp = doc["NSSSeat-v0"]
        assert {"n_envs", "n_timesteps", "policy"} <= set(hp) and "deploy_env_kwargs" not in hp
        assert isinstance(hp["policy_kwargs"], str)  # rl-zoo3's "dict(...)" string
        merged = train.load_hyperparams(train.HYPERPARAMS[algo], algo, "NSSSeat-v0")
        deploy = merged["deploy_env_kwargs"]
        # the training-only penalties off; both learn their end stops (no guard as deployed)
        assert deploy["guard"] is False and deploy["travel_penalty"] == deploy["peak_penalty"] == 0.0
        train.resolve(merged, getattr(sb3, algo.upper()))  # raises on a key the algorithm does not take


def test_the_look_ahead_yml_is_ppo_yml_with_the_look_ahead_and_a_wider_residual_range_alone():
    """agents/hyperparams/ppo_preview.yml (the shipped ppo-preview) trains as ppo.yml does but for the look-ahead's
    arguments and the residual range of +-4 bar, so that its comparison with ppo.yml at that range (ablation row
    narrow-e3-512-r4) is of the sensor alone; and the judge reads it clean."""
    ppo = train.load_hyperparams(train.HYPERPARAMS["ppo"], "ppo", trained.ENV_ID)
    path = train.HYPERPARAMS["ppo"].with_name("ppo_preview.yml")
    preview = train.load_hyperparams(path, "ppo", trained.ENV_ID)
    look = {"preview_s": 0.1, "preview_points": 5, "preview_noise_m": 0.0005, "residual_range_bar": 4.0}
    assert preview["env_kwargs"] == {**ppo["env_kwargs"], **look}
    assert {k: v for k, v in preview.items() if k != "env_kwargs"} == {
        k: v for k, v in ppo.items() if k != "env_kwargs"
    }
    assert trained.JUDGED_ON["preview_noise_m"] == 0.0 and trained.JUDGED_ON["sensor_noise"] is False


def test_the_held_out_judge_fixes_what_training_randomises():
    """best_model.zip and heldout.csv are judged on the nominal plant and valve with clean sensors, whatever the
    training env draws, so that every evaluation of a run sees the same plants."""
    kw = {"plant": "ensemble", "valve_jitter": 0.5, "sensor_noise": True, "action_mode": "residual"}
    core, scenarios = train.validation_core(kw, 6.0)
    assert core.cfg.plant_set == "nominal" and core.cfg.valve_jitter == 0.0 and not core.cfg.sensor_noise
    train.restart(core, scenarios)
    assert {sc["plant_index"] for sc in core.scenario} == {None}
    assert {sc["valve_time_constant_s"] for sc in core.scenario} == {core.cfg.valve_time_constant_s}
    for algo in ("ppo", "sac"):  # the yml trains over the unknowns by default
        env_kwargs = yaml.safe_load(train.HYPERPARAMS[algo].read_text())[trained.ENV_ID]["env_kwargs"]
        assert env_kwargs["plant"] == "ensemble" and env_kwargs["valve_jitter"] == 0.5 and env_kwargs["sensor_noise"]


#: sb3-contrib's algorithms (TQC and CrossQ off-policy, RecurrentPPO with an LSTM): train.py trains each
CONTRIB = ("tqc", "crossq", "ppo_lstm")


@pytest.fixture(scope="module", params=CONTRIB)
def contrib_run(request, tmp_path_factory):
    out = tmp_path_factory.mktemp("runs") / request.param
    steps = 2048 if request.param == "ppo_lstm" else 600  # one PPO rollout of 4 x 256 twice; 300 learning steps
    summary = train.train(tiny(request.param, out, steps=steps, extra=["--checkpoint-freq", "300"]))
    return request.param, out, summary


def test_contrib_algorithms_train_load_and_resume(contrib_run, tmp_path):
    """Each sb3-contrib algorithm trains, is read back as itself with nothing unpickled, acts as a Policy, and
    resumes from a checkpoint (an off-policy learner with its replay buffer)."""
    from nss_gym.envs.core import EnvConfig, SeatCore

    algo, out, summary = contrib_run
    assert not summary["interrupted"] and summary["steps"] >= 600
    for name in ("best_model.zip", "final_model.zip"):
        assert trained.model_algo(out / name) == algo
    pol = trained.trained_policy(str(out))
    assert type(pol.model).__name__ == trained.ALGO_CLASSES[algo][1]
    core = SeatCore(2, EnvConfig(**pol.env_kwargs))
    for i in range(2):
        core.rngs[i] = np.random.default_rng(i)
    core.reset_plants([0, 1])
    pol.bind(core)
    pol.reset()
    p = pol.act(core.observe())
    assert p.shape == (2,) and np.all((p >= core.pa) & (p <= core.pmax))
    run = tmp_path / "resumed"
    shutil.copytree(out, run)
    ckpt = sorted((run / "checkpoints").glob("rl_model_*_steps.zip"), key=lambda c: int(c.stem.split("_")[2]))[-1]
    if algo != "ppo_lstm":
        assert trained.replay_buffer_path(ckpt).is_file()
    res = train.train(train.parse_args(["--resume", str(ckpt), "--timesteps", str(summary["steps"] + 256), *TINY]))
    assert res["steps"] >= summary["steps"] + 256 and res["steps_this_segment"] > 0


@pytest.mark.parametrize("contrib_run", ["ppo_lstm"], indirect=True)
def test_a_recurrent_agent_remembers_within_a_run_and_forgets_between_runs(contrib_run):
    """RecurrentPPO's action depends on what it saw before (its LSTM state is carried step to step), and every
    run starts from an empty memory (TrainedPolicy.reset), so the same run gives the same commands twice."""
    from nss_gym.envs.core import EnvConfig, SeatCore

    _, out, _ = contrib_run
    pol = trained.trained_policy(str(out / "final_model.zip"))
    assert pol.actor.recurrent
    core = SeatCore(1, EnvConfig(**pol.env_kwargs))
    core.rngs[0] = np.random.default_rng(0)
    core.reset_plants([0])
    pol.bind(core)
    rng = np.random.default_rng(1)
    obs = np.repeat(core.observe(), 40, axis=0) * rng.uniform(0.5, 1.5, (40, core.observe().shape[1]))

    def run():
        pol.reset()
        return np.array([pol.act(o[None])[0] for o in obs])

    first, again = run(), run()
    np.testing.assert_array_equal(first, again)  # a fresh memory each run
    pol.reset()
    alone = np.array([(pol.reset(), pol.act(o[None])[0])[1] for o in obs])  # each step with an empty memory
    assert alone[0] == first[0] and np.abs(alone[1:] - first[1:]).max() > 0.0  # the past changed the action


def test_an_export_replaces_an_agent_only_when_asked_and_refuses_a_file_as_its_folder(ppo_run, tmp_path, capsys):
    out, _ = ppo_run
    dest = tmp_path / "shipped"
    first = out / "checkpoints" / "rl_model_1000_steps.zip"  # saved before the first update: not final's weights
    assert trained.main([str(first), str(dest)]) == 0
    assert trained.model_file(str(dest)) == dest / "model.zip"  # eval.py --policy DEST evaluates the export
    before = (dest / "model.zip").read_bytes()
    assert trained.main([str(out / "final_model.zip"), str(dest)]) == 2  # another model, same folder: refused
    assert "already exist: give --overwrite" in capsys.readouterr().err
    assert (dest / "model.zip").read_bytes() == before
    assert trained.main([str(out / "final_model.zip"), str(dest), "--overwrite"]) == 0
    assert (dest / "model.zip").read_bytes() != before
    a_file = tmp_path / "model.zip"
    a_file.write_bytes(b"mine")
    assert trained.main([str(out / "best_model.zip"), str(a_file)]) == 2
    assert "is a file" in capsys.readouterr().err and a_file.read_bytes() == b"mine"


@pytest.mark.parametrize(
    ("key", "value", "message"),
    [
        ("freqs", "x", "freqs must be a mapping"),
        ("seed", "abc", "seed must be a whole number"),
        ("seed", -1, "seed must be a whole number"),
        ("deploy_env_kwargs", [2], "deploy_env_kwargs must be a mapping"),
        ("normalize", "maybe", "normalize 'maybe' is not a literal"),
        ("normalize", 3, "normalize must be true, false or a mapping"),
        ("total_timesteps", "lots", "total_timesteps must be a whole number"),
        ("n_envs", 0, "n_envs must be a whole number"),
        ("validation", 5, "validation must be a mapping"),
    ],
)
def test_a_malformed_run_file_is_a_one_line_error_naming_the_field(ppo_run, tmp_path, key, value, message):
    """run.yml's fields are checked when it is read (a resumed run's freqs were an AttributeError, its seed a
    TypeError mid-setup, a nonsense normalize was accepted)."""
    out, _ = ppo_run
    run = yaml.safe_load((out / "run.yml").read_text())
    run[key] = value
    f = tmp_path / "run.yml"
    f.write_text(yaml.safe_dump(run))
    with pytest.raises(ValueError, match=message) as e:
        trained.read_run_file(f)
    assert str(f) in str(e.value) and "\n" not in str(e.value)


def test_the_unknown_hyperparameter_error_lists_only_public_names(tmp_path, capsys):
    assert train.main(["--algo", "ppo", "--hyperparams", "no_such_thing:1", "--out", str(tmp_path / "x")]) == 2
    err = capsys.readouterr().err
    assert "no_such_thing" in err and "n_epochs" in err and "_init_setup_model" not in err
