"""The paper's numerical study (§4): the road grid of Table 2 and the bump grid of Table 3.

Both run on the batched core (:mod:`nss_gym.sim`): every cell's conventional
seat and its NSS seat ride the *same* road realisation (common random numbers),
so a % change compares seats, not roads. A controller (the agent under test)
sets the NSS seats' PLA pressure; the conventional seats ignore it.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass, field

import numpy as np

from . import comfort, road
from .sim import Plant, PlantParams, make_plant, simulate

#: Table 2 of the paper: (class, mass kg) -> (passive rms, NSS rms [m/s^2], change %).
PAPER_TABLE2 = {
    ("A", 60): (0.129, 0.116, -10.08),
    ("A", 75): (0.126, 0.113, -10.32),
    ("A", 90): (0.116, 0.103, -11.21),
    ("B", 60): (0.180, 0.159, -11.67),
    ("B", 75): (0.171, 0.148, -13.45),
    ("B", 90): (0.163, 0.139, -14.72),
    ("C", 60): (0.431, 0.355, -17.63),
    ("C", 75): (0.402, 0.323, -19.65),
    ("C", 90): (0.378, 0.296, -21.69),
    ("D", 60): (0.648, 0.522, -19.44),
    ("D", 75): (0.605, 0.479, -20.83),
    ("D", 90): (0.581, 0.450, -22.55),
}
#: Table 3 of the paper: (speed km/h, mass kg) -> (passive peak, NSS peak [m/s^2], change %).
PAPER_TABLE3 = {
    (30, 60): (2.915, 2.022, -30.63),
    (30, 75): (2.614, 1.794, -31.37),
    (30, 90): (2.368, 1.609, -32.05),
    (40, 60): (2.713, 1.848, -31.88),
    (40, 75): (2.419, 1.633, -32.49),
    (40, 90): (2.185, 1.459, -33.23),
    (50, 60): (2.459, 1.667, -32.21),
    (50, 75): (2.187, 1.469, -32.83),
    (50, 90): (1.971, 1.311, -33.49),
}
MASSES_KG = (60.0, 75.0, 90.0)
BUMP_SPEEDS_KMH = road.BUMP_SPEEDS_KMH  #: Table 3's speeds [km/h], defined beside the bump


@dataclass(frozen=True)
class StudyConfig:
    """How the study is run. Durations in s."""

    #: Simulated time per road cell [s]. Chosen: 60 s, long enough for a stable rms of the 0.5-80 Hz band.
    duration_s: float = 60.0
    #: Start-up stretch left out of the metrics [s] (the Wk filter's and the car's transients).
    discard_s: float = 5.0
    #: Road realisations per cell (mean and sd are reported).
    seeds: int = 1
    #: First seed; seed s of class c uses numpy's default_rng((base_seed, class index, s)).
    base_seed: int = 2020
    #: ISO 8608 amplitude factor per class within [0.5, 2] (see :mod:`nss_gym.road`); calibrated.
    road_scale: dict = field(default_factory=lambda: dict(road.PAPER_ROAD_SCALE))
    #: Which reading of Eq 17 the bump uses.
    bump_form: str = "literal"
    #: Simulated time per bump run [s]: the front wheels meet the bump at 0.5 s.
    bump_duration_s: float = 4.0
    #: Metric of Table 3: "unweighted" peak |z_p''| or "weighted" peak |a_w|.
    bump_metric: str = "unweighted"
    #: Speeds of Table 2 [km/h] per class (§4.1).
    speeds_kmh: dict = field(default_factory=lambda: dict(road.PAPER_SPEEDS_KMH))

    def __post_init__(self) -> None:
        if not (np.isfinite(self.duration_s) and self.discard_s + 1.0 <= self.duration_s <= 3600):
            raise ValueError(f"duration_s must be within [discard_s + 1, 3600] s, got {self.duration_s}")
        if not (isinstance(self.seeds, int) and 1 <= self.seeds <= 100):
            raise ValueError(f"seeds must be an integer within [1, 100], got {self.seeds!r}")
        if self.bump_form not in road.BUMP_FORMS:
            raise ValueError(f"bump_form must be one of {road.BUMP_FORMS}, got {self.bump_form!r}")
        if self.bump_metric not in ("unweighted", "weighted"):
            raise ValueError(f"bump_metric must be 'unweighted' or 'weighted', got {self.bump_metric!r}")


def rms_after(aw: np.ndarray, fs: float, discard_s: float) -> np.ndarray:
    """rms along the last axis of each row, leaving out the first ``discard_s`` [s]."""
    k0 = round(discard_s * fs)
    return np.sqrt(np.mean(aw[:, k0:] ** 2, axis=1))


def contact_onsets(stop: np.ndarray) -> np.ndarray:
    """Number of end-stop contacts per row of a boolean contact record (a contact at the first sample counts)."""
    stop = np.asarray(stop, dtype=bool)
    return np.sum(stop[:, 1:] & ~stop[:, :-1], axis=1) + stop[:, 0]


def road_grid(classes="ABCD", masses=MASSES_KG, seeds: int = 1):
    """Cells (class, mass, seed) of Table 2."""
    return [(c, m, s) for c in classes for m in masses for s in range(seeds)]


def run_road_study(
    controller_factory,
    config: StudyConfig | None = None,
    params: PlantParams | None = None,
    *,
    classes: str = "ABCD",
    masses=MASSES_KG,
    seats=("conventional", "nss"),
    progress=None,
) -> dict:
    """Simulate Table 2. ``controller_factory(plant)`` returns the controller of :func:`nss_gym.sim.simulate`
    (or None for constant pressures, with ``p0_pa`` from ``controller_factory.initial_pressure_pa(plant)``).

    Returns a dict of per-plant arrays: ``class``, ``mass_kg``, ``seed``, ``nss``, ``rms``
    [m/s^2], ``end_stop_hits`` (contact onsets), ``max_travel_m``, and the raw ``out``.
    """
    cfg = config or StudyConfig()
    p = params or PlantParams()
    cells = road_grid(classes, masses, cfg.seeds)
    kinds = [s == "nss" for s in seats]
    rows = [(c, m, s, k) for (c, m, s) in cells for k in kinds]
    # one road per (class, seed), shared by masses and seats; shorter roads at lower speeds share the grid
    road_keys = sorted({(c, s) for c, _, s in cells})
    roads = _roads(
        tuple((c, s, float(cfg.speeds_kmh[c]), float(cfg.road_scale.get(c, 1.0))) for c, s in road_keys),
        float(cfg.duration_s), float(p.fs_hz), float(p.car.wheelbase_m), cfg.base_seed,
    )  # fmt: skip
    index = np.array([road_keys.index((c, s)) for c, _, s, _ in rows])
    plant = make_plant([m for _, m, _, _ in rows], [k for *_, k in rows], p)
    out = _run(plant, roads, index, controller_factory, progress)
    aw = comfort.weight(out["seat_acc_m_s2"], p.fs_hz)
    k0 = round(cfg.discard_s * p.fs_hz)
    stop = out["end_stop"][:, k0:]
    return {
        "class": np.array([r[0] for r in rows]),
        "mass_kg": plant.batch.mass_kg,
        "seed": np.array([r[2] for r in rows]),
        "nss": plant.batch.nss,
        "rms": rms_after(aw, p.fs_hz, cfg.discard_s),
        "end_stop_hits": contact_onsets(stop),
        "max_travel_m": np.max(np.abs(out["zs_m"][:, k0:]), axis=1),
        "aw": aw,
        "out": out,
        "roads": roads,
        "road_keys": road_keys,
        "road_index": index,
    }


@functools.lru_cache(maxsize=2)
def _roads(keys: tuple, duration_s: float, fs_hz: float, wheelbase_m: float, base_seed: int) -> np.ndarray:
    """The road study's wheel inputs (R x T x 4) [m], one road per key (class, seed, speed [km/h], amplitude
    factor), read-only. The last two sets are kept: a study of the other seat on the same roads (eval.py's, and
    calibrate's NSS seat after its conventional seat at the same road scales) draws none again."""
    roads = np.stack(
        [
            road.random_road(
                c, v, duration_s, fs_hz, wheelbase_m, np.random.default_rng((base_seed, "ABCDEFGH".index(c), s)),
                constants=road.iso8608_constants(c, scale),
            )
            for c, s, v, scale in keys
        ]
    )  # fmt: skip
    roads.flags.writeable = False
    return roads


def run_bump_study(
    controller_factory,
    config: StudyConfig | None = None,
    params: PlantParams | None = None,
    *,
    speeds=BUMP_SPEEDS_KMH,
    masses=MASSES_KG,
    seats=("conventional", "nss"),
    progress=None,
) -> dict:
    """Simulate Table 3: peak seat acceleration over the Eq 17 bump. Returns per-plant arrays."""
    cfg = config or StudyConfig()
    p = params or PlantParams()
    kinds = [s == "nss" for s in seats]
    rows = [(v, m, k) for v in speeds for m in masses for k in kinds]
    roads = np.stack(
        [road.bump_road(v, cfg.bump_duration_s, p.fs_hz, p.car.wheelbase_m, form=cfg.bump_form) for v in speeds]
    )
    index = np.array([list(speeds).index(v) for v, _, _ in rows])
    plant = make_plant([m for _, m, _ in rows], [k for *_, k in rows], p)
    out = _run(plant, roads, index, controller_factory, progress)
    acc = out["seat_acc_m_s2"]
    sig = comfort.weight(acc, p.fs_hz) if cfg.bump_metric == "weighted" else acc
    return {
        "speed_kmh": np.array([r[0] for r in rows]),
        "mass_kg": plant.batch.mass_kg,
        "nss": plant.batch.nss,
        "peak": np.max(np.abs(sig), axis=1),
        "end_stop_hits": contact_onsets(out["end_stop"]),
        "out": out,
        "roads": roads,
        "road_index": index,
    }


def _run(plant: Plant, roads, index, controller_factory, progress):
    ctrl = controller_factory(plant)
    return simulate(
        roads,
        ctrl.initial_pressure_pa(),
        plant,
        road_index=index,
        controller=ctrl if ctrl.dynamic else None,
        control_every=ctrl.control_every,
        progress=progress,
    )
