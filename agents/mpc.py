"""Preview MPC: how much PLA pressure control can give at all, with the road ahead known.

At every control step the planner clones each plant, as it stands, into a batch of the env's own core
(:meth:`nss_gym.envs.core.SeatCore.clone_from`: plant, valve, Wk filter, road ahead), rolls candidate pressure
sequences out over the horizon on the road ahead, and applies the first command of the best one. The core is
the one the agents train on (one model definition): the same valve, the same pressure limits, and as cost the
env's own reward, Wk-weighted acceleration and end-stop contact.

A plan is piecewise linear between knots ``knot_s`` apart, so a few numbers describe the smooth pressure
sequences a 50 ms valve can follow. Round 1 starts from the previous step's plan shifted by one step. Two
optimisers share the rest:

- ``optimizer="gauss-newton"`` (the default): the cost is a sum of squares, the Wk-weighted seat acceleration of
  every plant sample over the horizon (plus the end-stop term). Each round rolls out the centre and one finite
  difference per knot (``fd_bar``) to get the residuals' Jacobian, then rolls out ``samples`` candidates:
  Levenberg-Marquardt steps at a ladder of damping values (the Gauss-Newton step among them), and the rest
  random perturbations of the centre. The best candidate is the next centre.
- ``optimizer="mppi"``: each round rolls out ``samples`` random perturbations of the centre (the spread
  ``sigma_bar`` halving from round to round) and moves the centre to their mean weighted by exp(-cost /
  lambda), lambda = ``temperature`` x (mean - least cost) (``temperature=None``: the best plan).

Every round's candidates hold the centre, and round 1's the passive optimum. The best plan evaluated is
applied, so over the horizon it is never worse than the passive optimum's or the previous plan's. Every
candidate is scored by the true cost; the Gauss-Newton model only proposes. (Settings: ``docs/bound.md``.)

``preview_s=None`` knows the whole horizon's road: the clairvoyant bound. A finite ``preview_s`` is a
look-ahead sensor P seconds ahead of the front wheels: beyond what it has seen the planner's road holds the
last elevation seen (the rear wheels, a wheelbase behind, are known that much longer).

``residual_range_bar=R`` confines the commands to the passive optimum +- R bar, a residual-mode agent's
(``action_mode="residual"``): the planner then drives a residual-mode core (:attr:`env_kwargs`, which eval.py's
core reads as it reads a trained agent's) and every plan it tries is clipped there by the core's own action
mapping. None (the default): the valve's whole range, ambient to ``max_pressure_bar``.
"""

from __future__ import annotations

import itertools
import math
from dataclasses import replace

import numpy as np

from nss_gym.envs.checks import real
from nss_gym.envs.config import RESIDUAL_RANGE_BAR
from nss_gym.params import BAR, IsolatorParams

from .base import Policy

#: The planner's cost weights (chosen): the env's reward with train.py's default end-stop penalty, so that the
#: bound, like the agents, buys no comfort with end-stop contact.
END_STOP_PENALTY = 30.0
#: The Levenberg-Marquardt candidates' damping, as fractions of the mean diagonal of J^T J (chosen: 0 is the
#: Gauss-Newton step; each factor of 10 shortens the step towards the gradient's, for where the residuals are not
#: linear in the pressure: the valve's limits, the end stops, the PLA geometry)
DAMPING = (0.0, 1e-3, 1e-2, 1e-1, 1.0)
OPTIMIZERS = ("gauss-newton", "mppi")


def whole_steps(name: str, seconds: float, dt: float) -> int:
    """``seconds`` as a whole number of control periods ``dt`` [s]; ValueError if it is not one (a silently
    rounded horizon or knot spacing would plan with another setting than the one recorded)."""
    n = round(seconds / dt)
    if n < 1 or abs(n * dt - seconds) > 1e-9 * max(1.0, seconds):
        raise ValueError(
            f"{name} must be a whole number of control steps ({dt:g} s at {1.0 / dt:g} Hz), got {seconds:g} s"
        )
    return n


def knot_count(h: int, knot_steps: int) -> int:
    """Knots of a piecewise-linear plan over control steps 0 .. h - 1, knots ``knot_steps`` apart from step 0:
    enough to reach the last step, and no knot beyond it (each moves some step of the plan)."""
    return max(2, math.ceil((h - 1) / knot_steps) + 1)


def less_rewards(cost: np.ndarray, rewards: np.ndarray) -> np.ndarray:
    """``cost`` (n) minus each row of ``rewards`` (H x n) in turn: summed step by step, as an episode's return is
    (a reduction over the rows, which numpy takes in order)."""
    return np.subtract.reduce(np.concatenate([cost[None], rewards]), axis=0)


