"""Gymnasium environments of the NSS seat: the single env, its native vector twin, and an SB3 VecEnv."""

from .seat_env import NSSSeatEnv
from .vector import NSSSeatVectorEnv

__all__ = ["NSSSeatEnv", "NSSSeatSB3VecEnv", "NSSSeatVectorEnv"]


def __getattr__(name):  # SB3 (and torch) only when asked for
    if name == "NSSSeatSB3VecEnv":
        from .sb3 import NSSSeatSB3VecEnv

        return NSSSeatSB3VecEnv
    raise AttributeError(name)
