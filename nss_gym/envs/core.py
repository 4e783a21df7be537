"""The environment's batched core: N seats on N cars, stepped at the control rate.

Physics is :mod:`nss_gym.sim` (one model definition); this module adds what an
episode needs around it: scenario draws, the episode's road, the PLA valve,
the streaming Wk filter, observations and rewards. The single env, the
Gymnasium vector env and the SB3 VecEnv are thin shells over :class:`SeatCore`,
so the three cannot drift apart.

Each plant draws from its own ``numpy.random.Generator``, so plant i of a
vector env seeded ``s`` follows exactly the single env seeded ``s + i``.
"""

from __future__ import annotations

import math

import numpy as np

from .. import comfort, kernel, members, road
from ..isolator import levelling_pressure_pa, optimum_pressure_pa, optimum_pressures_pa
from ..params import BAR, seat_values
from ..sim import Batch, Plant, derivatives, seat_travel, sensor_observation, static_state
from ..vehicle import build_car
from .checks import flag
from .config import (  # the env's arguments and constants, also read from here
    ACTION_MODES,
    AW_BOUND,
    CACHE_BLOCKS_UP_TO,
    CLASS_SPEEDS_KMH,
    FAILURE_REWARD,
    MAX_PENALTY,
    MAX_SPEED_KMH,
    MAX_VALVE_TIME_CONSTANT_S,
    NOISE_STD,
    OBS_HIGH,
    OBS_LOW,
    OPTION_KEYS,
    PLANT_SETS,
    REFERENCE_RANGE_M_S2,
    REWARD_BASELINES,
    ROAD_BUDGET_BYTES,
    ROAD_REFERENCE_M_S2,
    ROAD_WINDOW,
    WEIGHTED_FIELD,
    EnvConfig,
    check_options,
    valve_alpha,
)
from .copies import StateCopies
from .look_ahead import LookAhead
from .noise import NoiseBlocks
from .reference import ReferenceStep
from .scenarios import Scenarios

__all__ = [
    "ACTION_MODES", "AW_BOUND", "CACHE_BLOCKS_UP_TO", "CLASS_SPEEDS_KMH", "FAILURE_REWARD", "INFO_KEYS", "MAX_PENALTY",
    "MAX_SPEED_KMH", "MAX_VALVE_TIME_CONSTANT_S", "NOISE_STD", "OBS_HIGH", "OBS_LOW", "OPTION_KEYS", "PLANT_SETS",
    "REFERENCE_RANGE_M_S2", "REWARD_BASELINES", "ROAD_BUDGET_BYTES", "ROAD_REFERENCE_M_S2", "ROAD_WINDOW",
    "WEIGHTED_FIELD", "EnvConfig", "SeatCore", "info_from_row",
]  # fmt: skip


