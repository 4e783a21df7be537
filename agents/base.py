"""The policy interface and the model-based baselines.

A policy maps sensor observations (N x 6 or more, the units of :data:`nss_gym.sim.OBS_FIELDS`: mm, m/s,
m/s^2, m/s^2, bar abs, bar abs) to PLA pressure commands (N,) [Pa abs]. The env's action is the same
command on its [-1, 1] scale (:meth:`nss_gym.envs.core.SeatCore.action_from_pressure`).
"""

from __future__ import annotations

import numpy as np

from nss_gym.isolator import optimum_pressure_pa, stiffness_derivatives, stiffness_per_pascal
from nss_gym.params import BAR, IsolatorParams
from nss_gym.pneumatics import air_spring_area
from nss_gym.sim import OBS_FIELDS, Plant, observation_array

_NAMES = [name for name, *_ in OBS_FIELDS]
ZS, ZS_DOT, PS0 = _NAMES.index("zs_mm"), _NAMES.index("zs_dot_m_s"), _NAMES.index("ps0_bar")


class Policy:
    """Maps observations (N x n_obs) to PLA pressure commands (N,) [Pa abs].

    ``dynamic = False`` tells a simulator the command never changes during a run, so it need not call
    :meth:`act` every control step. ``row_wise = True`` says each plant's command is computed from its own row
    alone, bit for bit whatever else is in the batch, so a study may be split into parts (``eval.py --ray``);
    a neural network's is not (torch's matrix products depend on the batch size).
    """

    name = "policy"
    dynamic = True
    row_wise = False
    control_hz = 50.0

    def reset(self) -> None:
        """Called at the start of every run (episode)."""

    def act(self, obs: np.ndarray) -> np.ndarray:
        raise NotImplementedError


def masses_from_obs(obs: np.ndarray, params: IsolatorParams) -> np.ndarray:
    """Passenger masses [kg] read off the levelled air-spring pressure: m = (P_s0 - P_a) A_s(0) / g."""
    a0 = float(air_spring_area(0.0, params.air_spring))
    ps0 = np.asarray(obs, dtype=float)[:, PS0] * BAR
    return (ps0 - params.ambient_pressure_pa) * a0 / params.gravity_m_s2


class ConstantPressurePolicy(Policy):
    """A fixed pressure per plant, chosen from what the plant shows at rest."""

    dynamic = False
    row_wise = True

    def __init__(self, params: IsolatorParams | None = None):
        self.params = params or IsolatorParams()


class PassiveOptimum(ConstantPressurePolicy):
    """The paper's NSS: the optimum pressure (Eqs 14-15) for the passenger's mass, held constant."""

    name = "passive-optimum"

    def act(self, obs: np.ndarray) -> np.ndarray:
        masses = masses_from_obs(obs, self.params)
        return np.array([optimum_pressure_pa(round(float(m), 9), self.params) for m in masses])


class NoNSS(ConstantPressurePolicy):
    """PLAs vented to ambient: the seat rides on its air spring alone."""

    name = "no-nss"

    def act(self, obs: np.ndarray) -> np.ndarray:
        return np.full(np.asarray(obs).shape[0], self.params.ambient_pressure_pa)


class ZeroStiffness(Policy):
    """Model-based: hold the overall stiffness k_r at the current travel at a small positive margin.

    k_r(z_s; P0) is affine in P0 (Eq 4), so the pressure that gives k_r = ``margin_n_per_m`` at a travel
    z_s is explicit. The valve needs ~``valve_time_constant_s`` to follow, so the command is the lower of
    the pressures for the current travel and for the travel predicted that long ahead (z_s + z_s' tau):
    when the pressure arrives the seat is not on negative stiffness. This is the paper's future-work idea
    of zero stiffness over a wider range of travel.
    """

    name = "zero-stiffness"
    row_wise = True

    def __init__(
        self,
        params: IsolatorParams | None = None,
        margin_n_per_m: float = 500.0,
        valve_time_constant_s: float = 0.05,
        max_pressure_bar: float = 8.0,
    ):
        self.params = params or IsolatorParams()
        if not margin_n_per_m > 0:
            raise ValueError(f"margin_n_per_m must be > 0, got {margin_n_per_m}")
        self.margin = float(margin_n_per_m)
        self.tau = float(valve_time_constant_s)
        self.pmax = float(max_pressure_bar) * BAR

    def pressure_for_margin(self, zs_m: np.ndarray, ps0_pa: np.ndarray) -> np.ndarray:
        p = self.params
        pa = p.ambient_pressure_pa
        k_at_pa = stiffness_derivatives(zs_m, pa, ps0_pa, p, order=0)[0]  # k_r with the PLAs vented
        dk_dp = stiffness_per_pascal(zs_m, 0, p)[0]  # dk_r/dP0 [N/m per Pa], < 0 where the NSS softens
        with np.errstate(divide="ignore", invalid="ignore"):
            target = pa + (self.margin - k_at_pa) / dk_dp
        target = np.where(dk_dp < 0, target, pa)  # where pressure would stiffen, vent
        return np.clip(target, pa, self.pmax)

    def act(self, obs: np.ndarray) -> np.ndarray:
        obs = np.asarray(obs, dtype=float)
        zs = obs[:, ZS] * 1e-3
        ahead = np.clip(zs + obs[:, ZS_DOT] * self.tau, -0.04, 0.04)
        ps0 = obs[:, PS0] * BAR
        return np.minimum(self.pressure_for_margin(zs, ps0), self.pressure_for_margin(ahead, ps0))


POLICIES = {cls.name: cls for cls in (PassiveOptimum, NoNSS, ZeroStiffness)}


def get_policy(name: str, params: IsolatorParams | None = None) -> Policy:
    """Build a policy by name; an unknown name raises ValueError listing the valid ones."""
    if name not in POLICIES:
        raise ValueError(f"unknown policy {name!r}; valid: {', '.join(sorted(POLICIES))}")
    return POLICIES[name](params)


class _Controller:
    """Adapts a :class:`Policy` to :func:`nss_gym.sim.simulate`'s controller hook for one plant batch."""

    def __init__(self, policy: Policy, plant: Plant):
        self.policy = policy
        self.plant = plant
        self.dynamic = policy.dynamic
        self.control_every = max(1, round(plant.params.fs_hz / policy.control_hz))
        policy.reset()

    def initial_pressure_pa(self) -> np.ndarray:
        n = self.plant.batch.n
        zeros = np.zeros(n)
        rest = {
            "zs_m": zeros,
            "zs_dot_m_s": zeros,
            "seat_acc_m_s2": zeros,
            "floor_acc_m_s2": zeros,
            "pla_pressure_pa": np.full(n, self.plant.params.isolator.ambient_pressure_pa),
            "ps0_pa": self.plant.batch.ps0_pa,
        }
        return self(rest)

    def __call__(self, out: dict) -> np.ndarray:
        iso = self.plant.params.isolator
        cmd = np.asarray(self.policy.act(observation_array(out)), dtype=float).reshape(self.plant.batch.n)
        if not np.all(np.isfinite(cmd)):
            raise ValueError(f"policy {self.policy.name!r} returned a non-finite pressure")
        return np.clip(cmd, iso.ambient_pressure_pa, iso.max_pla_pressure_pa)


def controller_factory(policy: Policy):
    """``factory(plant) -> controller`` for :func:`nss_gym.study.run_road_study` and friends."""
    return lambda plant: _Controller(policy, plant)
