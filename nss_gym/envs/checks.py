"""The env's argument checks: real numbers, flags, choices and seeds by name and range, batch shapes, and the
memory a core will take, checked before it allocates. Each raises a ValueError naming the argument and its range."""

from __future__ import annotations

import math

import numpy as np

#: Memory a plant takes besides its road window [bytes] (state, filter, sensors, trace, per-plant values),
#: for the estimate a core checks before it allocates (its arrays, counted for 1024 plants: 2.7 kB; a passive
#: twin doubles it, as check_memory counts; rounded up for the road stream's kept states and Python objects).
PLANT_OVERHEAD_BYTES = 16_000


def real(name: str, value, lo: float, hi: float, *, unit: str = "", lo_open: bool = False, hi_open: bool = False):
    """``value`` as a float if it is a real number (Python or numpy; not a bool or a string) within the range
    ``lo .. hi`` (open at an end if asked); ValueError naming ``name`` and the range otherwise."""
    ok = isinstance(value, int | float | np.integer | np.floating) and not isinstance(value, bool | np.bool_)
    v = float(value) if ok else math.nan
    inside = math.isfinite(v) and (lo < v if lo_open else lo <= v) and (v < hi if hi_open else v <= hi)
    if not inside:
        rng = f"{'(' if lo_open else '['}{lo:g}, {hi:g}{')' if hi_open else ']'}{' ' + unit if unit else ''}"
        raise ValueError(f"{name} must be within {rng} (a real number), got {value!r}")
    return v


def flag(name: str, value) -> bool:
    """``value`` if it is a bool (Python or numpy): a truthy string or a number is not one."""
    if not isinstance(value, bool | np.bool_):
        raise ValueError(f"{name} must be a bool (True or False), got {value!r}")
    return bool(value)


def choice(name: str, value, valid: tuple) -> str:
    if not (isinstance(value, str) and value in valid):
        raise ValueError(f"{name} must be one of {valid}, got {value!r}")
    return value


def seed_value(name: str, value):
    """A seed: None, an integer >= 0 (Python or numpy, not a bool), or for ``road_seed`` a sequence of them
    (numpy's SeedSequence entropy, as train.py's held-out roads use)."""

    def one(x):
        return isinstance(x, int | np.integer) and not isinstance(x, bool | np.bool_) and x >= 0

    if value is None or one(value):
        return None if value is None else int(value)
    if name == "road_seed" and isinstance(value, tuple | list) and value and all(one(x) for x in value):
        return tuple(int(x) for x in value)
    what = "an integer >= 0 or a sequence of them" if name == "road_seed" else "None or an integer >= 0"
    raise ValueError(f"{name} must be {what}, got {value!r}")


def available_memory_bytes() -> int | None:
    """What the machine can still give a process [bytes] (Linux's MemAvailable), or None where unknown."""
    try:
        with open("/proc/meminfo") as fh:
            for line in fh:
                if line.startswith("MemAvailable:"):
                    return int(line.split()[1]) * 1024
    except (OSError, ValueError, IndexError):
        return None
    return None


def check_memory(n: int, road_len: int, *, twin: bool, ring_len: int = 0) -> int:
    """The memory [bytes] a core of ``n`` plants with road windows of ``road_len`` samples and rings of
    ``ring_len`` track samples will take (a twin shares the windows, its state doubles the rest); ValueError,
    before anything is allocated, if it is more than the machine has available."""
    need = n * (road_len * 4 * 8 + ring_len * 2 * 8 + PLANT_OVERHEAD_BYTES * (2 if twin else 1))
    avail = available_memory_bytes()
    if avail is not None and need > avail:
        raise ValueError(
            f"num_envs={n} needs about {need / 2**20:.0f} MB, more than the {avail / 2**20:.0f} MB this machine has "
            "available: use fewer envs or shorter episodes"
        )
    return need


def check_num_envs(num_envs) -> int:
    """A batch size: an integer (Python or numpy, not a bool) within [1, 65536]."""
    if (
        isinstance(num_envs, bool | np.bool_)
        or not isinstance(num_envs, int | np.integer)
        or not 1 <= num_envs <= 65536
    ):
        raise ValueError(f"num_envs must be an integer within [1, 65536], got {num_envs!r}")
    return int(num_envs)


def check_batch(actions, n: int) -> np.ndarray:
    """A vector env's action batch: real numbers of shape (n, 1) exactly (never reshaped), as float64."""
    raw = np.asarray(actions) if not isinstance(actions, str | bytes) else np.asarray(actions, dtype=object)
    if raw.dtype.kind not in "iuf":
        raise ValueError(f"actions must be real numbers of shape ({n}, 1), got {raw.dtype} {actions!r}")
    if raw.shape != (n, 1):
        raise ValueError(f"actions must be of shape ({n}, 1), one [-1, 1] number per sub-env, got shape {raw.shape}")
    return raw.astype(np.float64)
