"""rl-baselines3-zoo as a client: the hyperparameter files both tools read, rl-zoo3's own entry points (train,
enjoy, -optimize) on NSSSeat-v0, and an rl-zoo3 run evaluated by eval.py's loader."""

import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from agents import trained, zoo
from nss_gym import evaluation as evaluate

pytest.importorskip("rl_zoo3")
ROOT = Path(__file__).resolve().parents[1]


def zoo_cli(module: str, *args: str, cwd: Path, timeout: float = 300.0) -> subprocess.CompletedProcess:
    """``python -m rl_zoo3.MODULE ARGS`` in a fresh process, as a user runs it."""
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    cmd = [sys.executable, "-m", f"rl_zoo3.{module}", "--env", trained.ENV_ID, "--gym-packages", "nss_gym", *args]
    return subprocess.run(cmd, cwd=cwd, env=env, capture_output=True, text=True, timeout=timeout)


def eval_env_words(algo: str) -> list[str]:
    """What ``$(python -m agents.zoo eval-env-kwargs ALGO)`` gives the shell: the words it prints."""
    out = subprocess.run(
        [sys.executable, "-m", "agents.zoo", "eval-env-kwargs", algo], cwd=ROOT, capture_output=True, text=True
    )
    assert out.returncode == 0, out.stderr
    return out.stdout.split()


@pytest.fixture(scope="module")
def zoo_run(tmp_path_factory):
    """A PPO run of 1024 steps trained by rl-zoo3's own train, with the shipped file and an evaluation."""
    logs = tmp_path_factory.mktemp("zoo")
    res = zoo_cli(
        "train", "--algo", "ppo", "--conf-file", str(ROOT / "agents/hyperparams/ppo.yml"), "-n", "1024",
        "--hyperparams", "n_envs:2", "n_steps:256", "batch_size:256", "--eval-freq", "256", "--eval-episodes", "1",
        "--seed", "1", "-f", str(logs), "--eval-env-kwargs", *eval_env_words("ppo"), cwd=logs,
    )  # fmt: skip
    assert res.returncode == 0, res.stderr[-2000:]
    return logs / "ppo" / f"{trained.ENV_ID}_1"


def test_rl_zoo3_reads_the_files_as_train_py_does():
    """rl-zoo3's reader takes the env id's section; train.py's adds its own section; the two agree on the rest."""
    from rl_zoo3.exp_manager import ExperimentManager

    for algo in trained.ALGOS:
        path = zoo.hyperparams_file(algo)
        manager = ExperimentManager.__new__(ExperimentManager)  # only its reader: no envs, no model
        manager.config, manager.algo = str(path), algo
        manager.storage = manager.study_name = manager.trial_id = None
        manager.custom_hyperparams, manager.env_kwargs, manager._eval_env_kwargs_args = None, {}, None
        manager._is_atari = False
        manager.env_name = type("Name", (), {"gym_id": trained.ENV_ID})()
        theirs, _ = manager.read_hyperparameters()
        ours = zoo.read_hyperparams(path)
        assert "deploy_env_kwargs" not in theirs  # rl-zoo3 would hand it to the algorithm
        assert {k: v for k, v in ours.items() if k != "deploy_env_kwargs"} == theirs


def test_eval_env_words_are_what_rl_zoo3_parses_to_the_deployed_env():
    import argparse

    from rl_zoo3.utils import StoreDict

    ap = argparse.ArgumentParser()
    ap.add_argument("--eval-env-kwargs", nargs="+", action=StoreDict)
    for algo in trained.ALGOS:
        parsed = ap.parse_args(["--eval-env-kwargs", *eval_env_words(algo)]).eval_env_kwargs
        hp = zoo.read_hyperparams(zoo.hyperparams_file(algo))
        assert parsed == {**hp["env_kwargs"], **hp["deploy_env_kwargs"], **trained.JUDGED_ON}
        assert parsed["guard"] is hp["deploy_env_kwargs"]["guard"] and parsed["plant"] == "nominal"


