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

from .checks import check_batch, check_num_envs, seed_value
from .config import check_options
from .core import SeatCore, info_from_row
from .seat_env import make_config, observation_space, scenario_info


class NSSSeatSB3VecEnv(VecEnv):
    """``num_envs`` NSS seats as an SB3 VecEnv. Sub-env i, seeded by ``seed(s)``, follows the single env seeded s+i.

    ``scenarios`` (a list of ``num_envs`` reset-option dicts) pins sub-env i to ``scenarios[i]`` at every reset,
    its own and the automatic ones: a fixed evaluation set (``train.py``'s held-out roads) for SB3's
    ``evaluate_policy`` and ``EvalCallback``.
    """

    def __init__(self, num_envs: int = 1, scenarios: list[dict] | None = None, **kwargs: Any):
        num_envs = check_num_envs(num_envs)
        self.config = make_config(kwargs)
        if scenarios is not None:
            if not isinstance(scenarios, list | tuple) or not all(isinstance(o, dict) for o in scenarios):
                raise ValueError("scenarios must be a list of num_envs reset-option dicts")
            if len(scenarios) != num_envs:
                raise ValueError(f"scenarios must hold num_envs = {num_envs} option dicts, got {len(scenarios)}")
            scenarios = [check_options(dict(o), self.config) for o in scenarios]
        self.scenarios = scenarios
        self.core = SeatCore(num_envs, self.config)
        self.render_mode = None
        super().__init__(num_envs, observation_space(self.config), spaces.Box(-1.0, 1.0, shape=(1,), dtype=np.float32))
        self._actions = None
        self._ready = False
        self.closed = False

    def reset(self):
        """Reset every plant with the seeds of ``seed()`` and the options of ``set_options()``, once."""
        self._ready = False  # a reset that raises leaves the env needing one
        seeds = [seed_value(f"seed of sub-env {i}", s) for i, s in enumerate(self._seeds)]
        for i, s in enumerate(seeds):
            if s is not None or self.core.rngs[i] is None:
                self.core.rngs[i] = seeding.np_random(s)[0]
        self._reset_rows(range(self.num_envs), self._options)
        self._reset_seeds()
        self._reset_options()
        self._scenario_info = [scenario_info(s) for s in self.core.scenario]
        self.reset_infos = [{"scenario": s} for s in self._scenario_info]
        self._ready = True
        return self.core.observe()

    def step_async(self, actions) -> None:
        if not self._ready:
            raise RuntimeError("call reset() before step() (and again after a failed reset or close())")
        self._actions = check_batch(actions, self.num_envs)

    def step_wait(self):
        if self._actions is None:
            raise RuntimeError("step_wait() needs step_async(actions) first")
        actions, self._actions = self._actions, None
        obs, out = self.core._advance(actions, None)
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
        self._reset_rows(idx, [None] * idx.size)
        for i in idx:
            self._scenario_info[i] = scenario_info(self.core.scenario[i])
        if idx.size:
            obs = self.core.observe()
        return obs, reward, done, infos

    def _reset_rows(self, rows, options: list) -> None:
        """Reset sub-envs ``rows``, each with its options (pinned by ``scenarios``): those with none in one call
        (each draws from its own generator, so the same plants as one by one), the others one at a time."""
        opts = [self._pinned(int(i), o) for i, o in zip(rows, options, strict=True)]
        plain = [int(i) for i, o in zip(rows, opts, strict=True) if not o]
        if plain:
            self.core.reset_plants(np.array(plain))
        for i, o in zip(rows, opts, strict=True):
            if o:
                self.core.reset_plants([int(i)], o)

    def _pinned(self, i: int, options: dict | None) -> dict | None:
        if self.scenarios is None:
            return options or None
        return {**self.scenarios[i], **(options or {})}

    def close(self) -> None:
        self._ready = False
        self.closed = True

    # The sub-envs are rows of one batched core: an attribute or a method is the whole env's. So get_attr and
    # env_method answer once per index asked for, and set_attr / env_method (which change the env) take only
    # all of them; a subset would silently change every sub-env, and is refused.

    def get_attr(self, attr_name: str, indices=None) -> list:
        return [getattr(self, attr_name)] * len(self._get_indices(indices))

    def set_attr(self, attr_name: str, value, indices=None) -> None:
        self._all_indices(indices, "set_attr")
        setattr(self, attr_name, value)

    def env_method(self, method_name: str, *args, indices=None, **kwargs) -> list:
        idx = self._all_indices(indices, "env_method")
        return [getattr(self, method_name)(*args, **kwargs)] * len(idx)

    def env_is_wrapped(self, wrapper_class, indices=None) -> list:
        return [False] * len(self._get_indices(indices))

    def _get_indices(self, indices) -> list[int]:
        """``indices`` (None, an integer or a sequence of them) as a list of sub-env indices; ValueError if bad."""
        if indices is None:
            return list(range(self.num_envs))
        items = [indices] if isinstance(indices, int | np.integer) else indices
        try:
            out = [int(i) for i in items if isinstance(i, int | np.integer) and not isinstance(i, bool)]
            ok = len(out) == len(items) and all(0 <= i < self.num_envs for i in out)
        except TypeError:
            ok = False
        if not ok:
            raise ValueError(f"indices must be sub-env indices within [0, {self.num_envs - 1}], got {indices!r}")
        return out

    def _all_indices(self, indices, what: str) -> list[int]:
        idx = self._get_indices(indices)
        if sorted(set(idx)) != list(range(self.num_envs)):
            raise ValueError(
                f"{what} with indices={indices!r}: the {self.num_envs} sub-envs share one batched core, so it can "
                "only act on all of them (indices=None)"
            )
        return idx
