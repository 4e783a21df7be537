"""Policies that set the NSS seat's PLA pressure: the baselines, the preview-MPC bound and trained agents.

A policy maps observations (N x 6, SI, the order of :data:`nss_gym.sim.OBS_FIELDS`)
to PLA pressure commands (N,) [Pa abs]. ``get_policy(name)`` builds one by name.
"""

from .base import POLICIES, ConstantPressurePolicy, Policy, controller_factory, get_policy
from .mpc import PreviewMPC

POLICIES[PreviewMPC.name] = PreviewMPC

__all__ = ["POLICIES", "ConstantPressurePolicy", "Policy", "PreviewMPC", "controller_factory", "get_policy"]
