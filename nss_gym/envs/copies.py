"""Copies of a plant's state within and between cores: what a model-predictive planner branches its plans from."""

from __future__ import annotations

import copy

import numpy as np


class StateCopies:
    """The state-copy half of :class:`nss_gym.envs.core.SeatCore` (a mixin: its state is the core's)."""

    def clone_from(
        self,
        src: StateCopies,  # a SeatCore
        src_row: int,
        rows,
        *,
        steps_ahead: int | None = None,
        generators: bool = True,
    ) -> None:
        """Put plant ``src_row`` of core ``src``, as it stands, into this core's plants ``rows``: its plant state,
        valve (pressure and lag), Wk filter, passenger, seat parameters, last observation, generator and the road
        ahead of it. From there ``step`` advances each of ``rows`` bit for bit as ``src`` would advance
        ``src_row`` under the same actions (``tests/test_env.py``).

        The road: row r's road from its sample 0 is ``src``'s from its current sample on, and its step counter
        restarts at 0, so this core's episode is the stretch ahead (the horizon of a planner). Past the end of
        ``src``'s road its last sample is held. ``steps_ahead`` (control steps) copies only the road those steps
        need, for a planner that steps the rows no further (the rest of their road is left as it was); the
        default copies as much as this core's episode holds. The two cores must share the plant parameters, the
        control rate and the observation; a passive twin is cloned with its plant. ``generators=False`` leaves
        the rows' generators as they were (copying them costs a third of a clone; a core without sensor noise or
        resets does not draw from them).
        """
        rows = self._check_rows(rows)
        self._check_src(src)
        if not (isinstance(src_row, int | np.integer) and 0 <= src_row < src.n):
            raise ValueError(f"src_row must be an integer within [0, {src.n - 1}], got {src_row!r}")
        n_road = self._clone_check(src, steps_ahead)
        self._clone_rows(src, np.full(rows.size, int(src_row)), rows, n_road, generators, True)

    def clone_each(self, src: StateCopies, k: int, *, steps_ahead: int | None = None, generators: bool = True) -> None:
        """:meth:`clone_from` of every plant i of ``src`` into this core's rows i k .. (i + 1) k - 1 (a planner's
        layout: k rows a plant), in one pass over the arrays: the same rows, to the bit, as ``src.n`` calls of
        clone_from (``tests/test_mpc.py``). This core must have ``src.n * k`` plants."""
        self._check_src(src)
        if not (isinstance(k, int | np.integer) and k >= 1 and src.n * k == self.n):
            raise ValueError(f"k must be the rows a plant, {self.n} / {src.n} plants of src, got {k!r}")
        n_road = self._clone_check(src, steps_ahead)
        self._clone_rows(src, np.repeat(np.arange(src.n), int(k)), np.arange(self.n), n_road, generators, True)

    @staticmethod
    def _check_src(src) -> None:
        if not isinstance(src, StateCopies):  # a SeatCore (the class this is a part of)
            raise ValueError(f"src must be a SeatCore, got {type(src).__name__}")

    def _clone_check(self, src: StateCopies, steps_ahead: int | None) -> int:
        """ValueError unless ``src``'s plants can be cloned into this core; the road samples a clone copies."""
        a, b = self.cfg, src.cfg
        same_obs = a.obs_dim == b.obs_dim and a.preview_dim == b.preview_dim
        if a.plant != b.plant or a.samples_per_step != b.samples_per_step or not same_obs:
            raise ValueError("clone_from needs cores with the same plant parameters, control rate and observation")
        if self.twin is not None and src.twin is None:
            raise ValueError("this core has a passive twin and src has none to clone it from")
        n_road = self.n_samples
        if steps_ahead is not None:
            if not (isinstance(steps_ahead, int | np.integer) and 1 <= steps_ahead <= self.cfg.max_episode_steps):
                raise ValueError(
                    f"steps_ahead must be an integer within [1, {self.cfg.max_episode_steps}], got {steps_ahead!r}"
                )
            n_road = int(steps_ahead) * self.cfg.samples_per_step + 1
        if n_road > self.road_len:
            raise ValueError(f"clone_from needs a core holding its whole road (road_window=None): {n_road} samples")
        return n_road

    def _clone_rows(self, src, srcs: np.ndarray, rows: np.ndarray, n_road: int, generators: bool, road: bool) -> None:
        """Plant srcs[j] of ``src`` into row rows[j], for every j (checked by the caller)."""
        self._copy_plants(src, srcs, rows)
        if road:  # (a twin's road is its core's, copied there)
            for i in np.unique(srcs):
                mine = rows[srcs == i]
                k0 = int(src.steps[i]) * src.cfg.samples_per_step
                ahead = src.road_ahead(int(i), k0, n_road)
                self.roads[mine, : ahead.shape[0]] = ahead
                self.roads[mine, ahead.shape[0] : n_road] = ahead[-1]
        self.road_base[rows] = 0.0
        self._calm = 0
        self._refill_at[rows] = np.iinfo(np.int64).max
        self.steps[rows] = 0
        self._trace[rows] = 0.0
        for r, i in zip(rows.tolist(), srcs.tolist(), strict=True):
            self.streams[r] = None
            self.scenario[r] = dict(src.scenario[i])
            if generators:
                self.rngs[r] = None if src.rngs[i] is None else copy.deepcopy(src.rngs[i])
                self._sensor_noise.copy_row(src._sensor_noise, i, r)  # and the noise it has still to give
                self._look_ahead_noise.copy_row(src._look_ahead_noise, i, r)
        if self.twin is not None:
            self.twin._clone_rows(src.twin, srcs, rows, n_road, generators, False)

    def copy_state(self, src_rows, dst_rows) -> None:
        """Put the state of this core's plants ``src_rows`` (plant, valve pressure and lag, Wk filter, passenger,
        seat parameters, episode peak, step counter, last observation) into its plants ``dst_rows``, pairwise.
        Each destination keeps its own road: where it holds its source's (the rows of a planner cloned from one
        plant), it then steps bit for bit as its source would (``tests/test_mpc.py``). A planner uses it to
        branch rows off a trajectory part way along instead of stepping them all from the start."""
        src, dst = self._check_rows(src_rows), self._check_rows(dst_rows)
        if src.shape != dst.shape:
            raise ValueError(f"src_rows and dst_rows must pair up, got {src.size} and {dst.size} rows")
        if self.twin is not None:
            raise ValueError("copy_state does not copy a passive twin's rows: use clone_from")
        self._copy_plants(self, src, dst)
        self.steps[dst] = self.steps[src]
        self._calm = 0

    def _copy_plants(self, src: StateCopies, srcs: np.ndarray, rows: np.ndarray) -> None:
        """Plant srcs[j] of ``src`` (this core or another) into row rows[j]: plant state, valve, Wk filter, passenger,
        seat parameters, episode peak, last observation (what clone_from and copy_state both copy)."""
        self._plant_values[:, rows] = src._plant_values[:, srcs]
        self._p_opt_stale[rows] = src._p_opt_stale[srcs]
        self.x[rows] = src.x[srcs]
        self.filter.state[:, :, rows] = src.filter.state[:, :, srcs]
        self._sensors[rows] = src._sensors[srcs]
        self._past[rows] = src._past[srcs]
        self._ahead_now[rows] = src._ahead_now[srcs]

    def _check_rows(self, rows) -> np.ndarray:
        """``rows`` as an integer index array of this core's plants; ValueError if it is not one."""
        r = np.atleast_1d(np.asarray(rows))
        if r.dtype == bool or not np.issubdtype(r.dtype, np.integer) or r.ndim != 1 or r.size == 0:
            raise ValueError(f"rows must be a non-empty list of plant indices, got {rows!r}")
        if r.min() < 0 or r.max() >= self.n:
            raise ValueError(f"rows must lie within [0, {self.n - 1}], got {rows!r}")
        return r.astype(np.int64)

    def _save(self, rows) -> tuple:
        return (
            self.x[rows].copy(),
            self.pressure[rows].copy(),
            self.filter.state[:, :, rows].copy(),
            self.aw[rows].copy(),
        )

    def _restore(self, rows, saved: tuple) -> None:
        self.x[rows], self.pressure[rows], self.filter.state[:, :, rows], self.aw[rows] = saved
