"""Preview MPC: how much PLA pressure control can give at all, with the road ahead known.

At every control step the planner clones each plant, as it stands, into a batch of the env's own core
(:meth:`nss_gym.envs.core.SeatCore.clone_from`: plant, valve, Wk filter, road ahead), rolls candidate pressure
sequences out over the horizon on the road ahead, and applies the first command of the best one. The core is
the one the agents train on (one model definition): the same valve, the same pressure limits, and as cost the
env's own reward, Wk-weighted acceleration and end-stop contact.

The optimiser is sampling-based, MPPI refined over rounds. A plan is piecewise linear between knots ``knot_s``
apart, so a few samples cover the smooth pressure sequences a 50 ms valve can follow. Round 1 perturbs the
previous step's plan shifted by one step; each round's candidates also hold the round's centre unperturbed and
the passive optimum (round 1) or the best plan so far (later rounds). The next centre is the candidates' mean
weighted by exp(-cost / lambda), lambda = ``temperature`` x (mean - least cost) (``temperature=None``: the best
plan instead), and the spread halves from round to round. The best plan evaluated is applied, so over the
horizon it is never worse than the passive optimum's or the previous plan's. (Settings: ``docs/bound.md``.)

``preview_s=None`` knows the whole horizon's road: the clairvoyant bound. A finite ``preview_s`` is a
look-ahead sensor P seconds ahead of the front wheels: beyond what it has seen the planner's road holds the
last elevation seen (the rear wheels, a wheelbase behind, are known that much longer).
"""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np

from nss_gym.params import BAR, IsolatorParams

from .base import Policy

#: The planner's cost weights (chosen): the env's reward with train.py's default end-stop penalty, so that the
#: bound, like the agents, buys no comfort with end-stop contact.
END_STOP_PENALTY = 30.0


