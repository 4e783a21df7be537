"""An asymmetric critic for PPO: the value network also reads the plant's true state; the actor does not.

A seat's controller sees its sensors (the env's observation). Training needs no such limit for the value
estimate, which exists in training alone: with ``critic_state: true`` in a yml's ``nss-gym`` section, train.py
appends to every observation the training env gives the learner the state of the plant (:func:`critic_state`),
and the policy (:class:`CriticStatePolicy`) reads it in its value network only, the actor's network reading the
env's observation as before (Pinto et al. 2018, "Asymmetric actor critic for image-based robot learning"). The
reward here is the Wk power against the passive twin's on the same road, whose own future the seat's sensors
cannot tell; its state in the critic's input can.

Every model train.py writes of such a run (best_model.zip, final_model.zip, checkpoints) is the actor alone, as a
plain ``MlpPolicy`` model over the env's own observation (:func:`actor_only`), so eval.py, the export and any SB3
user load it as they load any other: the deployed agent never reads the state. The critic is not kept, so such
a run cannot be resumed or fine-tuned from (train.py refuses ``--resume`` and ``--init-from`` with it).
"""

from __future__ import annotations

import warnings

import numpy as np

from nss_gym.params import BAR


def critic_state(core) -> np.ndarray:
    """The critic's extra inputs for each plant of an env core, (N, d) float32: the car and seat state x (16, SI,
    :mod:`nss_gym.sim`'s layout), the valve's pressure minus the passive optimum [bar], the Wk filter's state
    [m/s^2]; and, where the core has a passive twin (``reward_baseline="passive"``), the twin's x and Wk filter
    state. d = 16 + 1 + 2 S (+ 16 + 2 S), S the Wk filter's second-order sections."""
    parts = [core.x, (core.pressure - core.p_opt)[:, None] / BAR, core.filter.state.reshape(-1, core.n).T]
    if core.twin is not None:
        parts += [core.twin.x, core.twin.filter.state.reshape(-1, core.n).T]
    return np.concatenate(parts, axis=1).astype(np.float32)


def with_critic_state(venv):
    """``venv`` (an :class:`nss_gym.envs.NSSSeatSB3VecEnv`) with :func:`critic_state` after each observation.
    A truncated episode's ``terminal_observation`` (which SB3 bootstraps the value from; the env has reset the
    plant by the time the step returns) gets the state of the step before: one control step (20 ms) early."""
    from gymnasium import spaces
    from stable_baselines3.common.vec_env import VecEnvWrapper

    class WithCriticState(VecEnvWrapper):
        def __init__(self, venv):
            self.actor_inputs = int(venv.observation_space.shape[0])
            d = self.actor_inputs + critic_state(venv.core).shape[1]
            super().__init__(venv, observation_space=spaces.Box(-np.inf, np.inf, (d,), np.float32))
            self._before = None

        def reset(self):
            return np.concatenate([self.venv.reset(), critic_state(self.venv.core)], axis=1)

        def step_async(self, actions) -> None:
            self._before = critic_state(self.venv.core)
            self.venv.step_async(actions)

        def step_wait(self):
            obs, rewards, dones, infos = self.venv.step_wait()
            for i, info in enumerate(infos):
                if "terminal_observation" in info:
                    info["terminal_observation"] = np.concatenate([info["terminal_observation"], self._before[i]])
            return np.concatenate([obs, critic_state(self.venv.core)], axis=1), rewards, dones, infos

    return WithCriticState(venv)


