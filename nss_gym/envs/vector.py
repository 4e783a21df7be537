"""NSSSeatVectorEnv: N seats in one array call, Gymnasium's NEXT_STEP autoreset (as CartPoleVectorEnv)."""

from __future__ import annotations

from typing import Any

import numpy as np
from gymnasium import spaces
from gymnasium.utils import seeding
from gymnasium.vector import AutoresetMode, VectorEnv
from gymnasium.vector.utils import batch_space

from .checks import check_batch, check_num_envs, seed_value
from .core import SeatCore
from .seat_env import make_config, observation_space, scenario_info


class NSSSeatVectorEnv(VectorEnv):
    """The batched twin of :class:`~nss_gym.envs.NSSSeatEnv`: same arguments, ``num_envs`` plants.

    Sub-env i seeded through ``reset(seed=s)`` draws from ``np_random(s + i)``, as Gymnasium's
    SyncVectorEnv seeds its copies, so it follows the single env seeded ``s + i`` step for step. A sub-env
    that ended is reset on the following ``step`` (NEXT_STEP autoreset), whose reward is 0 and whose
    terminated/truncated are False for it.
    """

    metadata = {"render_modes": ["rgb_array"], "render_fps": 50, "autoreset_mode": AutoresetMode.NEXT_STEP}

    def __init__(
        self, num_envs: int = 1, render_mode: str | None = None, max_episode_steps: int | None = None, **kwargs: Any
    ):
        num_envs = check_num_envs(num_envs)
        if render_mode not in (None, "rgb_array"):
            raise ValueError(f"render_mode must be None or 'rgb_array', got {render_mode!r}")
        self.config = make_config(kwargs)
        if max_episode_steps is not None and max_episode_steps != self.config.max_episode_steps:
            # make_vec passes the registration's limit: the episode is episode_s long, say so if they differ
            if "episode_s" in kwargs:
                raise ValueError(
                    f"max_episode_steps={max_episode_steps} disagrees with episode_s={self.config.episode_s} s "
                    f"at {self.config.control_hz:g} Hz ({self.config.max_episode_steps} steps)"
                )
            self.config = make_config({**kwargs, "episode_s": max_episode_steps / self.config.control_hz})
        self.max_episode_steps = self.config.max_episode_steps
        self.num_envs = num_envs
        self.render_mode = render_mode
        self.core = SeatCore(num_envs, self.config)
        self.single_action_space = spaces.Box(-1.0, 1.0, shape=(1,), dtype=np.float32)
        self.action_space = batch_space(self.single_action_space, num_envs)
        self.single_observation_space = observation_space(self.config)
        self.observation_space = batch_space(self.single_observation_space, num_envs)
        self.prev_done = np.zeros(num_envs, dtype=bool)
        self._renderer = None
        self._ready = False

    def reset(self, *, seed: int | list[int] | None = None, options: dict[str, Any] | None = None):
        self._ready = False  # a reset that raises leaves the env needing one
        if seed is None:
            seeds = [None] * self.num_envs
        elif isinstance(seed, int | np.integer) and not isinstance(seed, bool | np.bool_):
            seeds = [seed_value("seed", seed) + i for i in range(self.num_envs)]
        elif isinstance(seed, list | tuple) and len(seed) == self.num_envs:
            seeds = [seed_value(f"seed[{i}]", s) for i, s in enumerate(seed)]
        else:
            raise ValueError(f"seed must be None, an integer >= 0 or a list of {self.num_envs} of them, got {seed!r}")
        for i, s in enumerate(seeds):
            if s is not None or self.core.rngs[i] is None:
                self.core.rngs[i] = seeding.np_random(s)[0]
        self.core.reset_plants(np.arange(self.num_envs), options)
        self._scenarios = [scenario_info(s) for s in self.core.scenario]  # built at each reset, not each step
        self.prev_done[:] = False
        self._ready = True
        return self.core.observe(), self._infos()

    def step(self, actions):
        if not self._ready:
            raise RuntimeError("call reset() before step() (and again after a failed reset or close())")
        actions = check_batch(actions, self.num_envs)
        done_before = self.prev_done.copy()
        idx = np.flatnonzero(done_before)
        if idx.size:
            self.core.reset_plants(idx)  # NEXT_STEP: the ended sub-envs start over instead of stepping
            for i in idx:
                self._scenarios[i] = scenario_info(self.core.scenario[i])
        # the sub-envs left out report reward 0 and no flags (SeatCore.step's idle rows)
        obs, reward, terminated, truncated, info = self.core.step(actions, active=~done_before)
        self.prev_done = terminated | truncated
        info = {**info, **self._infos()}
        return obs, reward.astype(np.float64), terminated, truncated, info

    def _infos(self) -> dict:
        # each sub-env's scenario dict is built at its reset and shared by the infos of its episode's steps
        return {"scenario": list(self._scenarios), "aw_m_s2": self.core.aw.copy()}

    def render(self):
        """One RGB frame per sub-env (a tuple of ``num_envs`` arrays, as Gymnasium's SyncVectorEnv returns),
        or None without ``render_mode="rgb_array"``. Each frame is drawn apart: a large batch draws slowly."""
        if self.render_mode != "rgb_array":
            return None
        if self._renderer is None:
            from .render import SeatRenderer

            self._renderer = SeatRenderer(self.config)
        return tuple(self._renderer.draw(self.core, i) for i in range(self.num_envs))

    def close_extras(self, **kwargs):
        self._ready = False
        if self._renderer is not None:
            self._renderer.close()
            self._renderer = None
