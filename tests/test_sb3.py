"""SB3 PPO and SAC train on the SB3 VecEnv over the batched core (a few thousand steps, no subprocesses)."""

import numpy as np
import pytest

from nss_gym.envs import NSSSeatSB3VecEnv


@pytest.mark.parametrize("algo", ["PPO", "SAC"])
def test_sb3_trains_a_few_thousand_steps(algo):
    import stable_baselines3 as sb3

    env = NSSSeatSB3VecEnv(num_envs=4, episode_s=6.0)
    env.seed(0)
    kwargs = (
        {"n_steps": 256, "batch_size": 256}
        if algo == "PPO"
        else {"learning_starts": 500, "batch_size": 128, "train_freq": 4, "gradient_steps": 1}
    )
    model = getattr(sb3, algo)("MlpPolicy", env, seed=0, device="cpu", **kwargs)
    model.learn(total_timesteps=2048)
    assert model.num_timesteps >= 2048
    obs = env.reset()
    action, _ = model.predict(obs, deterministic=True)
    assert action.shape == (4, 1) and np.all(np.abs(action) <= 1.0)
