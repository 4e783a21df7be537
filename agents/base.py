"""The policy interface and the constant-pressure baselines."""

from __future__ import annotations

from functools import lru_cache

import numpy as np

from nss_gym.isolator import optimum_pressure
from nss_gym.params import IsolatorParams
from nss_gym.pneumatics import air_spring_area
from nss_gym.sim import OBS_FIELDS, Plant, observation_array

PS0 = [name for name, _ in OBS_FIELDS].index("ps0_pa")


class Policy:
    """Maps observations (N x 6) to PLA pressure commands (N,) [Pa abs].

    ``dynamic = False`` tells the simulator the command never changes during a
    run, so it need not call :meth:`act` every control step.
    """

    name = "policy"
    dynamic = True
    control_hz = 50.0

    def reset(self) -> None:
        """Called at the start of every run (episode)."""

    def act(self, obs: np.ndarray) -> np.ndarray:
        raise NotImplementedError


class ConstantPressurePolicy(Policy):
    """A fixed pressure per plant, chosen from what the plant shows at rest."""

    dynamic = False

    def __init__(self, params: IsolatorParams | None = None):
        self.params = params or IsolatorParams()


class PassiveOptimum(ConstantPressurePolicy):
    """The paper's NSS: the optimum pressure (Eqs 14-15) for the passenger's mass.

    The mass is read off the levelled air-spring pressure, which the levelling
    valve sets to hold it: m = (P_s0 - P_a) A_s(0) / g.
    """

    name = "passive-optimum"

    def act(self, obs: np.ndarray) -> np.ndarray:
        p = self.params
        a0 = float(air_spring_area(0.0, p.air_spring))
        masses = (np.asarray(obs, dtype=float)[:, PS0] - p.ambient_pressure_pa) * a0 / p.gravity_m_s2
        return np.array([_optimum_pa(round(float(m), 9), p) for m in masses])


@lru_cache(maxsize=4096)
def _optimum_pa(mass_kg: float, params: IsolatorParams) -> float:
    return optimum_pressure(mass_kg, params).p0_pa


class NoNSS(ConstantPressurePolicy):
    """PLAs vented to ambient: the seat rides on its air spring alone."""

    name = "no-nss"

    def act(self, obs: np.ndarray) -> np.ndarray:
        return np.full(np.asarray(obs).shape[0], self.params.ambient_pressure_pa)


POLICIES = {cls.name: cls for cls in (PassiveOptimum, NoNSS)}


def get_policy(name: str, params: IsolatorParams | None = None) -> Policy:
    """Build a policy by name; an unknown name raises ValueError listing the valid ones."""
    if name not in POLICIES:
        raise ValueError(f"unknown policy {name!r}; valid: {', '.join(sorted(POLICIES))}")
    return POLICIES[name](params)


class _Controller:
    """Adapts a :class:`Policy` to the simulator's controller hook for one plant batch."""

    def __init__(self, policy: Policy, plant: Plant):
        self.policy = policy
        self.plant = plant
        self.dynamic = policy.dynamic
        self.control_every = max(1, round(plant.params.fs_hz / policy.control_hz))
        policy.reset()

    def initial_pressure_pa(self) -> np.ndarray:
        n = self.plant.batch.n
        rest = {name: np.zeros(n) for name, _ in OBS_FIELDS}
        rest["pla_pressure_pa"] = np.full(n, self.plant.params.isolator.ambient_pressure_pa)
        rest["ps0_pa"] = self.plant.batch.ps0_pa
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
