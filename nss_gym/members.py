"""The plausible-plant ensemble's members, as data: reading ``nss_gym/data/plant_ensemble.json``.

The members are written by the calibration (``python -m nss_gym.ensemble``, which refits the plant on other
road realisations); this module only reads them, so that the env core can draw a member per episode without
loading the fitting code. Each member is ``{"seed_base", "params": {name: value}, "in_sample": {...}}``, its
params named as the calibration names them (the seat's three of :data:`SEAT_KEYS`, ``mount.x_m``,
``road_scale.A``..``D``, ``bump_form``). Member 0 is the nominal plant, the package's defaults.
"""

from __future__ import annotations

import json
from dataclasses import replace
from functools import lru_cache
from pathlib import Path

from .params import IsolatorParams, with_seat

ENSEMBLE_FILE = Path(__file__).parent / "data" / "plant_ensemble.json"
#: The seat parameters a member sets per plant, in :func:`nss_gym.params.with_seat`'s order (eps_s [N/m], guide
#: friction [N], eps_2 [m^2]): the names of the calibration's fitted seat values (``calibrate.NSS_FIT``).
SEAT_KEYS = ("air_spring.structural_damping_n_per_m", "guide_friction_n", "pla.friction_area_m2")


@lru_cache(maxsize=4)
def _load(path: str) -> tuple[dict, ...]:
    with open(path) as fh:
        data = json.load(fh)
    members = tuple(data["members"])
    if not members:
        raise ValueError(f"{path}: no ensemble members")
    return members


def members(path: Path | str | None = None) -> tuple[dict, ...]:
    """The ensemble's members (each {"seed_base", "params": {name: value}, "in_sample": {...}})."""
    return _load(str(path or ENSEMBLE_FILE))


def size(path: Path | str | None = None) -> int:
    return len(members(path))


def check_index(index, n: int | None = None) -> int:
    """Validate an ensemble member index: an integer within [0, n - 1]."""
    n = size() if n is None else n
    if isinstance(index, bool) or not isinstance(index, int) or not 0 <= index < n:
        raise ValueError(f"plant_index must be an integer within [0, {n - 1}] (the ensemble's members), got {index!r}")
    return index


def with_values(iso: IsolatorParams, values: dict) -> IsolatorParams:
    """``iso`` with a member's seat parameters (:data:`SEAT_KEYS`)."""
    return with_seat(iso, *(float(values[k]) for k in SEAT_KEYS))


def seat_values(index: int) -> tuple[float, float, float]:
    """(eps_s [N/m], guide friction [N], eps_2 [m^2]) of member ``index`` (:func:`nss_gym.params.with_seat`'s)."""
    return tuple(float(members()[check_index(index)]["params"][k]) for k in SEAT_KEYS)


def plant_values(index: int, iso: IsolatorParams, mount, path=None):
    """Member ``index``'s seat (an :class:`IsolatorParams`), seat position (``mount`` with its x_m), road scales
    {class: scale} and bump reading, for the simulator's and the study's parameters."""
    ms = members(path)
    check_index(index, len(ms))
    v = ms[index]["params"]
    scales = {c: float(v[f"road_scale.{c}"]) for c in "ABCD"}
    return with_values(iso, v), replace(mount, x_m=float(v["mount.x_m"])), scales, v["bump_form"]