def test_rl_zoo3_strings_are_read_without_running_them(tmp_path):
    flag = tmp_path / "ran"
    assert trained.policy_kwargs("dict(net_arch=dict(pi=[64], vf=[32]), activation_fn=nn.ELU)") == {
        "net_arch": {"pi": [64], "vf": [32]},
        "activation_fn": __import__("torch").nn.ELU,
    }
    for bad in (
        f"dict(net_arch=__import__('pathlib').Path('{flag}').touch())",
        "dict(activation_fn=nn.Sigmoid)",
        "dict(net_arch=[64] * 2)",
        "[64, 64]",
        "dict(",
    ):
        with pytest.raises(ValueError, match="policy_kwargs"):
            trained.policy_kwargs(bad)
    assert not flag.exists()


def test_rl_zoo3_config_is_read_with_its_one_tag_and_no_other(tmp_path):
    good = tmp_path / "config.yml"
    good.write_text("!!python/object/apply:collections.OrderedDict\n- - - a\n    - 1\n")  # as rl-zoo3 dumps
    assert zoo.read_zoo_config(good) == {"a": 1}
    flag = tmp_path / "ran"
    bad = tmp_path / "bad.yml"
    bad.write_text(f"!!python/object/apply:os.system ['touch {flag}']\n")
    with pytest.raises(ValueError, match="not a readable rl-zoo3 config"):
        zoo.read_zoo_config(bad)
    assert not flag.exists()


def test_a_run_of_rl_zoo3_train_loads_in_eval_py_and_enjoy(zoo_run, tmp_path, capsys):
    assert {p.name for p in zoo_run.iterdir()} >= {"best_model.zip", f"{trained.ENV_ID}.zip", trained.ENV_ID}
    # eval.py takes the folder; its statistics are a pickle, refused in one line without --allow-pickle
    assert evaluate.main(["--policy", str(zoo_run), "--quick", "--out", str(tmp_path / "e")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "vecnormalize.pkl" in err[0] and "--allow-pickle" in err[0]
    # with it, the policy eval.py builds acts on the env core of the run's deployed arguments
    policy = trained.trained_policy(str(zoo_run), allow_pickle=True)
    deployed = zoo.read_hyperparams(zoo.hyperparams_file("ppo"))["deploy_env_kwargs"]
    assert policy.path.name == "best_model.zip" and policy.env_kwargs["guard"] is deployed["guard"]
    assert policy.env_kwargs["weighted_obs"] is True  # from rl-zoo3's config.yml
    assert zoo.deploy_source(zoo_run, "ppo") == ROOT / "agents/hyperparams/ppo.yml"  # the --conf-file it trained with
    from nss_gym.envs.core import EnvConfig, SeatCore

    core = SeatCore(3, EnvConfig(**policy.env_kwargs))
    core.rngs = [np.random.default_rng(i) for i in range(3)]
    core.reset_plants(np.arange(3), {"road_class": "C", "speed_kmh": 90.0, "mass_kg": 75.0})
    policy.bind(core)
    p = policy.act(core.observe())
    assert p.shape == (3,) and np.all((p >= core.pa) & (p <= core.pmax))
    # exported once, it loads with nothing unpickled
    trained.export(zoo_run / "best_model.zip", tmp_path / "shipped", allow_pickle=True)
    _, vn, run = trained.load_agent(tmp_path / "shipped" / "model.zip")
    assert run["algo"] == "ppo" and vn is not None
    assert np.array_equal(vn.obs_rms.mean, policy.vecnorm.obs_rms.mean)
    # rl-zoo3's enjoy runs it on the env of its config
    res = zoo_cli("enjoy", "--algo", "ppo", "-f", str(zoo_run.parents[1]), "--exp-id", "1", "-n", "60",
                  "--no-render", cwd=tmp_path)  # fmt: skip
    assert res.returncode == 0, res.stderr[-2000:]


def test_rl_zoo3_optimize_runs_a_trial(tmp_path):
    res = zoo_cli(
        "train", "--algo", "ppo", "--conf-file", str(ROOT / "agents/hyperparams/ppo.yml"), "-n", "512",
        "--hyperparams", "n_envs:2", "-optimize", "--n-trials", "1", "--n-jobs", "1", "--sampler", "random",
        "--pruner", "none", "--n-evaluations", "1", "--eval-episodes", "1", "--seed", "3", "-f", str(tmp_path),
        "--eval-env-kwargs", *eval_env_words("ppo"), cwd=tmp_path,
    )  # fmt: skip
    assert res.returncode == 0, res.stderr[-2000:]
    assert "Trial 0 finished with value" in res.stderr + res.stdout
    assert list((tmp_path / "ppo").glob("report_*.csv"))
