"""The readable numpy reference of the env core's control step (:func:`nss_gym.sim.step` per plant sample, the
valve and the Wk filter beside it, then the observation and reward). Its compiled twin is
:func:`nss_gym.kernel.env_step_serial`; ``tests/test_kernel.py`` holds the two equal at every step."""

from __future__ import annotations

import numpy as np

from .. import kernel
from ..params import BAR
from ..sim import seat_travel, step
from .config import FAILURE_REWARD


class ReferenceStep:
    """The numpy step of :class:`nss_gym.envs.core.SeatCore` (a mixin: its state is the core's)."""

    def _advance_numpy(self, a, act, noise, twin):
        """The readable reference: command, :func:`nss_gym.sim.step` per plant sample with the valve and Wk
        filter beside it, then the observation and reward (the layout of ``kernel.OUT_FIELDS``)."""
        cfg = self.cfg
        n_sub = cfg.samples_per_step
        frozen = np.flatnonzero(~act)
        saved = self._save(frozen) if frozen.size else None
        cmd, guard_active = self._command(np.clip(a, -1.0, 1.0))
        sq, peak, contact = self._step_numpy(cmd)
        comfort_cost = (sq - twin[0] if self.twin is not None else sq) / n_sub / self.a_ref**2
        stop_cost = cfg.end_stop_penalty * contact / n_sub
        zs = seat_travel(self.x, self.plant.car)[0]
        if cfg.travel_penalty > 0:  # a soft wall before the end stops: travel beyond the soft limit
            lim = cfg.plant.isolator.end_stop.travel_limit_m
            soft = 1e-3 * cfg.travel_soft_limit_mm
            excess = np.maximum(np.abs(zs) - soft, 0.0) / (lim - soft)
            stop_cost = stop_cost + cfg.travel_penalty * excess**2
        if cfg.penalty_baseline == "passive":  # the twin's end-stop and travel penalties (its peak penalty is 0)
            stop_cost = stop_cost - twin[2]
        episode_peak = np.maximum(self.episode_peak, peak)
        if cfg.peak_penalty > 0:  # the episode's peak seat acceleration above the passive seat's (a bump, say)
            excess = np.maximum(episode_peak - twin[1], 0.0)
            stop_cost = stop_cost + cfg.peak_penalty * (excess - self.peak_excess) / self.a_ref
            self.peak_excess[act] = excess[act]
        self.episode_peak[act] = episode_peak[act]
        reward = -(comfort_cost + stop_cost)
        self.steps[act] += 1
        self._trace[act, self._trace_pos] = self.aw[act]
        if saved is not None:
            self._restore(frozen, saved)
        obs = self._observation(*self._readings(), noise)
        lo, hi = self._obs_lo, self._obs_hi
        terminated = ~(np.all(np.isfinite(self.x), axis=1) & np.all((obs >= lo) & (obs <= hi), axis=1))
        if terminated.any():  # a physical failure: report it with a finite, in-bounds observation
            obs = np.clip(np.nan_to_num(obs, nan=0.0), lo, hi)
            reward = np.where(terminated, FAILURE_REWARD, reward)
        obs[~act] = self._sensors[~act]
        self._sensors[act] = obs[act]
        out = np.column_stack(
            [
                reward, terminated, self.steps >= cfg.max_episode_steps, np.sqrt(sq / n_sub), peak, comfort_cost,
                sq, stop_cost, contact > 0, zs, self.pressure / BAR, cmd / BAR, guard_active, self.aw,
            ]
        ).astype(float)  # fmt: skip
        if frozen.size:  # not stepped: zeros but for the state as it stands (kernel.OUT_FIELDS)
            out[frozen] = 0.0
            out[frozen, kernel.OUT_ZS] = seat_travel(self.x[frozen], self.plant.car)[0]
            out[frozen, kernel.OUT_PRESSURE] = out[frozen, kernel.OUT_COMMAND] = self.pressure[frozen] / BAR
            out[frozen, kernel.OUT_AW] = self.aw[frozen]
        return obs, out

    def _step_numpy(self, cmd):
        """:func:`nss_gym.sim.step` per plant sample, the valve and Wk filter beside it."""
        k = self.steps * self.cfg.samples_per_step - self.road_base.astype(np.int64)  # in the road windows
        sq = np.zeros(self.n)
        peak = np.zeros(self.n)
        contact = np.zeros(self.n)
        lim = self.cfg.plant.isolator.end_stop.travel_limit_m
        for j in range(self.cfg.samples_per_step):
            self.pressure += self.valve_alpha * (cmd - self.pressure)
            z_k, z_k1 = self.roads[self._rows, k + j], self.roads[self._rows, k + j + 1]
            self.x[:], xdot = step(self.x, z_k, z_k1, self.pressure, self.plant)  # in place: the kernel's arrays
            self.aw[:] = self.filter.step(xdot[:, 15])
            sq += self.aw * self.aw
            peak = np.maximum(peak, np.abs(xdot[:, 15]))
            if self.record:
                self.samples["seat_acc_m_s2"][:, j] = xdot[:, 15]
                self.samples["aw_m_s2"][:, j] = self.aw
            contact += np.abs(seat_travel(self.x, self.plant.car)[0]) > lim
        return sq, peak, contact