def _policy_class():
    import torch.nn as nn
    from stable_baselines3.common.policies import ActorCriticPolicy
    from stable_baselines3.common.torch_layers import MlpExtractor
    from stable_baselines3.common.utils import get_device

    class Extractor(MlpExtractor):
        """MlpExtractor whose actor net reads the first ``actor_inputs`` features (the env's observation)."""

        def __init__(self, feature_dim, net_arch, activation_fn, device, actor_inputs: int):
            super().__init__(feature_dim, net_arch, activation_fn, device)
            layers, last = [], actor_inputs
            for width in net_arch if isinstance(net_arch, list) else net_arch.get("pi", []):
                layers += [nn.Linear(last, width), activation_fn()]
                last = width
            self.policy_net = nn.Sequential(*layers).to(get_device(device))
            self.latent_dim_pi = last
            self.actor_inputs = actor_inputs

        def forward(self, features):
            return self.forward_actor(features), self.forward_critic(features)

        def forward_actor(self, features):
            return self.policy_net(features[:, : self.actor_inputs])

    class CriticStatePolicy(ActorCriticPolicy):
        """SB3's MlpPolicy (ActorCriticPolicy) whose actor reads only the first ``actor_inputs`` observation
        entries (the env's own) and whose value network reads them all (the env's and :func:`critic_state`)."""

        def __init__(self, *args, actor_inputs: int, **kwargs):
            self.actor_inputs = int(actor_inputs)
            super().__init__(*args, **kwargs)
            if not 0 < self.actor_inputs < self.features_dim:
                raise ValueError(f"actor_inputs must be within [1, {self.features_dim - 1}], got {actor_inputs}")

        def _build_mlp_extractor(self) -> None:
            self.mlp_extractor = Extractor(
                self.features_dim, self.net_arch, self.activation_fn, self.device, self.actor_inputs
            )

    return CriticStatePolicy


_CLASS = []


def policy_class():
    """:class:`CriticStatePolicy` (built on first use: importing this module imports no torch)."""
    if not _CLASS:
        _CLASS.append(_policy_class())
    return _CLASS[0]


def actor_only(model, env_kwargs: dict):
    """A plain ``MlpPolicy`` PPO over the env's own observation with ``model``'s actor (its weights copied, the
    value net left as built: deployment never reads it), its step count, and the actor's part of ``model``'s
    VecNormalize statistics, over one env of ``env_kwargs`` (the run's)."""
    from stable_baselines3 import PPO

    from agents import trained
    from nss_gym.envs import NSSSeatSB3VecEnv

    n = model.policy.actor_inputs
    env = NSSSeatSB3VecEnv(1, **env_kwargs)
    state = trained.vecnormalize_state(model.get_vec_normalize_env())
    if state is not None:  # the run's statistics, the observation's first n entries (the env's own)
        rms = state["obs_rms"]
        state["obs_rms"] = {**rms, "mean": rms["mean"][:n], "var": rms["var"][:n]}
        env = trained.vecnormalize_from_state(state, env, "the critic-state run's statistics")
    kw = {k: v for k, v in model.policy_kwargs.items() if k != "actor_inputs"}
    with warnings.catch_warnings():  # the run's batch_size against this one env's n_steps: never trained
        warnings.filterwarnings("ignore", message="You have specified a mini-batch size")
        plain = PPO("MlpPolicy", env, policy_kwargs=kw, device="cpu", gamma=model.gamma, n_steps=model.n_steps,
                    batch_size=model.batch_size, n_epochs=model.n_epochs, gae_lambda=model.gae_lambda,
                    ent_coef=model.ent_coef, max_grad_norm=model.max_grad_norm, learning_rate=model.learning_rate,
                    clip_range=model.clip_range)  # fmt: skip
    src, dst = model.policy.state_dict(), plain.policy.state_dict()
    for k in dst:
        if k.startswith(("mlp_extractor.policy_net.", "action_net.")) or k == "log_std":
            dst[k] = src[k].clone()
    plain.policy.load_state_dict(dst)
    plain.num_timesteps = model.num_timesteps
    return plain


def deployable(model, env_kwargs: dict):
    """What train.py saves of ``model``: the actor alone (:func:`actor_only`) for a critic-state policy, else the
    model itself."""
    return actor_only(model, env_kwargs) if hasattr(model.policy, "actor_inputs") else model