class PreviewMPC(Policy):
    """The sampling-based preview MPC (see the module docstring). Binds to the core it drives (``bind``).

    Arguments: ``horizon_s`` planning horizon [s]; ``samples`` candidate plans per plant and round;
    ``iterations`` rounds per control step; ``preview_s`` look-ahead [s] (None: the whole horizon, the bound);
    ``residual_range_bar`` the commands' range about the passive optimum [bar] (None: the valve's whole range);
    ``knot_s`` spacing of the plan's knots [s]; ``sigma_bar`` spread of the first round's random perturbations
    [bar]; ``seed`` the sampler's generators (plant i of the core draws from ``default_rng((seed, row_ids[i]))``,
    see :meth:`bind`); ``optimizer`` "gauss-newton" or "mppi"; ``fd_bar`` the Gauss-Newton finite difference
    [bar]; ``temperature`` MPPI's lambda as a fraction of the round's cost spread (None: centre on the best plan).
    """

    name = "preview-mpc"
    row_wise = True  # each plant plans in rows of its own, from a generator of its own (bind's row_ids)

    def __init__(
        self,
        params: IsolatorParams | None = None,
        *,
        horizon_s: float = 0.5,
        samples: int = 8,
        iterations: int = 4,
        preview_s: float | None = None,
        knot_s: float = 0.1,
        sigma_bar: float | None = None,
        seed: int = 0,
        optimizer: str = "gauss-newton",
        fd_bar: float = 0.05,
        temperature: float | None = 0.1,
        residual_range_bar: float | None = None,
    ):
        self.params = params or IsolatorParams()
        if not (isinstance(horizon_s, int | float) and 0.04 <= horizon_s <= 5.0):
            raise ValueError(f"horizon_s must be within [0.04, 5] s, got {horizon_s!r}")
        if optimizer not in OPTIMIZERS:
            raise ValueError(f"optimizer must be one of {', '.join(OPTIMIZERS)}, got {optimizer!r}")
        least = len(DAMPING) + 1 if optimizer == "gauss-newton" else 4  # the damping ladder and one random plan
        if not (isinstance(samples, int) and not isinstance(samples, bool) and least <= samples <= 1024):
            raise ValueError(f"samples must be an integer within [{least}, 1024] for {optimizer}, got {samples!r}")
        if not (isinstance(iterations, int) and not isinstance(iterations, bool) and 1 <= iterations <= 10):
            raise ValueError(f"iterations must be an integer within [1, 10], got {iterations!r}")
        if preview_s is not None and not (isinstance(preview_s, int | float) and 0.0 <= preview_s <= 5.0):
            raise ValueError(f"preview_s must be within [0, 5] s (or None: the whole horizon), got {preview_s!r}")
        if not (isinstance(knot_s, int | float) and 0.02 <= knot_s <= horizon_s):
            raise ValueError(f"knot_s must be within [0.02, horizon_s] s, got {knot_s!r}")
        if sigma_bar is None:  # chosen: MPPI explores the valve's range; beside Gauss-Newton, its neighbourhood
            sigma_bar = 0.5 if optimizer == "gauss-newton" else 2.0
        if not (isinstance(sigma_bar, int | float) and 0.0 < sigma_bar <= 5.0):
            raise ValueError(f"sigma_bar must be within (0, 5] bar, got {sigma_bar!r}")
        if not (isinstance(fd_bar, int | float) and 1e-4 <= fd_bar <= 1.0):
            raise ValueError(f"fd_bar must be within [1e-4, 1] bar, got {fd_bar!r}")
        if temperature is not None and not (isinstance(temperature, int | float) and 0.0 < temperature <= 10.0):
            raise ValueError(f"temperature must be within (0, 10] (or None: the best plan), got {temperature!r}")
        if residual_range_bar is not None:  # None: the valve's whole range
            residual_range_bar = real("residual_range_bar", residual_range_bar, *RESIDUAL_RANGE_BAR, unit="bar")
        self.residual_range_bar = residual_range_bar
        self.horizon_s, self.samples, self.iterations = float(horizon_s), samples, iterations
        self.preview_s = None if preview_s is None else float(preview_s)
        self.knot_s, self.sigma_pa, self.seed = float(knot_s), float(sigma_bar) * BAR, int(seed)
        self.optimizer, self.fd_pa = optimizer, float(fd_bar) * BAR
        self.temperature = None if temperature is None else float(temperature)
        self.core = self.planner = self.jacobian_planner = None
        from nss_gym.envs.core import EnvConfig

        self.plan_steps(EnvConfig.control_hz)  # the env's rate, so eval.py refuses a bad value before any run

    @property
    def env_kwargs(self) -> dict:
        """The env arguments of the core it plans for (``rollout.env_config`` reads them, as a trained agent's):
        with ``residual_range_bar``, a residual-mode core of that range."""
        if self.residual_range_bar is None:
            return {}
        return {"action_mode": "residual", "residual_range_bar": self.residual_range_bar}

    def plan_steps(self, control_hz: float) -> tuple[int, int]:
        """The horizon and the knot spacing in control steps at ``control_hz`` [Hz]; ValueError unless both are
        whole numbers of steps."""
        dt = 1.0 / control_hz
        return whole_steps("horizon_s", self.horizon_s, dt), whole_steps("knot_s", self.knot_s, dt)

    @property
    def settings(self) -> dict:
        """The planner's settings in the constructor's units (eval.py records them in its JSON)."""
        out = {
            "optimizer": self.optimizer,
            "horizon_s": self.horizon_s,
            "samples": self.samples,
            "iterations": self.iterations,
            "preview_s": self.preview_s,
            "knot_s": self.knot_s,
            "sigma_bar": self.sigma_pa / BAR,
            "seed": self.seed,
        }
        if self.optimizer == "gauss-newton":
            out.update(fd_bar=self.fd_pa / BAR, damping=list(DAMPING))
        else:
            out["temperature"] = self.temperature
        if self.residual_range_bar is not None:  # recorded only when set: the runs before it are unchanged
            out["residual_range_bar"] = self.residual_range_bar
        return out

    def bind(self, core, row_ids=None) -> None:
        """Drive ``core`` (a :class:`nss_gym.envs.core.SeatCore`): plan in a batch of its own kind. ``row_ids``
        number its plants for the sampler's generators (default 0 .. N - 1): a study split into parts gives
        each part its plants' numbers in the whole, and each plant plans as it would have in the whole."""
        from nss_gym.envs.core import SeatCore

        if self.residual_range_bar is None and core.cfg.action_mode != "absolute":
            raise ValueError("preview-mpc commands absolute pressures: the core needs action_mode='absolute'")
        if self.residual_range_bar is not None and (
            core.cfg.action_mode != "residual" or core.cfg.residual_range_bar != self.residual_range_bar
        ):
            raise ValueError(
                f"preview-mpc with residual_range_bar={self.residual_range_bar:g} commands the optimum +- that: the "
                f"core needs action_mode='residual' and residual_range_bar={self.residual_range_bar:g} (its env_kwargs)"
            )
        self.core = core
        self.row_ids = np.arange(core.n) if row_ids is None else np.asarray(row_ids, dtype=int)
        if self.row_ids.shape != (core.n,):
            raise ValueError(f"row_ids must number the core's {core.n} plants, got shape {self.row_ids.shape}")
        self.h, self.knot_steps = self.plan_steps(core.cfg.control_hz)
        n_knots = knot_count(self.h, self.knot_steps)
        t = np.arange(self.h) / self.knot_steps  # each step's position between the knots
        lo = np.minimum(np.floor(t).astype(int), n_knots - 2)
        self._interp = np.zeros((n_knots, self.h))  # knots -> steps, linear
        self._interp[lo, np.arange(self.h)] = 1.0 - (t - lo)
        self._interp[lo + 1, np.arange(self.h)] = t - lo
        # the planner's cost is its own (no twin, no penalty against one), and its plants read nothing noisy: the
        # clones carry no generators, and their look-ahead readings are not what the planner's road is
        cfg = replace(
            core.cfg,
            reward_baseline="none",
            penalty_baseline="none",
            peak_penalty=0.0,
            travel_penalty=0.0,
            end_stop_penalty=END_STOP_PENALTY,
            sensor_noise=False,
            preview_noise_m=0.0,
            guard=False,
            episode_s=max(6.0, 2.0 * self.horizon_s),
        )
        # whole roads (the stretch ahead); threaded from a few dozen rows, as each is stepped h times a round
        threaded = core.n * self.samples >= 16
        self.planner = SeatCore(core.n * self.samples, cfg, road_window=None, threaded=threaded)
        if self.optimizer == "gauss-newton":  # the centre and one finite difference per knot
            n_jac = core.n * (n_knots + 1)
            self.jacobian_planner = SeatCore(n_jac, cfg, road_window=None, threaded=n_jac >= 16)
        self.reset()

    def reset(self) -> None:
        # one generator per plant: a plant's plans do not depend on which other plants share the batch
        ids = [] if self.core is None else self.row_ids
        self.rngs = [np.random.default_rng((self.seed, int(i))) for i in ids]
        self.plan = None

    def _clone(self, planner=None) -> None:
        """Every plant of the core into its rows of ``planner`` (default: the candidates' planner), with the road
        the planner knows."""
        core = self.core
        planner = self.planner if planner is None else planner
        k = planner.n // core.n
        planner.clone_each(core, k, steps_ahead=self.h, generators=False)
        if self.preview_s is None:
            return
        n_road = self.h * core.cfg.samples_per_step + 1
        for i in range(core.n):  # the road as the look-ahead has seen it: the env's preview_s reads the same
            planner.roads[i * k : (i + 1) * k, :n_road] = core.road_seen(i, self.preview_s, n_road)

    def _rollout(self, plans: np.ndarray, planner=None, residuals: bool = False):
        """The cost (N x K) of each plan (N x K x H, [Pa abs]) over the horizon: minus the env's reward summed.
        ``residuals``: also the comfort residuals (N x K x H * samples_per_step), a_w / (a_ref sqrt(samples per
        step)) of every plant sample, whose squares sum to the cost's comfort part."""
        planner = self.planner if planner is None else planner
        self._clone(planner)
        flat = plans.reshape(-1, self.h)
        cost = np.zeros(flat.shape[0])
        m = planner.cfg.samples_per_step
        planner.record = residuals
        _, out, rec = planner.rollout(planner.action_from_pressure(flat))
        cost = less_rewards(cost, out[:, :, 0]).reshape(plans.shape[:2])
        if not residuals:
            return cost
        res = rec[:, 1].transpose(1, 0, 2).reshape(flat.shape[0], self.h * m)  # (plans x samples), a_w
        res /= (planner.a_ref * math.sqrt(m))[:, None]
        return cost, res.reshape(*plans.shape[:2], -1)

    def _jacobian_rollout(self, probes: np.ndarray):
        """:meth:`_rollout` with residuals of the Jacobian's plans (N x (1 + knots) x H: the centre, then the centre
        with knot k moved), bit for bit, at about half the cost: a knot's plan equals the centre's up to the first
        step its knot moves, so its rows branch off the centre's trajectory there (``SeatCore.copy_state``)
        instead of stepping the same steps again."""
        planner = self.jacobian_planner
        self._clone(planner)
        n, q = probes.shape[:2]
        m = planner.cfg.samples_per_step
        start = np.concatenate([[0], np.argmax(self._interp != 0.0, axis=1)])  # each plan's first own step
        flat = probes.reshape(-1, self.h)
        centre = np.arange(n) * q
        cost = np.zeros(n * q)
        res = np.empty((n * q, self.h * m))
        planner.record = True
        actions = planner.action_from_pressure(flat)
        ends = np.append(np.unique(start), self.h)  # the plans branch at these steps; in between, one rollout
        for j0, j1 in itertools.pairwise(ends):
            branching = np.flatnonzero(start == j0)
            if j0 > 0:
                dst = (centre[:, None] + branching[None, :]).ravel()
                src = np.repeat(centre, branching.size)
                planner.copy_state(src, dst)
                cost[dst] = cost[src]
                res[dst, : j0 * m] = res[src, : j0 * m]
            active = np.tile(start <= j0, n)
            _, out, rec = planner.rollout(actions[:, j0:j1], active)
            rows = np.flatnonzero(active)
            cost[rows] = less_rewards(cost[rows], out[:, rows, 0])
            res[rows, j0 * m : j1 * m] = rec[:, 1, rows].transpose(1, 0, 2).reshape(rows.size, -1)
        res /= (planner.a_ref * math.sqrt(m))[:, None]
        return cost.reshape(n, q), res.reshape(n, q, -1)

    def act(self, obs: np.ndarray) -> np.ndarray:
        if self.core is None:
            raise RuntimeError("preview-mpc plans in the env core: bind(core) before act")
        core = self.core
        if self.plan is None:
            self.plan = np.repeat(core.p_opt[:, None], self.h, axis=1)
        shifted = np.concatenate([self.plan[:, 1:], self.plan[:, -1:]], axis=1)
        run = self._gauss_newton if self.optimizer == "gauss-newton" else self._mppi
        self.plan = run(shifted)
        return self.plan[:, 0].copy()

    def _perturbations(self, k: int, sigma: float) -> np.ndarray:
        """``k`` random plan perturbations per plant (N x k x H) [Pa], from each plant's own generator."""
        return np.stack([g.normal(0.0, sigma, (k, self._interp.shape[0])) for g in self.rngs]) @ self._interp

    def _gauss_newton(self, center: np.ndarray) -> np.ndarray:
        """Levenberg-Marquardt rounds from ``center`` (N x H) [Pa abs]; the best plan evaluated."""
        core, n = self.core, self.core.n
        pa, pmax, p_opt = core.pa, core.pmax, core.p_opt
        basis = self._interp  # knots x H
        nk = basis.shape[0]
        best, best_cost = center, np.full(n, np.inf)
        for it in range(self.iterations):
            # the Jacobian of the residuals in the knots: forward differences, away from the nearer limit
            level = center @ basis.T / basis.sum(axis=1)  # each knot's mean pressure over its steps
            sign = np.where(level > 0.5 * (pa + pmax), -1.0, 1.0)  # N x knots
            probes = center[:, None, :] + (sign * self.fd_pa)[:, :, None] * basis[None]
            probes = np.clip(np.concatenate([center[:, None, :], probes], axis=1), pa, pmax)
            cost, res = self._jacobian_rollout(probes)
            better = cost[:, 0] < best_cost
            best = np.where(better[:, None], center, best)
            best_cost = np.where(better, cost[:, 0], best_cost)
            r0 = res[:, 0]
            jac = (res[:, 1:] - r0[:, None]) / (sign * self.fd_pa)[:, :, None]  # N x knots x samples
            jtj = jac @ jac.transpose(0, 2, 1)
            grad = np.einsum("nks,ns->nk", jac, r0)
            scale = np.maximum(np.trace(jtj, axis1=1, axis2=2) / nk, 1e-300)[:, None, None]
            eye = np.eye(nk)
            steps = np.stack(
                [-np.linalg.solve(jtj + (mu * scale + 1e-12 * scale) * eye, grad[..., None])[..., 0] for mu in DAMPING],
                axis=1,
            )  # N x damping x knots
            plans = np.empty((n, self.samples, self.h))
            plans[:, : len(DAMPING)] = center[:, None, :] + steps @ basis
            plans[:, len(DAMPING) :] = center[:, None, :] + self._perturbations(
                self.samples - len(DAMPING), self.sigma_pa * 0.5**it
            )
            if it == 0:  # the passive optimum is always a candidate
                plans[:, -1] = p_opt[:, None]
            cost, best, best_cost = self._score(np.clip(plans, pa, pmax), best, best_cost)
            center = best
        return best

    def _score(self, plans: np.ndarray, best: np.ndarray, best_cost: np.ndarray):
        """Roll ``plans`` (N x K x H) out; return their cost (N x K) and the best plan and its cost, each plant's
        ``best`` (N x H) kept where none of its plans beats ``best_cost``."""
        cost = self._rollout(plans)
        rows, j = np.arange(plans.shape[0]), np.argmin(cost, axis=1)
        better = cost[rows, j] < best_cost
        return cost, np.where(better[:, None], plans[rows, j], best), np.where(better, cost[rows, j], best_cost)

    def _mppi(self, center: np.ndarray) -> np.ndarray:
        """MPPI rounds from ``center`` (N x H) [Pa abs]; the best plan evaluated."""
        core, n = self.core, self.core.n
        pa, pmax, p_opt = core.pa, core.pmax, core.p_opt
        best, best_cost = center, np.full(n, np.inf)
        for it in range(self.iterations):
            plans = center[:, None, :] + self._perturbations(self.samples, self.sigma_pa * 0.5**it)
            plans[:, 0] = center
            if it == 0:  # the previous plan and the passive optimum are always candidates
                plans[:, 1] = p_opt[:, None]
            else:
                plans[:, 1] = best
            plans = np.clip(plans, pa, pmax)
            cost, best, best_cost = self._score(plans, best, best_cost)
            if self.temperature is None:
                center = best
            else:  # MPPI: the plans weighted by exp(-cost / lambda), lambda a fraction of the cost spread
                c0 = cost.min(axis=1, keepdims=True)
                lam = self.temperature * np.maximum(cost.mean(axis=1, keepdims=True) - c0, 1e-300)
                w = np.exp(-(cost - c0) / lam)
                center = np.einsum("nk,nkh->nh", w / w.sum(axis=1, keepdims=True), plans)
        return best
