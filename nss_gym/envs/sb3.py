"""An SB3 ``VecEnv`` over the same batched core, so SB3 trains on N plants with no subprocesses.

SB3 does not take Gymnasium vector envs; this follows SB3's own convention: a sub-env that ends is reset
in the same ``step_wait``, its last observation goes in ``infos[i]["terminal_observation"]`` and a time-limit
end sets ``infos[i]["TimeLimit.truncated"]``.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from gymnasium import spaces
from gymnasium.utils import seeding
from stable_baselines3.common.vec_env import VecEnv

from .core import SeatCore, check_options, info_from_row
from .seat_env import make_config, observation_space, scenario_info


class NSSSeatSB3VecEnv(VecEnv):
    """``num_envs`` NSS seats as an SB3 VecEnv. Sub-env i, seeded by ``seed(s)``, follows the single env seeded s+i.

    ``scenarios`` (a list of ``num_envs`` reset-option dicts) pins sub-env i to ``scenarios[i]`` at every reset,
    its own and the automatic ones: a fixed evaluation set (``train.py``'s held-out roads) for SB3's
    ``evaluate_policy`` and ``EvalCallback``.
    """

    def __init__(self, num_envs: int = 1, scenarios: list[dict] | None = None, **kwargs: Any):
        if not (isinstance(num_envs, int) and 1 <= num_envs <= 65536):
            raise ValueError(f"num_envs must be an integer within [1, 65536], got {num_envs!r}")
        self.config = make_config(kwargs)
        if scenarios is not None:
            if len(scenarios) != num_envs:
                raise ValueError(f"scenarios must hold num_envs = {num_envs} option dicts, got {len(scenarios)}")
            scenarios = [check_options(dict(o), self.config) for o in scenarios]
        self.scenarios = scenarios
        self.core = SeatCore(num_envs, self.config)
        self.render_mode = None
        super().__init__(num_envs, observation_space(self.config), spaces.Box(-1.0, 1.0, shape=(1,), dtype=np.float32))
        self._actions = None

    def reset(self):
        """Reset every plant with the seeds of ``seed()`` and the options of ``set_options()``, once."""
        for i, s in enumerate(self._seeds):
            if s is not None or self.core.rngs[i] is None:
                self.core.rngs[i] = seeding.np_random(s)[0]
        for i in range(self.num_envs):
            self.core.reset_plants([i], self._pinned(i, self._options[i]))
        self._reset_seeds()
        self._reset_options()
        self._scenario_info = [scenario_info(s) for s in self.core.scenario]
        self.reset_infos = [{"scenario": s} for s in self._scenario_info]
        return self.core.observe()

    def step_async(self, actions) -> None:
        self._actions = np.asarray(actions, dtype=np.float64).reshape(self.num_envs, -1)

    def step_wait(self):
        obs, out = self.core._advance(self._actions, None)
        reward = out[:, 0].astype(np.float32)
        done = (out[:, 1] > 0) | (out[:, 2] > 0)
        infos: list[dict] = []
        for row, sc in zip(out.tolist(), self._scenario_info, strict=True):
            _, terminated, truncated, info = info_from_row(row)
            info["scenario"] = sc  # the episode's scenario dict, built at its reset
            if terminated or truncated:
                info["TimeLimit.truncated"] = truncated and not terminated
            infos.append(info)
        idx = np.flatnonzero(done)
        for i in idx:
            infos[i]["terminal_observation"] = obs[i].copy()
            self.core.reset_plants([i], self._pinned(i, None))
            self._scenario_info[i] = scenario_info(self.core.scenario[i])
        if idx.size:
            obs = self.core.observe()
        return obs, reward, done, infos

    def _pinned(self, i: int, options: dict | None) -> dict | None:
        if self.scenarios is None:
            return options or None
        return {**self.scenarios[i], **(options or {})}

    def close(self) -> None:
        pass

    def get_attr(self, attr_name: str, indices=None) -> list:
        return [getattr(self, attr_name)] * len(self._get_indices(indices))

    def set_attr(self, attr_name: str, value, indices=None) -> None:
        setattr(self, attr_name, value)

    def env_method(self, method_name: str, *args, indices=None, **kwargs) -> list:
        return [getattr(self, method_name)(*args, **kwargs) for _ in self._get_indices(indices)]

    def env_is_wrapped(self, wrapper_class, indices=None) -> list:
        return [False] * len(self._get_indices(indices))

    def _get_indices(self, indices):
        if indices is None:
            return range(self.num_envs)
        return [indices] if isinstance(indices, int) else indices
