"""nss-gym: the pneumatic negative-stiffness seat of Palomares et al. (Actuators 2020, 9(4), 126).

Public API (pressures absolute; bar only in names ending ``_bar``)::

    nss_gym.optimum_pressure(mass_kg, params=None)            # Eqs 14-15
    nss_gym.static_pressure_bar(mass_kg, params=None)         # levelling, §3
    nss_gym.restoring_stiffness(zs_m, p0_bar, mass_kg, params=None)  # Eqs 12-13, N/m
"""

from .isolator import (
    OptimumNotConverged,
    OptimumResult,
    optimum_pressure,
    restoring_stiffness,
    static_pressure_bar,
)
from .params import AirSpringParams, EndStopParams, IsolatorParams, NSSGeometry, PLAParams

__version__ = "0.1.0"


def _register() -> None:
    from gymnasium.envs.registration import register, registry

    if "NSSSeat-v0" not in registry:
        register(
            id="NSSSeat-v0",
            entry_point="nss_gym.envs.seat_env:NSSSeatEnv",
            vector_entry_point="nss_gym.envs.vector:NSSSeatVectorEnv",
            # no registered step limit: the env truncates itself after episode_s * control_hz steps (1000 by
            # default), so gym.make, make_vec and the SB3 VecEnv give the same episode for the same arguments
            max_episode_steps=None,
        )


_register()

__all__ = [
    "AirSpringParams",
    "EndStopParams",
    "IsolatorParams",
    "NSSGeometry",
    "OptimumNotConverged",
    "OptimumResult",
    "PLAParams",
    "optimum_pressure",
    "restoring_stiffness",
    "static_pressure_bar",
]