class PreviewMPC(Policy):
    """The sampling-based preview MPC (see the module docstring). Binds to the core it drives (``bind``).

    Arguments: ``horizon_s`` planning horizon [s]; ``samples`` candidate plans per plant and round;
    ``iterations`` rounds per control step; ``preview_s`` look-ahead [s] (None: the whole horizon, the bound);
    ``knot_s`` spacing of the plan's knots [s]; ``sigma_bar`` spread of the first round's perturbations [bar];
    ``seed`` the sampler's generators (plant i of the core draws from ``default_rng((seed, row_ids[i]))``, see
    :meth:`bind`);
    ``temperature`` MPPI's lambda as a fraction of the round's cost spread (None: centre on the best plan).
    """

    name = "preview-mpc"
    row_wise = True  # each plant plans in rows of its own, from a generator of its own (bind's row_ids)

    def __init__(
        self,
        params: IsolatorParams | None = None,
        *,
        horizon_s: float = 0.5,
        samples: int = 16,
        iterations: int = 4,
        preview_s: float | None = None,
        knot_s: float = 0.1,
        sigma_bar: float = 2.0,
        seed: int = 0,
        temperature: float | None = 0.1,
    ):
        self.params = params or IsolatorParams()
        if not (isinstance(horizon_s, int | float) and 0.04 <= horizon_s <= 5.0):
            raise ValueError(f"horizon_s must be within [0.04, 5] s, got {horizon_s!r}")
        if not (isinstance(samples, int) and not isinstance(samples, bool) and 4 <= samples <= 1024):
            raise ValueError(f"samples must be an integer within [4, 1024], got {samples!r}")
        if not (isinstance(iterations, int) and not isinstance(iterations, bool) and 1 <= iterations <= 10):
            raise ValueError(f"iterations must be an integer within [1, 10], got {iterations!r}")
        if preview_s is not None and not (isinstance(preview_s, int | float) and 0.0 <= preview_s <= 5.0):
            raise ValueError(f"preview_s must be within [0, 5] s (or None: the whole horizon), got {preview_s!r}")
        if not (isinstance(knot_s, int | float) and 0.02 <= knot_s <= horizon_s):
            raise ValueError(f"knot_s must be within [0.02, horizon_s] s, got {knot_s!r}")
        if not (isinstance(sigma_bar, int | float) and 0.0 < sigma_bar <= 5.0):
            raise ValueError(f"sigma_bar must be within (0, 5] bar, got {sigma_bar!r}")
        self.horizon_s, self.samples, self.iterations = float(horizon_s), samples, iterations
        self.preview_s = None if preview_s is None else float(preview_s)
        self.knot_s, self.sigma_pa, self.seed = float(knot_s), float(sigma_bar) * BAR, int(seed)
        if temperature is not None and not (isinstance(temperature, int | float) and 0.0 < temperature <= 10.0):
            raise ValueError(f"temperature must be within (0, 10] (or None: the best plan), got {temperature!r}")
        self.temperature = None if temperature is None else float(temperature)
        self.core = self.planner = None

    @property
    def settings(self) -> dict:
        """The planner's settings in the constructor's units (eval.py records them in its JSON)."""
        return {
            "horizon_s": self.horizon_s,
            "samples": self.samples,
            "iterations": self.iterations,
            "preview_s": self.preview_s,
            "knot_s": self.knot_s,
            "sigma_bar": self.sigma_pa / BAR,
            "seed": self.seed,
            "temperature": self.temperature,
        }

    def bind(self, core, row_ids=None) -> None:
        """Drive ``core`` (a :class:`nss_gym.envs.core.SeatCore`): plan in a batch of its own kind. ``row_ids``
        number its plants for the sampler's generators (default 0 .. N - 1): a study split into parts gives
        each part its plants' numbers in the whole, and each plant plans as it would have in the whole."""
        from nss_gym.envs.core import SeatCore

        if core.cfg.action_mode != "absolute":
            raise ValueError("preview-mpc commands absolute pressures: the core needs action_mode='absolute'")
        self.core = core
        self.row_ids = np.arange(core.n) if row_ids is None else np.asarray(row_ids, dtype=int)
        if self.row_ids.shape != (core.n,):
            raise ValueError(f"row_ids must number the core's {core.n} plants, got shape {self.row_ids.shape}")
        dt = 1.0 / core.cfg.control_hz
        self.h = max(1, round(self.horizon_s / dt))
        self.knot_steps = max(1, round(self.knot_s / dt))
        n_knots = math.ceil(self.h / self.knot_steps) + 1
        t = np.arange(self.h) / self.knot_steps  # each step's position between the knots
        lo = np.minimum(np.floor(t).astype(int), n_knots - 2)
        self._interp = np.zeros((n_knots, self.h))  # knots -> steps, linear
        self._interp[lo, np.arange(self.h)] = 1.0 - (t - lo)
        self._interp[lo + 1, np.arange(self.h)] = t - lo
        cfg = replace(
            core.cfg,
            reward_baseline="none",
            peak_penalty=0.0,
            travel_penalty=0.0,
            end_stop_penalty=END_STOP_PENALTY,
            sensor_noise=False,
            guard=False,
            episode_s=max(6.0, 2.0 * self.horizon_s),
        )
        self.planner = SeatCore(core.n * self.samples, cfg, road_window=None)  # whole roads: the stretch ahead
        self.reset()

    def reset(self) -> None:
        # one generator per plant: a plant's plans do not depend on which other plants share the batch
        ids = [] if self.core is None else self.row_ids
        self.rngs = [np.random.default_rng((self.seed, int(i))) for i in ids]
        self.plan = None

    def _clone(self) -> None:
        """Every plant of the core into its ``samples`` rows of the planner, with the road the planner knows."""
        core, planner, k = self.core, self.planner, self.samples
        for i in range(core.n):
            planner.clone_from(core, i, np.arange(i * k, (i + 1) * k), steps_ahead=self.h, generators=False)
        if self.preview_s is None:
            return
        fs, m = core.cfg.plant.fs_hz, core.cfg.samples_per_step
        n_road = self.h * m + 1
        wheelbase = core.cfg.plant.car.wheelbase_m
        for i in range(core.n):
            rows = slice(i * k, (i + 1) * k)
            delay = wheelbase / (core.scenario[i]["speed_kmh"] / 3.6) * fs  # rear behind front [samples]
            for cols, seen in (((0, 1), self.preview_s * fs), ((2, 3), self.preview_s * fs + delay)):
                last = int(seen)
                if last + 1 < n_road:
                    planner.roads[rows, last + 1 : n_road, cols] = planner.roads[rows, last : last + 1, cols]

    def _rollout(self, plans: np.ndarray) -> np.ndarray:
        """The cost (N x K) of each plan (N x K x H, [Pa abs]) over the horizon: minus the env's reward summed."""
        self._clone()
        planner = self.planner
        flat = plans.reshape(-1, self.h)
        cost = np.zeros(flat.shape[0])
        for j in range(self.h):
            cost -= planner.step(planner.action_from_pressure(flat[:, j]))[1]
        return cost.reshape(plans.shape[:2])

    def act(self, obs: np.ndarray) -> np.ndarray:
        if self.core is None:
            raise RuntimeError("preview-mpc plans in the env core: bind(core) before act")
        core, n, k = self.core, self.core.n, self.samples
        pa, pmax = core.pa, core.pmax
        p_opt = core.p_opt
        if self.plan is None:
            self.plan = np.repeat(p_opt[:, None], self.h, axis=1)
        shifted = np.concatenate([self.plan[:, 1:], self.plan[:, -1:]], axis=1)
        best, best_cost = shifted, np.full(n, np.inf)
        center = shifted
        rows = np.arange(n)
        for it in range(self.iterations):
            sigma = self.sigma_pa * 0.5**it
            knots = np.stack([g.normal(0.0, sigma, (k, self._interp.shape[0])) for g in self.rngs])
            plans = center[:, None, :] + knots @ self._interp
            plans[:, 0] = center
            if it == 0:  # the previous plan and the passive optimum are always candidates
                plans[:, 1] = p_opt[:, None]
            else:
                plans[:, 1] = best
            plans = np.clip(plans, pa, pmax)
            cost = self._rollout(plans)
            j = np.argmin(cost, axis=1)
            better = cost[rows, j] < best_cost
            best = np.where(better[:, None], plans[rows, j], best)
            best_cost = np.where(better, cost[rows, j], best_cost)
            if self.temperature is None:
                center = best
            else:  # MPPI: the plans weighted by exp(-cost / lambda), lambda a fraction of the cost spread
                c0 = cost.min(axis=1, keepdims=True)
                lam = self.temperature * np.maximum(cost.mean(axis=1, keepdims=True) - c0, 1e-300)
                w = np.exp(-(cost - c0) / lam)
                center = np.einsum("nk,nkh->nh", w / w.sum(axis=1, keepdims=True), plans)
        self.plan = best
        return best[:, 0].copy()
