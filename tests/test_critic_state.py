"""The asymmetric critic (agents.critic_state, a yml's ``critic_state: true``): what the critic reads, that the
actor reads the env's observation alone, and that what train.py saves is that actor over the env's own spaces."""

import numpy as np
import pytest
import yaml

from agents import trained
from agents import training as train
from agents.critic_state import actor_only, critic_state, policy_class, with_critic_state
from nss_gym.envs import NSSSeatSB3VecEnv

KW = {"action_mode": "residual", "weighted_obs": True, "episode_s": 6.0, "reward_baseline": "passive"}


def stepped_env(n=3, steps=40, **kw):
    venv = NSSSeatSB3VecEnv(n, **{**KW, **kw})
    venv.seed(3)
    venv.reset()
    rng = np.random.default_rng(0)
    for _ in range(steps):
        venv.step(rng.uniform(-1, 1, (n, 1)).astype(np.float32))
    return venv


def test_the_critic_reads_the_plants_state_and_the_passive_twins():
    venv = stepped_env()
    core = venv.core
    s = critic_state(core)
    n_filter = core.filter.state.size // core.n
    assert s.shape == (3, 2 * (16 + n_filter) + 1)
    np.testing.assert_array_equal(s[:, :16], core.x.astype(np.float32))
    np.testing.assert_allclose(s[:, 16], (core.pressure - core.p_opt) / 1e5, rtol=1e-6)  # bar against the optimum
    assert np.ptp(s[:, 16]) > 0  # the valve moved: a pressure, not a constant
    np.testing.assert_array_equal(s[:, 17 + n_filter : 33 + n_filter], core.twin.x.astype(np.float32))
    assert not np.allclose(core.x, core.twin.x)  # the agent's plant and its passive twin are two plants
    alone = critic_state(stepped_env(reward_baseline="none").core)
    assert alone.shape == (3, 17 + n_filter)  # no twin, no twin state


def test_the_observation_gains_the_state_after_the_envs_own_and_a_terminal_one_too():
    venv = with_critic_state(NSSSeatSB3VecEnv(2, **KW))
    venv.seed(1)
    obs = venv.reset()
    d = venv.actor_inputs
    assert d == NSSSeatSB3VecEnv(1, **KW).observation_space.shape[0]
    assert obs.shape == (2, venv.observation_space.shape[0]) and venv.observation_space.shape[0] > d
    np.testing.assert_array_equal(obs[:, :d], venv.venv.core.observe())
    np.testing.assert_array_equal(obs[:, d:], critic_state(venv.venv.core))
    for _ in range(venv.venv.core.cfg.max_episode_steps):
        before = critic_state(venv.venv.core)
        obs, _, done, infos = venv.step(np.zeros((2, 1), np.float32))
        if done.any():
            break
    assert done.all()
    for i in range(2):
        term = infos[i]["terminal_observation"]
        assert term.shape == obs[i].shape
        np.testing.assert_array_equal(term[d:], before[i])  # the state one control step before the reset


@pytest.fixture(scope="module")
def model():
    from stable_baselines3 import PPO
    from stable_baselines3.common.vec_env import VecNormalize

    venv = VecNormalize(with_critic_state(stepped_env(n=4, steps=0)), gamma=0.99)
    d = venv.unwrapped.observation_space.shape[0]
    pk = {"net_arch": [16, 16], "actor_inputs": d}
    m = PPO(policy_class(), venv, n_steps=64, batch_size=64, n_epochs=1, policy_kwargs=pk, seed=0, device="cpu")
    m.learn(256)
    return m, d


def test_the_actor_reads_the_envs_observation_alone_and_the_critic_all(model):
    import torch

    m, d = model
    rng = np.random.default_rng(1)
    obs = rng.normal(size=(16, m.observation_space.shape[0])).astype(np.float32)
    other = obs.copy()
    other[:, d:] = rng.normal(size=(16, obs.shape[1] - d))
    np.testing.assert_array_equal(m.predict(obs, deterministic=True)[0], m.predict(other, deterministic=True)[0])
    with torch.no_grad():
        v1 = m.policy.predict_values(torch.as_tensor(obs))
        v2 = m.policy.predict_values(torch.as_tensor(other))
    assert not torch.allclose(v1, v2)  # the value net reads the state
    with pytest.raises(ValueError, match="actor_inputs"):
        policy_class()(m.observation_space, m.action_space, lambda _: 1e-3, actor_inputs=m.observation_space.shape[0])


def test_what_is_saved_is_the_actor_over_the_envs_own_observation(model):
    m, d = model
    plain = actor_only(m, KW)
    assert plain.observation_space.shape == (d,) and type(plain.policy).__name__ == "ActorCriticPolicy"
    full, mine = m.get_vec_normalize_env(), plain.get_vec_normalize_env()
    np.testing.assert_array_equal(mine.obs_rms.mean, full.obs_rms.mean[:d])
    np.testing.assert_array_equal(mine.obs_rms.var, full.obs_rms.var[:d])
    assert plain.num_timesteps == m.num_timesteps
    obs = np.random.default_rng(2).normal(size=(32, m.observation_space.shape[0])).astype(np.float32)
    a_plain, a_full = plain.predict(obs[:, :d], deterministic=True)[0], m.predict(obs, deterministic=True)[0]
    np.testing.assert_array_equal(a_plain, a_full)


def test_train_py_trains_it_and_saves_models_any_loader_reads(tmp_path, capsys):
    out = tmp_path / "cs"
    args = train.parse_args(
        ["--algo", "ppo", "--timesteps", "1024", "--out", str(out), "--n-envs", "4", "--eval-freq", "512",
         "--checkpoint-freq", "512", "--eval-episode-s", "6", "--no-progress", "--hyperparams", "n_steps:128",
         "batch_size:128", "critic_state:true", "env_kwargs:{action_mode: residual, weighted_obs: true, "
         "episode_s: 6.0, reward_baseline: passive}"]
    )  # fmt: skip
    train.train(args)
    run = yaml.safe_load((out / "run.yml").read_text())
    assert run["hyperparams"]["critic_state"] is True
    for f in [out / "best_model.zip", out / "final_model.zip", *sorted((out / "checkpoints").glob("*.zip"))]:
        model, vn, _ = trained.load_agent(f)  # the env's own spaces: the loader checks them
        assert model.observation_space.shape == (7,) and len(vn.obs_rms.mean) == 7
        assert trained.model_meta(f)["num_timesteps"] > 0
    assert train.main(["--resume", str(out / "final_model.zip"), "--timesteps", "2048"]) == 2
    assert "--resume with critic_state" in capsys.readouterr().err


@pytest.mark.parametrize(
    ("extra", "message"),
    [
        (["--algo", "sac", "--hyperparams", "critic_state:true", "learning_starts:10"], "critic_state is for PPO"),
        (["--algo", "ppo", "--hyperparams", "critic_state:yes please"], "critic_state must be true or false"),
        (["--algo", "ppo", "--hyperparams", "critic_state:true", "policy:CnnPolicy"], "needs policy MlpPolicy"),
    ],
)
def test_bad_critic_settings_are_refused_before_anything_is_made(extra, message, tmp_path, capsys):
    out = tmp_path / "never"
    assert train.main([*extra, "--timesteps", "100", "--out", str(out)]) == 2
    assert message in capsys.readouterr().err
    assert not out.exists()