class SeatCore(Scenarios, StateCopies, ReferenceStep, LookAhead):
    """N NSS seats, each with its own scenario, road, valve and Wk filter.

    Two backends step it, held equal by ``tests/test_kernel.py``: the readable numpy reference
    (:meth:`_advance_numpy` of :mod:`.reference`, on :func:`nss_gym.sim.step`) and its compiled twin
    (:func:`nss_gym.kernel.env_step_serial`), which does the command, the plant, the observation and the reward
    in one call.
    """

    def __init__(
        self, n: int, cfg: EnvConfig, *, eager_optimum: bool = False, road_window: int | str | None = "auto",
        threaded: bool | None = None, _roads=None,
    ):  # fmt: skip
        """``threaded``: step the plants with the multi-threaded kernel (None: from ``kernel.PARALLEL_FROM``
        plants on; a planner that steps a few dozen plants for many steps gains from it)."""
        if threaded is not None:
            flag("threaded", threaded)
        self.n, self.cfg = int(n), cfg
        self._max_steps = cfg.max_episode_steps
        self._init_roads(road_window, _roads)
        p = cfg.plant
        iso = p.isolator
        self.pa = iso.ambient_pressure_pa
        self.pmax = cfg.max_pressure_bar * BAR
        self.residual_range_pa = cfg.residual_range_bar * BAR
        #: per plant (rows of kernel.PLANT_ROWS): mass, ps0, _p_opt, a_ref, pressure and aw are views of its rows
        self._plant_values = np.zeros((len(kernel.PLANT_ROWS), self.n))
        self._plant_values[kernel.PLANT_ROWS.index("nss")] = 1.0  # every seat of the env is an NSS seat
        self._plant_values[kernel.SEAT_ROWS] = np.array(seat_values(iso))[:, None]  # the nominal seat's
        self._plant_values[kernel.P_ALPHA] = valve_alpha(cfg.valve_time_constant_s, p.dt_s)  # the nominal valve's
        self._recorded = np.zeros((2, self.n, cfg.samples_per_step))  # ``samples``: views of it
        self._car = build_car(p.car, p.mount)
        self._link_views()
        self.mass[:] = 75.0  # [kg]
        self.ps0[:] = levelling_pressure_pa(75.0, iso)  # the levelled air-spring pressure [Pa abs]
        #: the passive optimum per plant [Pa abs]: solved at reset where the step needs it (residual actions, the
        #: passive twin), else on first use of :attr:`p_opt` (a Newton solve per new mass, Eqs 14-15)
        self._p_opt[:] = optimum_pressure_pa(75.0, iso)
        self._p_opt_stale = np.zeros(self.n, dtype=bool)
        self._eager_optimum = eager_optimum or cfg.action_mode == "residual"
        self.a_ref[:] = cfg.reward_reference_m_s2  # the reward's a_ref per plant [m/s^2]
        self.x = np.zeros((self.n, 16))
        self.pressure[:] = self.pa  # [Pa abs]
        self.filter = comfort.StreamingFilter(self.n, p.fs_hz)
        self.steps = np.zeros(self.n, dtype=np.int64)
        self.scenario = [dict() for _ in range(self.n)]
        self.rngs: list[np.random.Generator | None] = [None] * self.n
        self._rows = np.arange(self.n)
        self._all = np.ones(self.n, dtype=bool)
        self._sensors = np.zeros((self.n, cfg.sensor_dim), dtype=np.float32)  # the sensors' last readings
        self._no_noise = np.zeros((self.n, cfg.sensor_dim))
        #: ``sensor_noise``: each plant's episode has a noise generator of its own (seeded from the plant's at its
        #: reset), drawn NOISE_CHUNK steps at a time
        std = np.array(NOISE_STD + ((0.02,) if cfg.weighted_obs else ()))
        self._sensor_noise = NoiseBlocks(self.n, cfg.sensor_dim, std, cfg.sensor_noise)
        #: ``history_steps`` K: each plant's K readings before its last and its last K actions, newest first
        self._past = np.zeros((self.n, cfg.obs_dim - cfg.sensor_dim - cfg.preview_dim), dtype=np.float32)
        self._no_twin = np.zeros((3, self.n))
        self._init_look_ahead()
        #: ``reward_baseline="passive"``: the same plants on the same roads at the fixed optimum pressure
        self.twin = self._passive_twin() if cfg.reward_baseline == "passive" else None
        self.use_kernel = cfg.backend == "numba" or (cfg.backend == "auto" and kernel.jit_enabled())
        self._packed = kernel.pack(self.plant)
        self._obs_lo, self._obs_hi = cfg.sensor_bounds()  # fixed for the env's life: not rebuilt every step
        self._trace = np.zeros((self.n, 250))  # ring buffer: the last 250 steps of a_w, for rendering
        self._trace_pos = 0
        #: When True, ``step`` keeps the step's per-sample seat acceleration and a_w in ``samples``.
        self.record = False
        self._out_shape = (self.n, len(kernel.OUT_FIELDS))
        self._obs_shape = (self.n, cfg.sensor_dim)
        if self.use_kernel:
            self._kernel_call = self._kernel_arguments(threaded)

    def _passive_twin(self) -> SeatCore:
        """The passive twin: this core's plants at the fixed optimum pressure, on the same road windows (the same
        array: this core moves them for both)."""
        from dataclasses import replace

        cfg = replace(
            self.cfg, reward_baseline="none", penalty_baseline="none", peak_penalty=0.0, sensor_noise=False,
            guard=False, history_steps=0, preview_s=0.0, preview_noise_m=0.0,
        )  # fmt: skip
        window = None if self.road_len == self.n_samples else self.road_len  # the shared windows' length
        return SeatCore(self.n, cfg, eager_optimum=True, road_window=window, _roads=self.roads)

    def _kernel_arguments(self, threaded: bool | None) -> tuple:
        """The compiled step and its arguments that stay the same arrays for the core's life (updated in place)."""
        cfg = self.cfg
        lim = cfg.plant.isolator.end_stop.travel_limit_m
        cfg_values = {
            "residual": cfg.action_mode == "residual", "pa": self.pa, "pmax": self.pmax,
            "residual_range_pa": self.residual_range_pa, "guard": cfg.guard, "guard_travel_mm": cfg.guard_travel_mm,
            "guard_horizon_s": cfg.guard_horizon_s, "guard_stiffen_pa": cfg.guard_stiffen_bar * BAR,
            "guard_shock_m_s2": cfg.guard_shock_threshold_m_s2, "end_stop_penalty": cfg.end_stop_penalty,
            "travel_penalty": cfg.travel_penalty, "soft_limit_m": 1e-3 * cfg.travel_soft_limit_mm, "limit_m": lim,
            "peak_penalty": cfg.peak_penalty, "twin": self.twin is not None,
            "penalty_twin": cfg.penalty_baseline == "passive",
            "max_steps": cfg.max_episode_steps, "failure_reward": FAILURE_REWARD,
        }  # fmt: skip
        values = np.array([float(cfg_values[k]) for k in kernel.CFG_FIELDS])
        k = kernel.compiled()
        threaded = self.n >= kernel.PARALLEL_FROM if threaded is None else bool(threaded)
        consts = kernel.env_constants(self._packed, values, self.filter.sos, self._obs_lo, self._obs_hi,
                                      kernel.threads() if threaded else 1)  # fmt: skip
        fn = k.env_step_parallel if threaded else k.env_step_serial
        #: the compiled H-step call :meth:`rollout` takes where it can (None: it steps one step at a time)
        self._rollout_fn = k.env_rollout
        fixed = (self.x, self.roads, self.steps, self.filter.state, self._plant_values, self._sensors, self._trace,
                 self._recorded, consts)  # fmt: skip
        return fn, fixed

    _VIEWS = ("mass", "ps0", "_p_opt", "a_ref", "pressure", "aw", "seat", "valve_alpha", "episode_peak", "peak_excess",
              "road_base", "samples", "plant")  # fmt: skip

    def _link_views(self) -> None:
        """The per-plant attributes as views of the arrays the kernel reads, and the plant over them (at
        construction, and again after unpickling or deepcopy, which do not keep views views)."""
        self.mass, self.ps0, self._p_opt, self.a_ref, self.pressure, self.aw = self._plant_values[: kernel.P_NSS]
        #: each plant's seat parameters (3 x N, :func:`nss_gym.params.with_seat`): an ensemble member's, or nominal
        self.seat = self._plant_values[kernel.SEAT_ROWS]
        #: each plant's valve lag per plant sample, 1 - exp(-dt / tau), tau its episode's valve time constant
        self.valve_alpha = self._plant_values[kernel.P_ALPHA]
        #: each plant's peak |z_p''| of the episode so far, and its excess over the passive twin's [m/s^2]
        self.episode_peak, self.peak_excess = self._plant_values[kernel.P_PEAK], self._plant_values[kernel.P_EXCESS]
        #: the episode's road sample in row 0 of each plant's road window
        self.road_base = self._plant_values[kernel.P_BASE]
        self.samples = {"seat_acc_m_s2": self._recorded[0], "aw_m_s2": self._recorded[1]}
        nss = np.ones(self.n, dtype=bool)
        batch = Batch(self.mass, nss, self.ps0, seat=self.seat)
        self.plant = Plant(params=self.cfg.plant, batch=batch, car=self._car)

    def __getstate__(self) -> dict:
        state = {k: v for k, v in self.__dict__.items() if k not in self._VIEWS}
        state["_gens"] = None  # a typed List does not pickle: made again from the streams when needed
        return state

    def __setstate__(self, state: dict) -> None:
        self.__dict__.update(state)
        self._link_views()
        for i in np.flatnonzero(self._in_ring):  # the streams' rings and draw states: rows of the core's again
            self.streams[i].ring = self._rings[i]  # (as copied, equal)
            self.streams[i].relink(self._ring_state(i))

    @property
    def p_opt(self) -> np.ndarray:
        """The passive optimum PLA pressure for each plant's passenger (Eqs 14-15) [Pa abs]."""
        self._solve_stale_optima()
        return self._p_opt

    def _solve_stale_optima(self) -> None:
        """The optimum of the plants reset since it was last solved, in one batched Newton solve
        (isolator.solve_optima_pa)."""
        if self._p_opt_stale.any():
            stale = np.flatnonzero(self._p_opt_stale)
            self._p_opt[stale] = optimum_pressures_pa(self.mass[stale], self.cfg.plant.isolator)
            self._p_opt_stale[:] = False

    def reset_plants(self, idx, options: dict | None = None) -> None:
        """Reset plants ``idx`` (array of indices), drawing from their own generators, and take their first
        observation (what :meth:`observe` returns for them until they step)."""
        opts = check_options(options, self.cfg)
        idx = np.atleast_1d(idx)
        for i in idx:
            rng = self.rngs[i]
            if rng is None:
                raise RuntimeError("seed the plant's generator before resetting it")
            sc = self.draw_scenario(rng, opts)
            self._sensor_noise.start(i, rng)  # the episode's noise: one draw of the plant's generator, if on
            self._look_ahead_noise.start(i, rng)
            self._start(i, sc, self.road_stream(sc, *self._ring_for(i, sc)))
        self._started(idx)
        if self.twin is not None:  # the passive twin starts the same episode on the same road
            self.twin.start_like(self, idx)

    def start_like(self, other: SeatCore, idx) -> None:
        """Start plants ``idx`` on ``other``'s scenarios and roads (the passive twin of ``reward_baseline``)."""
        idx = np.atleast_1d(idx)
        for i in idx:
            self._start(i, other.scenario[i], None)  # the road windows are other's (shared), which it moves
        self._p_opt[idx] = other.p_opt[idx]  # the same passengers on the same isolator: not solved twice
        self._p_opt_stale[idx] = False
        self._started(idx)

    def _start(self, i: int, sc: dict, stream: road.RoadStream | None) -> None:
        """Plant ``i`` at rest at the start of scenario ``sc`` on the road of ``stream`` (None: the window is in
        place already, a twin's), then :meth:`_started`."""
        iso = self.cfg.plant.isolator
        self.scenario[i] = sc
        member = sc.get("plant_index")
        self.seat[:, i] = seat_values(iso) if member is None else members.seat_values(member)
        self.mass[i] = sc["mass_kg"]
        self.valve_alpha[i] = valve_alpha(sc["valve_time_constant_s"], self.cfg.plant.dt_s)
        self.ps0[i] = levelling_pressure_pa(sc["mass_kg"], iso)
        self._p_opt_stale[i] = True  # solved for all the plants reset together (p_opt), now or when first asked
        if self.cfg.reward_per_road:
            self.a_ref[i] = ROAD_REFERENCE_M_S2[sc["road_class"]]
        self.road_base[i] = 0.0
        self._calm = 0
        self.streams[i] = stream
        self._in_ring[i] = stream is not None and stream.ring is not None
        if stream is not None:
            self.roads[i] = stream.take(0, self.road_len)
            self._dx[i] = stream.dx
            if self._in_ring[i]:
                self._ring_started(i, stream)
            if self.road_len < self.n_samples:
                self._refill_at[i] = self._refill_step(0)
        self.x[i] = static_state(self.roads[i, :1], self.plant.car)[0]  # at rest on the road under it
        self.pressure[i] = self.pa  # the PLAs start vented; the valve fills them
        self.steps[i] = 0
        self.aw[i] = 0.0
        self.episode_peak[i] = self.peak_excess[i] = 0.0
        self._trace[i] = 0.0

    def _started(self, idx: np.ndarray) -> None:
        """After :meth:`_start` of plants ``idx``: their Wk filters at rest and their first observation."""
        mask = np.isin(self._rows, idx)
        if self._eager_optimum:
            self._solve_stale_optima()
        self.filter.reset(mask)
        zs, zs_dot, acc, floor = self._readings()
        obs = self._observation(zs, zs_dot, acc, floor, self._draw_noise(mask))
        self._sensors[mask] = obs[mask]
        self._look(mask)
        if self.cfg.history_steps:  # the seat stood still before its episode: its past readings are the first
            k, d = self.cfg.history_steps, self.cfg.sensor_dim
            self._past[mask, : k * d] = np.tile(obs[mask], k)
            self._past[mask, k * d :] = 0.0

    def command_pa(self, action) -> np.ndarray:
        """Action in [-1, 1] -> PLA pressure command [Pa abs].

        ``action_mode="absolute"``: linear from ambient (-1) to ``max_pressure_bar`` (+1).
        ``action_mode="residual"``: the passive optimum for the plant's mass plus ``a * residual_range_bar``,
        kept within [ambient, ``max_pressure_bar``]; a = 0 is the paper's fixed optimum.
        """
        a = np.asarray(action, dtype=np.float64).reshape(self.n, -1)[:, 0]
        if not np.all(np.isfinite(a)):
            raise ValueError(f"action must be finite, got {action!r}")
        return self._command(np.clip(a, -1.0, 1.0))[0]

    def _command(self, a: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(command [Pa abs], guard active) for actions ``a`` already within [-1, 1]."""
        if self.cfg.action_mode == "residual":
            p = self.p_opt + a * self.residual_range_pa
            active = np.zeros(self.n, dtype=bool)
            if self.cfg.guard:
                p, active = self.guarded(p)
            return np.clip(p, self.pa, self.pmax), active
        return self.pa + 0.5 * (a + 1.0) * (self.pmax - self.pa), np.zeros(self.n, dtype=bool)

    def guarded(self, p: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The guard (``guard=True``), on the sensors' last readings (the observation the action answers):

        * travel: where z_s + z_s' * ``guard_horizon_s`` lies beyond +-``guard_travel_mm`` and the seat moves
          outward, the command is at most P_opt - ``guard_stiffen_bar`` (a stiffer seat, pulled back before the
          end stop, which the 50 ms valve could not do in time once there);
        * shock (unless ``guard_shock=False``): where the floor acceleration exceeds ``guard_shock_m_s2`` (a
          bump), the command is P_opt, the paper's seat, whose bump peaks the agent must not exceed.

        Returns the guarded command [Pa abs] and where the guard acted.
        """
        cfg = self.cfg
        zs_mm, zs_dot, floor = self._sensors[:, 0], self._sensors[:, 1], self._sensors[:, 3]
        ahead = zs_mm + 1e3 * zs_dot * cfg.guard_horizon_s
        outward = (np.abs(ahead) > cfg.guard_travel_mm) & (zs_mm * zs_dot > 0)
        p = np.where(outward, np.minimum(p, self.p_opt - cfg.guard_stiffen_bar * BAR), p)
        shock = np.abs(floor) > cfg.guard_shock_threshold_m_s2
        return np.where(shock, self.p_opt, p), outward | shock

    def action_from_pressure(self, pressure_pa) -> np.ndarray:
        """The action (N x 1) whose command is ``pressure_pa``, clipped to what the action can reach
        ([ambient, max_pressure_bar]; in residual mode also the optimum +- residual_range_bar). A plan of H
        pressures per plant (N x H, :meth:`rollout`'s) gives its N x H actions."""
        p = np.asarray(pressure_pa, dtype=float)
        plan = p.ndim == 2 and p.shape[0] == self.n
        p = np.clip(p if plan else p.reshape(self.n), self.pa, self.pmax)
        if self.cfg.action_mode == "residual":
            p_opt = self.p_opt[:, None] if plan else self.p_opt
            a = np.clip((p - p_opt) / (self.cfg.residual_range_bar * BAR), -1.0, 1.0)
        else:
            a = 2.0 * (p - self.pa) / (self.pmax - self.pa) - 1.0
        return a if plan else a.reshape(self.n, 1)

    def step(self, action, active=None):
        """Advance the plants one control step. Returns obs (float32), reward, terminated, truncated, info.

        ``active`` (bool, N): plants left out keep their state (they were just reset, say) and report the
        observation of their reset, a reward of 0, no flags, and an info of zeros but for their travel,
        pressure (also as the command) and a_w as they stand.
        """
        obs, out = self._advance(action, active)
        cols = out.T.copy()
        info = {k: cols[j] for j, k in enumerate(kernel.OUT_FIELDS) if j >= 3}
        info["end_stop"] = info["end_stop"] > 0
        info["guard_active"] = info["guard_active"] > 0
        return obs, cols[0], cols[1] > 0, cols[2] > 0, info

    def step_single(self, action):
        """:meth:`step` for a core of one plant, in Python scalars: (obs (d,), reward, terminated, truncated, info).

        ``tests/test_env.py`` holds its info equal to :meth:`step`'s.
        """
        obs, out = self._advance(action, None)
        reward, term, trunc, info = info_from_row(out[0].tolist())
        return obs[0], reward, term, trunc, info

    @property
    def rolls_in_one_call(self) -> bool:
        """:meth:`rollout` takes its steps in one compiled call (else one at a time: see there)."""
        cfg = self.cfg
        return (
            self.use_kernel and self._rollout_fn is not None and self.twin is None and not cfg.sensor_noise
            and self.road_len == self.n_samples and not cfg.history_steps and not self._look_ahead_noise.on
        )  # fmt: skip

    def rollout(self, actions, active=None) -> tuple[np.ndarray, np.ndarray, np.ndarray | None]:
        """``actions`` (N x H, each in [-1, 1]): H control steps, bit for bit those of H calls of :meth:`step` with
        actions[:, j] and the same ``active`` (``tests/test_kernel.py``), in one compiled call where the core
        allows (no passive twin, sensor noise, road windows, ``history_steps`` or look-ahead noise: what would
        need Python between the steps), else in H of them: a planner's rollouts, which otherwise pay step's checks,
        action mapping and info dict at every step. Every step is checked before any is taken.

        Returns the observation after the last step (N x obs_dim, float32), each step's rows of
        ``kernel.OUT_FIELDS`` (H x N x fields: reward first) and, with ``record``, each step's ``samples`` (H x 2 x
        N x samples_per_step: seat acceleration, then a_w [m/s^2]; else None); ``samples`` holds the last step's.
        """
        raw = np.asarray(actions)
        if raw.dtype.kind not in "iuf" or raw.ndim != 2 or raw.shape[0] != self.n or raw.shape[1] < 1:
            raise ValueError(
                f"actions must be real numbers, {self.n} rows (one per plant) of at least one step each in [-1, 1], "
                f"got {type(actions).__name__} of shape {raw.shape} and {raw.dtype}"
            )
        a = np.ascontiguousarray(raw.T, dtype=np.float64)  # (H x N): step j's actions contiguous
        h = a.shape[0]
        act = self._all if active is None else np.asarray(active, dtype=bool)
        if act.shape != (self.n,):
            raise ValueError(f"active must be {self.n} booleans, one per plant, got shape {act.shape}")
        finite = np.isfinite(a[:, act]).all()
        if not finite:
            raise ValueError(f"actions must be finite, got {actions!r}")
        if (act & (self.steps + h > self._max_steps)).any():
            raise RuntimeError(f"a plant would step past the end of its episode within these {h} steps; reset it first")
        # an idle plant's samples stay as they were, as step leaves them
        rec = np.repeat(self._recorded[None], h, axis=0) if self.record else None
        if not self.rolls_in_one_call:
            out = np.empty((h, *self._out_shape))
            for j in range(h):
                obs, out[j] = self._advance(a[j], act)
                if rec is not None:
                    rec[j] = self._recorded
            return obs, out, rec
        readings = np.empty(self._obs_shape, dtype=np.float32)
        out = np.empty((h, *self._out_shape))
        fixed = self._kernel_call[1]
        rows = self._recorded[None] if rec is None else rec
        if kernel.call(self._rollout_fn, a, act, self._no_noise, self._no_twin, self._trace_pos, self.record,
                       readings, out, *fixed[:-2], rows, fixed[-1]):  # fmt: skip
            raise RuntimeError("the compiled rollout refused an action rollout's checks passed: a kernel bug")
        if rec is not None:
            self._recorded[:] = rec[-1]
        self._trace_pos = (self._trace_pos + h) % 250
        self._look(act)
        return self._full_observation(readings), out, rec

    def _advance(self, action, active) -> tuple[np.ndarray, np.ndarray]:
        """One control step of the plants ``active`` (all if None): (obs (N x d, float32), out (N x OUT_FIELDS))."""
        raw = np.asarray(action) if not isinstance(action, str | bytes) else np.asarray(action, dtype=object)
        if raw.dtype.kind not in "iuf":  # bools, complex numbers, strings, objects: not an action
            what = type(action).__name__ if raw.dtype.kind == "O" else f"{type(action).__name__} of {raw.dtype}"
            raise ValueError(f"action must be real numbers, one per plant in [-1, 1], got {what}: {action!r}")
        try:
            a = np.ascontiguousarray(raw, dtype=np.float64).reshape(self.n)
        except (TypeError, ValueError) as e:
            raise ValueError(f"action must hold {self.n} number(s), one per plant in [-1, 1], got {action!r}") from e
        act = self._all if active is None else np.asarray(active, dtype=bool)
        # checked before anything moves (road windows, the twin, the sensor-noise generator): a refused step
        # leaves the episode as if it had not been asked for
        self._check_step(a, act)
        self._move_windows()  # for the twin too: it rides on this core's windows
        if self.twin is not None:
            twin_out = self.twin._advance(self.twin.action_from_pressure(self.twin.p_opt), active)[1]
            # sum a_w^2, episode peak |z_p''|, end-stop and travel penalties (the twin's own: its peak penalty is 0)
            twin = np.stack([twin_out[:, kernel.OUT_SQ], self.twin.episode_peak, twin_out[:, kernel.OUT_STOP]])
        else:
            twin = self._no_twin
        noise = self._draw_noise(act)
        before = self._sensors.copy() if self.cfg.history_steps else None
        if self.use_kernel:  # the compiled twin of _advance_numpy (kernel.env_step_serial)
            obs = np.empty(self._obs_shape, dtype=np.float32)
            out = np.empty(self._out_shape)
            fn, fixed = self._kernel_call
            if kernel.call(fn, a, act, noise, twin, self._trace_pos, self.record, obs, out, *fixed):
                raise RuntimeError("the compiled step refused an action _check_step passed: a kernel bug")
        else:
            obs, out = self._advance_numpy(a, act, noise, twin)
        self._trace_pos = (self._trace_pos + 1) % 250
        if before is not None:
            self._remember(before, a, act)
        self._look(act)
        return self._full_observation(obs), out

    def _remember(self, before: np.ndarray, a: np.ndarray, act: np.ndarray) -> None:
        """``history_steps``: the plants ``act`` (bool) push their readings before the step (``before``) and
        its action (clipped to [-1, 1], as applied) onto their past; the oldest of each falls off."""
        k, d = self.cfg.history_steps, self.cfg.sensor_dim
        readings, actions = self._past[:, : k * d], self._past[:, k * d :]  # views
        readings[act, d:] = readings[act, : (k - 1) * d]  # (a boolean index copies)
        readings[act, :d] = before[act]
        actions[act, 1:] = actions[act, :-1]
        actions[act, 0] = np.clip(a[act], -1.0, 1.0)

    def _full_observation(self, readings: np.ndarray) -> np.ndarray:
        """The observation (N x obs_dim, float32): the readings now, then the past (``history_steps``), then the
        look-ahead's road (``preview_s``)."""
        extra = ([self._past] if self.cfg.history_steps else []) + ([self._ahead_now] if self._ahead_now.size else [])
        return np.concatenate([readings, *extra], axis=1) if extra else readings

    def _check_step(self, a: np.ndarray, act: np.ndarray) -> None:
        if self.n == 1:  # the single env: in scalars (numpy's reductions cost it ~9 us a step, measured)
            finite, past = math.isfinite(a[0]) or not act[0], act[0] and self.steps[0] >= self._max_steps
        else:
            finite = np.isfinite(a[act]).all()
            past = (act & (self.steps >= self._max_steps)).any()
        if not finite:
            raise ValueError(f"action must be finite, got {a!r}")
        if past:
            raise RuntimeError("a plant past the end of its episode was stepped; reset it first")

    def _draw_noise(self, rows: np.ndarray) -> np.ndarray:
        """Sensor noise (N x d) for the plants ``rows`` (bool), the next row of each one's block of its episode's
        noise (drawn anew every NOISE_CHUNK steps); zeros if it is off."""
        if not self.cfg.sensor_noise:
            return self._no_noise
        i = np.flatnonzero(rows)
        noise = np.zeros_like(self._no_noise)
        noise[i] = self._sensor_noise.draw(i)
        return noise

    def _readings(self):
        """What the sensors read now (sim.outputs): z_s [m], z_s' [m/s], z_p'' and floor acceleration [m/s^2]."""
        zs_idx = self.steps * self.cfg.samples_per_step - self.road_base.astype(np.int64)  # in the road windows
        z0 = self.roads[self._rows, np.minimum(zs_idx, self.road_len - 1)]
        z0_prev = self.roads[self._rows, np.maximum(zs_idx - 1, 0)]
        xdot, _ = derivatives(self.x, z0, (z0 - z0_prev) * self.cfg.plant.fs_hz, self.pressure, self.plant)
        zs, zs_dot = seat_travel(self.x, self.plant.car)
        return zs, zs_dot, xdot[:, 15], xdot[:, 8:15] @ self.plant.car.seat_row

    def _observation(self, zs, zs_dot, acc, floor, noise) -> np.ndarray:
        """The observation (N x d, float32) of the readings, with ``noise`` (N x d) added."""
        obs = sensor_observation(zs, zs_dot, acc, floor, self.pressure, self.ps0)
        if self.cfg.weighted_obs:
            obs = np.concatenate([obs, self.aw[:, None]], axis=1)
        return (obs + noise).astype(np.float32)

    def observe(self) -> np.ndarray:
        """Each plant's last observation (N x d, float32; a fresh array): that of its last step or reset."""
        return self._full_observation(self._sensors.copy())

    @property
    def trace(self) -> np.ndarray:
        """a_w at the end of each of the last 250 control steps (N x 250), oldest first [m/s^2]."""
        return np.roll(self._trace, -self._trace_pos, axis=1)


#: The info keys of :meth:`SeatCore.step` (the tail of ``kernel.OUT_FIELDS``).
INFO_KEYS = kernel.OUT_FIELDS[3:]


def info_from_row(row: list) -> tuple[float, bool, bool, dict]:
    """(reward, terminated, truncated, info) of one plant from its row of ``kernel.OUT_FIELDS`` (Python floats).

    The dict is written out key by key: three times faster than ``dict(zip(INFO_KEYS, ...))``, and the single
    env and the SB3 VecEnv build one per plant and step.
    """
    reward, term, trunc, rms, peak, comfort, sq, stop, contact, zs, p_bar, cmd_bar, guard, aw = row
    info = {
        "aw_rms_step_m_s2": rms,
        "seat_acc_peak_m_s2": peak,
        "comfort_cost": comfort,
        "aw_sq_sum": sq,
        "end_stop_cost": stop,
        "end_stop": contact > 0,
        "zs_m": zs,
        "pla_pressure_bar": p_bar,
        "pla_command_bar": cmd_bar,
        "guard_active": guard > 0,
        "aw_m_s2": aw,
    }
    return reward, term > 0, trunc > 0, info
