"""Policies that set the NSS seat's PLA pressure: baselines now, trained agents later.

A policy maps observations (N x 6, SI, the order of :data:`nss_gym.sim.OBS_FIELDS`)
to PLA pressure commands (N,) [Pa abs]. ``get_policy(name)`` builds one by name.
"""

from .base import POLICIES, ConstantPressurePolicy, Policy, controller_factory, get_policy

__all__ = ["POLICIES", "ConstantPressurePolicy", "Policy", "controller_factory", "get_policy"]
