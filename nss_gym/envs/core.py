"""The environment's batched core: N seats on N cars, stepped at the control rate.

Physics is :mod:`nss_gym.sim` (one model definition); this module adds what an
episode needs around it: scenario draws, the episode's road, the PLA valve,
the streaming Wk filter, observations and rewards. The single env, the
Gymnasium vector env and the SB3 VecEnv are thin shells over :class:`SeatCore`,
so the three cannot drift apart.

Each plant draws from its own ``numpy.random.Generator``, so plant i of a
vector env seeded ``s`` follows exactly the single env seeded ``s + i``.
"""

from __future__ import annotations

import copy
import math
from dataclasses import dataclass

import numpy as np

from .. import comfort, kernel, members, road
from ..isolator import levelling_pressure_pa, optimum_pressure_pa
from ..params import BAR, seat_values
from ..sim import (
    OBS_FIELDS,
    Batch,
    Plant,
    PlantParams,
    derivatives,
    seat_travel,
    sensor_observation,
    static_state,
    step,
)
from ..vehicle import build_car

#: Speeds [km/h] of the scenarios per class: the paper's for A-D (§4.1); chosen for E-H
#: (rough roads are driven slowly), each drawn within +-``speed_jitter``.
CLASS_SPEEDS_KMH = {**road.PAPER_SPEEDS_KMH, "E": 50.0, "F": 40.0, "G": 30.0, "H": 20.0}
#: Fastest speed per class the env drives [km/h] (the ``speed_kmh`` reset option is refused above it): 200 on
#: A-D, twice the class's speed above on E-H. Chosen, measured with benchmarks/option_limits.py: at these
#: speeds, with bumps, at 40 and 150 kg, under any pressure, no plant fails (the seat's peak acceleration stays
#: below a quarter of the observation bound; none fails at 1.5 times them either), while class H at 200 km/h
#: drives the seat past the bound in 32 of 96 runs (the plant "fails").
MAX_SPEED_KMH = {c: (200.0 if c in "ABCD" else 2.0 * CLASS_SPEEDS_KMH[c]) for c in road.CLASSES}

WEIGHTED_FIELD = ("aw_m_s2", "m/s^2", "Wk-weighted seat acceleration (streaming ISO 2631-1 filter)")
#: Observation bounds, far beyond what the plant reaches (+-40 mm travel, ~5 g): leaving them is a physical
#: failure of the plant (it ends the episode as ``terminated``).
OBS_HIGH = (200.0, 20.0, 1000.0, 1000.0, 12.0, 12.0)
OBS_LOW = (-200.0, -20.0, -1000.0, -1000.0, 0.0, 0.0)
AW_BOUND = 1000.0
#: Reward of the step on which the plant fails (never reached with the default parameters).
FAILURE_REWARD = -100.0
#: Sensor-noise standard deviations, in the observation's units, when ``sensor_noise=True``.
#: Chosen: an LVDT's 0.05 mm, accelerometers' 0.02 m/s^2, pressure transducers' 0.01 bar.
NOISE_STD = (0.05, 0.005, 0.02, 0.02, 0.01, 0.01)
ACTION_MODES = ("absolute", "residual")
REWARD_BASELINES = ("none", "passive")
#: a_ref per road class for ``reward_per_road=True`` [m/s^2]: the passive optimum's Wk rms on the class at its
#: speed, A-D as measured by ``python eval.py --policy passive-optimum`` (mean of 60/75/90 kg, 3 seeds);
#: E-H chosen: doubled per class (ISO 8608 quadruples G_d) and scaled by sqrt(speed / 70 km/h).
ROAD_REFERENCE_M_S2 = {
    "A": 0.111,
    "B": 0.166,
    "C": 0.315,
    "D": 0.459,
    **{c: 0.459 * 2.0 ** (k + 1) * math.sqrt(CLASS_SPEEDS_KMH[c] / 70.0) for k, c in enumerate("EFGH")},
}
OPTION_KEYS = (
    "road_class", "speed_kmh", "mass_kg", "bump", "road_seed", "bump_at_s", "flat_road", "plant_index",
    "valve_time_constant_s",
)  # fmt: skip
#: Road samples each plant keeps (its road window) [samples] when the whole roads would not fit
#: :data:`ROAD_BUDGET_BYTES`: the road is then generated as the plant drives (:class:`nss_gym.road.RoadStream`),
#: a window at a time, so memory per plant is bounded whatever ``episode_s`` (1024 samples x 4 wheels: 32 kB).
#: Chosen: ~1 s of road, moved on every ~50 control steps.
ROAD_WINDOW = 1024
#: A core holds its plants' whole roads, drawn at reset (the fastest to step), while they take at most this
#: much memory [bytes]; beyond, road windows (chosen: 64 MB, 64 plants' 20 s roads hold 41 MB; 1024 need 655 MB).
ROAD_BUDGET_BYTES = 64 * 2**20
#: Cores of at most this many plants keep each plant's current noise block of road (64 kB a plant), so that
#: moving a window regenerates nothing; larger ones regenerate the pieces a window needs (chosen: 64 plants
#: keep 4 MB; 1024 would keep 64 MB).
CACHE_BLOCKS_UP_TO = 64
#: Memory a plant takes besides its road window [bytes] (state, filter, sensors, trace, per-plant values),
#: for the estimate a core checks before it allocates (its arrays, counted for 1024 plants: 2.7 kB; a passive
#: twin doubles it, as check_memory counts; rounded up for the road stream's kept states and Python objects).
PLANT_OVERHEAD_BYTES = 16_000
#: Longest valve time constant the env takes [s] (a valve this slow no longer follows a 0.5 Hz seat motion).
MAX_VALVE_TIME_CONSTANT_S = 2.0
#: What ``plant`` names: the nominal calibrated plant, or a member of the plausible-plant ensemble per episode.
PLANT_SETS = ("nominal", "ensemble")


#: Largest penalty weight the env takes [-]: a step's comfort reward is of order 1, so a weight of 1000 already
#: outweighs any comfort; beyond it the reward only loses precision (chosen).
MAX_PENALTY = 1000.0
#: Range of the comfort reference a_ref [m/s^2]: ISO 2631-1 Annex C's comfort scale spans 0.315 ("not
#: uncomfortable") to 2 ("extremely uncomfortable"); a tenth of the first to five times the last (chosen).
REFERENCE_RANGE_M_S2 = (0.03, 10.0)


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


def check_memory(n: int, road_len: int, *, twin: bool) -> int:
    """The memory [bytes] a core of ``n`` plants with road windows of ``road_len`` samples will take (a twin
    shares the windows, its state doubles the rest); ValueError, before anything is allocated, if it is more
    than the machine has available."""
    need = n * (road_len * 4 * 8 + PLANT_OVERHEAD_BYTES * (2 if twin else 1))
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


@dataclass(frozen=True)
class EnvConfig:
    """Constructor arguments of the environments (see :class:`nss_gym.envs.NSSSeatEnv`)."""

    road_classes: str = "ABCD"
    speed_jitter: float = 0.1
    mass_range_kg: tuple[float, float] = (60.0, 90.0)
    bump_probability: float = 0.0
    episode_s: float = 20.0
    control_hz: float = 50.0
    valve_time_constant_s: float = 0.05
    #: relative spread of the valve's time constant: each episode's is drawn uniformly within +-this of nominal
    valve_jitter: float = 0.0
    max_pressure_bar: float = 8.0
    reward_reference_m_s2: float = 0.315
    reward_per_road: bool = False
    reward_baseline: str = "none"
    end_stop_penalty: float = 1.0
    travel_penalty: float = 0.0
    travel_soft_limit_mm: float = 30.0
    peak_penalty: float = 0.0
    sensor_noise: bool = False
    weighted_obs: bool = False
    action_mode: str = "absolute"
    residual_range_bar: float = 2.0
    guard: bool = False
    guard_travel_mm: float = 35.0
    guard_horizon_s: float = 0.1
    guard_stiffen_bar: float = 2.0
    guard_shock_m_s2: float = 2.0
    #: "nominal", "ensemble" (see :data:`PLANT_SETS`), or a PlantParams (then "nominal" with those parameters)
    plant: PlantParams | str = "nominal"
    backend: str = "auto"
    #: ISO 8608 amplitude factor per road class within [0.5, 2]; classes it leaves out (and None) keep the
    #: calibrated ``road.PAPER_ROAD_SCALE``
    road_scale: dict | None = None
    #: Set from ``plant``: "nominal" or "ensemble" (kept through ``dataclasses.replace``).
    plant_set: str = "nominal"

    def __post_init__(self) -> None:
        if isinstance(self.plant, str):
            if self.plant not in PLANT_SETS:
                raise ValueError(f"plant must be one of {PLANT_SETS} or a PlantParams, got {self.plant!r}")
            object.__setattr__(self, "plant_set", self.plant)
            object.__setattr__(self, "plant", PlantParams())
        elif not isinstance(self.plant, PlantParams):
            raise ValueError(f"plant must be one of {PLANT_SETS} or a PlantParams, got {type(self.plant).__name__}")
        if self.plant_set not in PLANT_SETS:
            raise ValueError(f"plant_set must be one of {PLANT_SETS}, got {self.plant_set!r}")
        set_ = object.__setattr__  # normalise what passed (numpy scalars to floats) on the frozen instance
        if self.road_scale is not None:
            rs = self.road_scale
            if not isinstance(rs, dict) or not all(
                c in road.CLASSES
                and len(c) == 1
                and isinstance(v, int | float | np.floating)
                and not isinstance(v, bool)
                and 0.5 <= v <= 2.0
                for c, v in rs.items()
            ):
                raise ValueError(f"road_scale must map road classes (A-H) to factors within [0.5, 2], got {rs!r}")
        iso = self.plant.isolator
        cls = self.road_classes
        if not (isinstance(cls, str) and cls and all(c in road.CLASSES for c in cls)):
            raise ValueError(f"road_classes must be letters from {road.CLASSES} (ISO 8608), got {cls!r}")
        set_(self, "speed_jitter", real("speed_jitter", self.speed_jitter, 0.0, 0.5))
        mlo, mhi = iso.mass_range_kg
        mr = self.mass_range_kg
        if not (isinstance(mr, tuple | list) and len(mr) == 2):
            raise ValueError(f"mass_range_kg must be (min, max) within [{mlo:g}, {mhi:g}] kg, got {mr!r}")
        lo = real("mass_range_kg[0]", mr[0], mlo, mhi, unit="kg")
        hi = real("mass_range_kg[1]", mr[1], lo, mhi, unit="kg")
        set_(self, "mass_range_kg", (lo, hi))
        set_(self, "bump_probability", real("bump_probability", self.bump_probability, 0.0, 1.0))
        set_(self, "episode_s", real("episode_s", self.episode_s, 6.0, 600.0, unit="s"))
        hz = real("control_hz", self.control_hz, 1.0, 500.0, unit="Hz")
        ratio = self.plant.fs_hz / hz
        if not (1.0 <= ratio and abs(ratio - round(ratio)) < 1e-9):
            raise ValueError(
                f"control_hz must be within [1, 500] Hz and divide the plant rate {self.plant.fs_hz:g} Hz, "
                f"got {self.control_hz}"
            )
        set_(self, "control_hz", hz)
        tau = check_valve_time_constant(self.valve_time_constant_s)
        set_(self, "valve_time_constant_s", tau)
        j = real("valve_jitter", self.valve_jitter, 0.0, 0.9)
        if tau * (1.0 + j) > MAX_VALVE_TIME_CONSTANT_S:
            raise ValueError(
                f"valve_jitter must be within [0, 0.9] with valve_time_constant_s * (1 + valve_jitter) <= "
                f"{MAX_VALVE_TIME_CONSTANT_S:g} s, got {j!r}"
            )
        set_(self, "valve_jitter", j)
        pa, pmax = iso.ambient_pressure_pa / BAR, iso.max_pla_pressure_pa / BAR
        set_(self, "max_pressure_bar", real("max_pressure_bar", self.max_pressure_bar, pa + 0.5, pmax, unit="bar abs"))
        lim_mm = 1e3 * self.plant.isolator.end_stop.travel_limit_m
        for name in ("end_stop_penalty", "travel_penalty", "peak_penalty"):
            set_(self, name, real(name, getattr(self, name), 0.0, MAX_PENALTY))
        soft = real("travel_soft_limit_mm", self.travel_soft_limit_mm, 0.0, lim_mm, unit="mm (the end stops)",
                    lo_open=True, hi_open=True)  # fmt: skip
        set_(self, "travel_soft_limit_mm", soft)
        a_lo, a_hi = REFERENCE_RANGE_M_S2
        set_(
            self,
            "reward_reference_m_s2",
            real("reward_reference_m_s2", self.reward_reference_m_s2, a_lo, a_hi, unit="m/s^2"),
        )
        choice("reward_baseline", self.reward_baseline, REWARD_BASELINES)
        if self.peak_penalty > 0 and self.reward_baseline != "passive":
            raise ValueError("peak_penalty > 0 needs reward_baseline='passive' (it penalises peaks above the twin's)")
        for name in ("reward_per_road", "sensor_noise", "weighted_obs", "guard"):
            set_(self, name, flag(name, getattr(self, name)))
        choice("action_mode", self.action_mode, ACTION_MODES)
        set_(self, "residual_range_bar", real("residual_range_bar", self.residual_range_bar, 0.05, 10.0, unit="bar"))
        if self.guard and self.action_mode != "residual":
            raise ValueError("guard=True needs action_mode='residual' (it acts about the fixed optimum)")
        set_(
            self, "guard_travel_mm", real("guard_travel_mm", self.guard_travel_mm, 0.0, lim_mm, unit="mm", lo_open=True)
        )
        set_(self, "guard_horizon_s", real("guard_horizon_s", self.guard_horizon_s, 0.0, 1.0, unit="s"))
        set_(self, "guard_stiffen_bar", real("guard_stiffen_bar", self.guard_stiffen_bar, 0.0, 10.0, unit="bar"))
        set_(
            self,
            "guard_shock_m_s2",
            real("guard_shock_m_s2", self.guard_shock_m_s2, 0.0, 100.0, unit="m/s^2", lo_open=True),
        )
        choice("backend", self.backend, ("auto", "numba", "numpy"))
        if self.backend == "numba" and not kernel.HAVE_NUMBA:  # (NUMBA_DISABLE_JIT: it runs, as Python)
            raise ValueError("backend='numba' needs numba installed (pip install numba)")
        if self.plant.substeps != 1:
            raise ValueError(
                f"the env integrates one RK4 step per plant sample: plant.substeps must be 1, got {self.plant.substeps}"
            )

    @property
    def samples_per_step(self) -> int:
        return round(self.plant.fs_hz / self.control_hz)

    @property
    def max_episode_steps(self) -> int:
        return round(self.episode_s * self.control_hz)

    @property
    def obs_dim(self) -> int:
        return len(OBS_FIELDS) + (1 if self.weighted_obs else 0)

    def obs_bounds(self) -> tuple[np.ndarray, np.ndarray]:
        extra = 1 if self.weighted_obs else 0
        lo = np.array(OBS_LOW + (-AW_BOUND,) * extra, dtype=np.float32)
        hi = np.array(OBS_HIGH + (AW_BOUND,) * extra, dtype=np.float32)
        return lo, hi


def check_options(options: dict | None, cfg: EnvConfig) -> dict:
    """Validate ``reset(options=...)``; unknown keys or out-of-range values raise ValueError."""
    if options is None:
        return {}
    if not isinstance(options, dict):
        raise ValueError(f"options must be a dict, got {type(options).__name__}")
    unknown = set(options) - set(OPTION_KEYS)
    if unknown:
        raise ValueError(f"unknown reset options {sorted(unknown)}; valid: {', '.join(OPTION_KEYS)}")
    out = dict(options)
    if "road_class" in out:
        c = out["road_class"]
        if not (isinstance(c, str) and len(c) == 1 and c in road.CLASSES):
            raise ValueError(f"road_class must be one of {', '.join(road.CLASSES)} (ISO 8608), got {c!r}")
    if "speed_kmh" in out:
        classes = out.get("road_class") or cfg.road_classes
        cap = min(MAX_SPEED_KMH[c] for c in classes)
        out["speed_kmh"] = real("speed_kmh", out["speed_kmh"], 1.0, 200.0, unit="km/h")
        if out["speed_kmh"] > cap:
            worst = min(classes, key=MAX_SPEED_KMH.get)
            raise ValueError(
                f"speed_kmh must be within [1, {cap:g}] km/h on road class {worst} (the fastest the env drives it, "
                f"see MAX_SPEED_KMH), got {out['speed_kmh']:g}"
            )
    if "mass_kg" in out:
        lo, hi = cfg.plant.isolator.mass_range_kg
        out["mass_kg"] = real("mass_kg", out["mass_kg"], lo, hi, unit="kg")
    for key in ("bump", "flat_road"):
        if key in out:
            out[key] = flag(key, out[key])
    if "road_seed" in out:
        out["road_seed"] = seed_value("road_seed", out["road_seed"])
    if "plant_index" in out:
        if cfg.plant_set != "ensemble":
            raise ValueError("plant_index needs the plant ensemble (plant='ensemble')")
        i = out["plant_index"]
        out["plant_index"] = members.check_index(int(i) if isinstance(i, np.integer) else i)
    if "valve_time_constant_s" in out:
        out["valve_time_constant_s"] = check_valve_time_constant(out["valve_time_constant_s"])
    if "bump_at_s" in out:
        if out.get("bump") is False:
            raise ValueError("bump_at_s places a bump: it contradicts bump=False")
        out["bump_at_s"] = real("bump_at_s", out["bump_at_s"], 0.0, cfg.episode_s - 1.0, unit="s")
        out["bump"] = True
    if out.get("flat_road") and out.get("road_seed") is not None:
        raise ValueError("road_seed draws the road's roughness: it contradicts flat_road=True")
    return out


def check_valve_time_constant(tau) -> float:
    """A valve time constant [s] (the constructor argument or the reset option) as a float; ValueError otherwise."""
    return real("valve_time_constant_s", tau, 0.0, MAX_VALVE_TIME_CONSTANT_S, unit="s", lo_open=True)


def valve_alpha(time_constant_s: float, dt_s: float) -> float:
    """The PLA valve, a first-order lag of ``time_constant_s``, over one plant sample ``dt_s``: the exact
    discrete gain 1 - exp(-dt / tau) of p += alpha (p_cmd - p) [-]. (Chosen: the paper gives no valve model;
    proportional pressure valves answer in 50-100 ms.)"""
    return 1.0 - math.exp(-dt_s / time_constant_s)


class SeatCore:
    """N NSS seats, each with its own scenario, road, valve and Wk filter.

    Two backends step it, held equal by ``tests/test_kernel.py``: the readable numpy reference
    (:meth:`_advance_numpy`, on :func:`nss_gym.sim.step`) and its compiled twin
    (:func:`nss_gym.kernel.env_step_serial`), which does the command, the plant, the observation and the reward
    in one call.
    """

    def __init__(
        self, n: int, cfg: EnvConfig, *, eager_optimum: bool = False, road_window: int | str | None = "auto",
        threaded: bool | None = None, _roads=None,
    ):  # fmt: skip
        """``threaded``: step the plants with the multi-threaded kernel (None: from ``kernel.PARALLEL_FROM``
        plants on; a planner that steps a few dozen plants for many steps gains from it)."""
        if threaded is not None:
            flag("threaded", threaded)
        self.n, self.cfg = int(n), cfg
        n_samples = cfg.max_episode_steps * cfg.samples_per_step + 1
        if road_window == "auto":  # whole roads while they fit the budget, windows beyond
            road_window = None if self.n * n_samples * 4 * 8 <= ROAD_BUDGET_BYTES else ROAD_WINDOW
        #: samples of road each plant holds: the episode's, or a window of it moved on as the plant drives
        self.road_len = n_samples if road_window is None else min(n_samples, max(int(road_window), 64))
        check_memory(self.n, self.road_len, twin=cfg.reward_baseline == "passive")
        p = cfg.plant
        iso = p.isolator
        self.pa = iso.ambient_pressure_pa
        self.pmax = cfg.max_pressure_bar * BAR
        self.residual_range_pa = cfg.residual_range_bar * BAR
        #: per plant (rows of kernel.PLANT_ROWS): mass, ps0, _p_opt, a_ref, pressure and aw are views of its rows
        self._plant_values = np.zeros((len(kernel.PLANT_ROWS), self.n))
        self._plant_values[kernel.PLANT_ROWS.index("nss")] = 1.0  # every seat of the env is an NSS seat
        self._plant_values[kernel.SEAT_ROWS] = np.array(seat_values(iso))[:, None]  # the nominal seat's
        self._plant_values[kernel.P_ALPHA] = valve_alpha(cfg.valve_time_constant_s, p.dt_s)  # the nominal valve's
        self._recorded = np.zeros((2, self.n, cfg.samples_per_step))  # ``samples``: views of it
        self._car = build_car(p.car, p.mount)
        self._link_views()
        self.mass[:] = 75.0  # [kg]
        self.ps0[:] = levelling_pressure_pa(75.0, iso)  # the levelled air-spring pressure [Pa abs]
        #: the passive optimum per plant [Pa abs]: solved at reset where the step needs it (residual actions, the
        #: passive twin), else on first use of :attr:`p_opt` (a Newton solve per new mass, Eqs 14-15)
        self._p_opt[:] = optimum_pressure_pa(75.0, iso)
        self._p_opt_stale = np.zeros(self.n, dtype=bool)
        self._eager_optimum = eager_optimum or cfg.action_mode == "residual"
        self.a_ref[:] = cfg.reward_reference_m_s2  # the reward's a_ref per plant [m/s^2]
        self.n_samples = n_samples
        #: each plant's road window (N x road_len x 4) [m]: samples road_base .. road_base + road_len of its episode
        self.roads = np.zeros((self.n, self.road_len, 4)) if _roads is None else _roads
        self.streams: list[road.RoadStream | None] = [None] * self.n
        #: the control step at which each plant's window must move on (never, for a core holding whole roads)
        self._refill_at = np.full(self.n, np.iinfo(np.int64).max)
        self._calm = 0  # calls of _move_windows left before it must look (each moves a plant one step at most)
        self.x = np.zeros((self.n, 16))
        self.pressure[:] = self.pa  # [Pa abs]
        self.filter = comfort.StreamingFilter(self.n, p.fs_hz)
        self.steps = np.zeros(self.n, dtype=np.int64)
        self.scenario = [dict() for _ in range(self.n)]
        self.rngs: list[np.random.Generator | None] = [None] * self.n
        self._rows = np.arange(self.n)
        self._all = np.ones(self.n, dtype=bool)
        self._sensors = np.zeros((self.n, cfg.obs_dim), dtype=np.float32)  # the last observation of each plant
        self._no_noise = np.zeros((self.n, cfg.obs_dim))
        self._no_twin = np.zeros((2, self.n))
        #: ``reward_baseline="passive"``: the same plants on the same roads at the fixed optimum pressure
        self.twin = None
        if cfg.reward_baseline == "passive":
            from dataclasses import replace

            self.twin = SeatCore(  # on the same road windows (the same array): this core moves them for both
                self.n,
                replace(cfg, reward_baseline="none", peak_penalty=0.0, sensor_noise=False, guard=False),
                eager_optimum=True,
                road_window=road_window,
                _roads=self.roads,
            )
        self.use_kernel = cfg.backend == "numba" or (cfg.backend == "auto" and kernel.jit_enabled())
        self._packed = kernel.pack(self.plant)
        lim = iso.end_stop.travel_limit_m
        cfg_values = {
            "residual": cfg.action_mode == "residual", "pa": self.pa, "pmax": self.pmax,
            "residual_range_pa": self.residual_range_pa, "guard": cfg.guard, "guard_travel_mm": cfg.guard_travel_mm,
            "guard_horizon_s": cfg.guard_horizon_s, "guard_stiffen_pa": cfg.guard_stiffen_bar * BAR,
            "guard_shock_m_s2": cfg.guard_shock_m_s2, "end_stop_penalty": cfg.end_stop_penalty,
            "travel_penalty": cfg.travel_penalty, "soft_limit_m": 1e-3 * cfg.travel_soft_limit_mm, "limit_m": lim,
            "peak_penalty": cfg.peak_penalty, "twin": self.twin is not None,
            "max_steps": cfg.max_episode_steps, "failure_reward": FAILURE_REWARD,
        }  # fmt: skip
        self._obs_lo, self._obs_hi = cfg.obs_bounds()  # fixed for the env's life: not rebuilt every step
        self._trace = np.zeros((self.n, 250))  # ring buffer: the last 250 steps of a_w, for rendering
        self._trace_pos = 0
        #: When True, ``step`` keeps the step's per-sample seat acceleration and a_w in ``samples``.
        self.record = False
        self._out_shape = (self.n, len(kernel.OUT_FIELDS))
        self._obs_shape = (self.n, cfg.obs_dim)
        if self.use_kernel:  # the kernel's arguments that stay the same arrays for the core's life (in place)
            consts = kernel.env_constants(
                self._packed,
                np.array([float(cfg_values[k]) for k in kernel.CFG_FIELDS]),
                self.filter.sos,
                self._obs_lo,
                self._obs_hi,
            )
            k = kernel.compiled()
            threaded = self.n >= kernel.PARALLEL_FROM if threaded is None else bool(threaded)
            fn = k.env_step_parallel if threaded else k.env_step_serial
            fixed = (self.x, self.roads, self.steps, self.filter.state, self._plant_values, self._sensors, self._trace,
                     self._recorded, consts)  # fmt: skip
            self._kernel_call = (fn, fixed)

    _VIEWS = ("mass", "ps0", "_p_opt", "a_ref", "pressure", "aw", "seat", "valve_alpha", "episode_peak", "peak_excess",
              "road_base", "samples", "plant")  # fmt: skip

    def _link_views(self) -> None:
        """The per-plant attributes as views of the arrays the kernel reads, and the plant over them (at
        construction, and again after unpickling or deepcopy, which do not keep views views)."""
        self.mass, self.ps0, self._p_opt, self.a_ref, self.pressure, self.aw = self._plant_values[: kernel.P_NSS]
        #: each plant's seat parameters (3 x N, :func:`nss_gym.params.with_seat`): an ensemble member's, or nominal
        self.seat = self._plant_values[kernel.SEAT_ROWS]
        #: each plant's valve lag per plant sample, 1 - exp(-dt / tau), tau its episode's valve time constant
        self.valve_alpha = self._plant_values[kernel.P_ALPHA]
        #: each plant's peak |z_p''| of the episode so far, and its excess over the passive twin's [m/s^2]
        self.episode_peak, self.peak_excess = self._plant_values[kernel.P_PEAK], self._plant_values[kernel.P_EXCESS]
        #: the episode's road sample in row 0 of each plant's road window
        self.road_base = self._plant_values[kernel.P_BASE]
        self.samples = {"seat_acc_m_s2": self._recorded[0], "aw_m_s2": self._recorded[1]}
        nss = np.ones(self.n, dtype=bool)
        batch = Batch(self.mass, nss, self.ps0, seat=self.seat)
        self.plant = Plant(params=self.cfg.plant, batch=batch, car=self._car)

    def __getstate__(self) -> dict:
        return {k: v for k, v in self.__dict__.items() if k not in self._VIEWS}

    def __setstate__(self, state: dict) -> None:
        self.__dict__.update(state)
        self._link_views()

    @property
    def p_opt(self) -> np.ndarray:
        """The passive optimum PLA pressure for each plant's passenger (Eqs 14-15) [Pa abs]."""
        if self._p_opt_stale.any():
            for i in np.flatnonzero(self._p_opt_stale):
                self._p_opt[i] = optimum_pressure_pa(float(self.mass[i]), self.cfg.plant.isolator)
            self._p_opt_stale[:] = False
        return self._p_opt

    # --- scenarios -----------------------------------------------------------------
    def draw_scenario(self, rng: np.random.Generator, options: dict) -> dict:
        cfg = self.cfg
        c = options.get("road_class") or cfg.road_classes[int(rng.integers(len(cfg.road_classes)))]
        v = options.get("speed_kmh")
        if v is None:
            v = CLASS_SPEEDS_KMH[c] * float(rng.uniform(1 - cfg.speed_jitter, 1 + cfg.speed_jitter))
        m = options.get("mass_kg")
        if m is None:
            m = float(rng.uniform(*cfg.mass_range_kg))
        bump = options.get("bump")
        if bump is None:
            bump = bool(rng.random() < cfg.bump_probability)
        road_seed = options.get("road_seed")
        if road_seed is None:
            road_seed = int(rng.integers(2**63 - 1))
        bump_at = options.get("bump_at_s")
        if bump and bump_at is None:
            bump_at = float(rng.uniform(2.0, cfg.episode_s - 3.0))
        member = options.get("plant_index")
        if cfg.plant_set == "ensemble" and member is None:
            member = int(rng.integers(members.size()))
        tau = options.get("valve_time_constant_s")
        if tau is None:  # drawn only with a spread, so that runs without one keep their generator's sequence
            j = cfg.valve_jitter
            tau = cfg.valve_time_constant_s * (float(rng.uniform(1 - j, 1 + j)) if j > 0 else 1.0)
        return {
            "plant_index": member,
            "valve_time_constant_s": float(tau),
            "road_class": c,
            "speed_kmh": float(v),
            "mass_kg": float(m),
            "bump": bool(bump),
            "road_seed": road_seed,
            "bump_at_s": bump_at,
            "flat_road": bool(options.get("flat_road", False)),
        }

    def road_stream(self, sc: dict) -> road.RoadStream:
        """Scenario ``sc``'s road as a stream: the ISO 8608 profile of its seed (or flat), plus its bump."""
        cfg, p = self.cfg, self.cfg.plant
        c = sc["road_class"]
        consts = road.iso8608_constants(c, {**road.PAPER_ROAD_SCALE, **(cfg.road_scale or {})}.get(c, 1.0))
        return road.RoadStream(
            c, sc["speed_kmh"], self.n_samples, p.fs_hz, p.car.wheelbase_m, np.random.default_rng(sc["road_seed"]),
            constants=consts, flat=sc["flat_road"], bump_at_s=sc["bump_at_s"] if sc["bump"] else None,
            cache_blocks=self.n <= CACHE_BLOCKS_UP_TO,
        )  # fmt: skip

    def make_road(self, sc: dict) -> np.ndarray:
        """Scenario ``sc``'s whole road (n_samples x 4) [m] at once (what the plants' windows hold, piece by piece)."""
        return self.road_stream(sc).take(0, self.n_samples)

    def reset_plants(self, idx, options: dict | None = None) -> None:
        """Reset plants ``idx`` (array of indices), drawing from their own generators, and take their first
        observation (what :meth:`observe` returns for them until they step)."""
        opts = check_options(options, self.cfg)
        idx = np.atleast_1d(idx)
        for i in idx:
            rng = self.rngs[i]
            if rng is None:
                raise RuntimeError("seed the plant's generator before resetting it")
            sc = self.draw_scenario(rng, opts)
            self._start(i, sc, self.road_stream(sc))
        self._started(idx)
        if self.twin is not None:  # the passive twin starts the same episode on the same road
            self.twin.start_like(self, idx)

    def start_like(self, other: SeatCore, idx) -> None:
        """Start plants ``idx`` on ``other``'s scenarios and roads (the passive twin of ``reward_baseline``)."""
        idx = np.atleast_1d(idx)
        for i in idx:
            self._start(i, other.scenario[i], None)  # the road windows are other's (shared), which it moves
        self._started(idx)

    def _start(self, i: int, sc: dict, stream: road.RoadStream | None) -> None:
        """Plant ``i`` at rest at the start of scenario ``sc`` on the road of ``stream`` (None: the window is in
        place already, a twin's), then :meth:`_started`."""
        iso = self.cfg.plant.isolator
        self.scenario[i] = sc
        member = sc.get("plant_index")
        self.seat[:, i] = seat_values(iso) if member is None else members.seat_values(member)
        self.mass[i] = sc["mass_kg"]
        self.valve_alpha[i] = valve_alpha(sc["valve_time_constant_s"], self.cfg.plant.dt_s)
        self.ps0[i] = levelling_pressure_pa(sc["mass_kg"], iso)
        if self._eager_optimum:
            self._p_opt[i] = optimum_pressure_pa(sc["mass_kg"], iso)
        else:
            self._p_opt_stale[i] = True
        if self.cfg.reward_per_road:
            self.a_ref[i] = ROAD_REFERENCE_M_S2[sc["road_class"]]
        self.road_base[i] = 0.0
        self._calm = 0
        self.streams[i] = stream
        if stream is not None:
            self.roads[i] = stream.take(0, self.road_len)
            if self.road_len < self.n_samples:
                self._refill_at[i] = self._refill_step(0)
        self.x[i] = static_state(self.roads[i, :1], self.plant.car)[0]  # at rest on the road under it
        self.pressure[i] = self.pa  # the PLAs start vented; the valve fills them
        self.steps[i] = 0
        self.aw[i] = 0.0
        self.episode_peak[i] = self.peak_excess[i] = 0.0
        self._trace[i] = 0.0

    def _started(self, idx: np.ndarray) -> None:
        """After :meth:`_start` of plants ``idx``: their Wk filters at rest and their first observation."""
        mask = np.isin(self._rows, idx)
        self.filter.reset(mask)
        zs, zs_dot, acc, floor = self._readings()
        obs = self._observation(zs, zs_dot, acc, floor, self._draw_noise(mask))
        self._sensors[mask] = obs[mask]

    # --- stepping ------------------------------------------------------------------
    def command_pa(self, action) -> np.ndarray:
        """Action in [-1, 1] -> PLA pressure command [Pa abs].

        ``action_mode="absolute"``: linear from ambient (-1) to ``max_pressure_bar`` (+1).
        ``action_mode="residual"``: the passive optimum for the plant's mass plus ``a * residual_range_bar``,
        kept within [ambient, ``max_pressure_bar``]; a = 0 is the paper's fixed optimum.
        """
        a = np.asarray(action, dtype=np.float64).reshape(self.n, -1)[:, 0]
        if not np.all(np.isfinite(a)):
            raise ValueError(f"action must be finite, got {action!r}")
        return self._command(np.clip(a, -1.0, 1.0))[0]

    def _command(self, a: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(command [Pa abs], guard active) for actions ``a`` already within [-1, 1]."""
        if self.cfg.action_mode == "residual":
            p = self.p_opt + a * self.residual_range_pa
            active = np.zeros(self.n, dtype=bool)
            if self.cfg.guard:
                p, active = self.guarded(p)
            return np.clip(p, self.pa, self.pmax), active
        return self.pa + 0.5 * (a + 1.0) * (self.pmax - self.pa), np.zeros(self.n, dtype=bool)

    def guarded(self, p: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The guard (``guard=True``), on the sensors' last readings (the observation the action answers):

        * travel: where z_s + z_s' * ``guard_horizon_s`` lies beyond +-``guard_travel_mm`` and the seat moves
          outward, the command is at most P_opt - ``guard_stiffen_bar`` (a stiffer seat, pulled back before the
          end stop, which the 50 ms valve could not do in time once there);
        * shock: where the floor acceleration exceeds ``guard_shock_m_s2`` (a bump), the command is P_opt,
          the paper's seat, whose bump peaks the agent must not exceed.

        Returns the guarded command [Pa abs] and where the guard acted.
        """
        cfg = self.cfg
        zs_mm, zs_dot, floor = self._sensors[:, 0], self._sensors[:, 1], self._sensors[:, 3]
        ahead = zs_mm + 1e3 * zs_dot * cfg.guard_horizon_s
        outward = (np.abs(ahead) > cfg.guard_travel_mm) & (zs_mm * zs_dot > 0)
        p = np.where(outward, np.minimum(p, self.p_opt - cfg.guard_stiffen_bar * BAR), p)
        shock = np.abs(floor) > cfg.guard_shock_m_s2
        return np.where(shock, self.p_opt, p), outward | shock

    # --- road windows --------------------------------------------------------------------
    def _refill_step(self, base: int) -> int:
        """The first control step whose samples (k0 .. k0 + samples_per_step) a window at ``base`` lacks."""
        m = self.cfg.samples_per_step
        return (base + self.road_len - 1 - m) // m + 1

    def _move_windows(self) -> None:
        """Move on the road windows of the plants about to leave them (idle ones too: the numpy reference steps
        every row and restores the idle), so that the window starts a sample before the step's first (the
        sensors read the one behind); the rest is generated by the plant's stream."""
        if self._calm > 0:  # no plant can reach its window's end within this many more steps (one a call at most)
            self._calm -= 1
            return
        due = np.flatnonzero((self.steps >= self._refill_at) & (self.steps < self.cfg.max_episode_steps))
        m, L = self.cfg.samples_per_step, self.road_len
        for i in due:
            old, new = int(self.road_base[i]), int(self.steps[i]) * m - 1
            keep = L - (new - old)
            self.roads[i, :keep] = self.roads[i, new - old :]
            end = min(new + L, self.n_samples)
            self.roads[i, keep : end - new] = self.streams[i].take(old + L, end)
            self.roads[i, end - new :] = self.roads[i, end - new - 1]  # past the episode's end: never read
            self.road_base[i] = new
            if self.twin is not None:
                self.twin.road_base[i] = new
            self._refill_at[i] = self._refill_step(new) if end < self.n_samples else np.iinfo(np.int64).max
        self._calm = int(np.min(self._refill_at - self.steps)) - 1 if self.road_len < self.n_samples else 2**62

    def road_ahead(self, i: int, k0: int, n: int) -> np.ndarray:
        """Plant ``i``'s road samples k0 .. k0 + n of its episode (fewer past its end): from its window, and past
        the window from a copy of its stream (left as it was). ValueError for samples the window has left behind."""
        base, end = int(self.road_base[i]), min(k0 + n, self.n_samples)
        if k0 < base:
            raise ValueError(f"sample {k0} is behind plant {i}'s road window [{base}, {base + self.road_len})")
        inside = self.roads[i, k0 - base : max(min(end, base + self.road_len) - base, 0)]
        if end <= base + self.road_len:
            return inside
        rest = copy.deepcopy(self.streams[i]).take(max(k0, base + self.road_len), end)
        return np.concatenate([inside, rest]) if inside.size else rest

    # --- state copies (model-predictive control) -------------------------------------
    def clone_from(
        self,
        src: SeatCore,
        src_row: int,
        rows,
        *,
        steps_ahead: int | None = None,
        generators: bool = True,
        _road: bool = True,
    ) -> None:
        """Put plant ``src_row`` of core ``src``, as it stands, into this core's plants ``rows``: its plant state,
        valve (pressure and lag), Wk filter, passenger, seat parameters, last observation, generator and the road
        ahead of it. From there ``step`` advances each of ``rows`` bit for bit as ``src`` would advance
        ``src_row`` under the same actions (``tests/test_env.py``).

        The road: row r's road from its sample 0 is ``src``'s from its current sample on, and its step counter
        restarts at 0, so this core's episode is the stretch ahead (the horizon of a planner). Past the end of
        ``src``'s road its last sample is held. ``steps_ahead`` (control steps) copies only the road those steps
        need, for a planner that steps the rows no further (the rest of their road is left as it was); the
        default copies as much as this core's episode holds. The two cores must share the plant parameters, the
        control rate and the observation; a passive twin is cloned with its plant. ``generators=False`` leaves
        the rows' generators as they were (copying them costs a third of a clone; a core without sensor noise or
        resets does not draw from them).
        """
        rows = self._check_rows(rows)
        if not isinstance(src, SeatCore):
            raise ValueError(f"src must be a SeatCore, got {type(src).__name__}")
        if not (isinstance(src_row, int | np.integer) and 0 <= src_row < src.n):
            raise ValueError(f"src_row must be an integer within [0, {src.n - 1}], got {src_row!r}")
        a, b = self.cfg, src.cfg
        if a.plant != b.plant or a.samples_per_step != b.samples_per_step or a.obs_dim != b.obs_dim:
            raise ValueError("clone_from needs cores with the same plant parameters, control rate and observation")
        if self.twin is not None and src.twin is None:
            raise ValueError("this core has a passive twin and src has none to clone it from")
        n_road = self.n_samples
        if steps_ahead is not None:
            if not (isinstance(steps_ahead, int | np.integer) and 1 <= steps_ahead <= self.cfg.max_episode_steps):
                raise ValueError(
                    f"steps_ahead must be an integer within [1, {self.cfg.max_episode_steps}], got {steps_ahead!r}"
                )
            n_road = int(steps_ahead) * self.cfg.samples_per_step + 1
        i = int(src_row)
        self._plant_values[:, rows] = src._plant_values[:, i : i + 1]
        self._p_opt_stale[rows] = src._p_opt_stale[i]
        self.x[rows] = src.x[i]
        self.filter.state[:, :, rows] = src.filter.state[:, :, i : i + 1]
        self._sensors[rows] = src._sensors[i]
        if n_road > self.road_len:
            raise ValueError(f"clone_from needs a core holding its whole road (road_window=None): {n_road} samples")
        if _road:  # (a twin's road is its core's, copied there)
            k0 = int(src.steps[i]) * src.cfg.samples_per_step
            ahead = src.road_ahead(i, k0, n_road)
            self.roads[rows, : ahead.shape[0]] = ahead
            self.roads[rows, ahead.shape[0] : n_road] = ahead[-1]
        self.road_base[rows] = 0.0
        self._calm = 0
        self._refill_at[rows] = np.iinfo(np.int64).max
        for r in rows:
            self.streams[r] = None
        self.steps[rows] = 0
        self._trace[rows] = 0.0
        for r in rows:
            self.scenario[r] = dict(src.scenario[i])
            if generators:
                self.rngs[r] = None if src.rngs[i] is None else copy.deepcopy(src.rngs[i])
        if self.twin is not None:
            self.twin.clone_from(src.twin, i, rows, steps_ahead=steps_ahead, generators=generators, _road=False)

    def copy_state(self, src_rows, dst_rows) -> None:
        """Put the state of this core's plants ``src_rows`` (plant, valve pressure and lag, Wk filter, passenger,
        seat parameters, episode peak, step counter, last observation) into its plants ``dst_rows``, pairwise.
        Each destination keeps its own road: where it holds its source's (the rows of a planner cloned from one
        plant), it then steps bit for bit as its source would (``tests/test_mpc.py``). A planner uses it to
        branch rows off a trajectory part way along instead of stepping them all from the start."""
        src, dst = self._check_rows(src_rows), self._check_rows(dst_rows)
        if src.shape != dst.shape:
            raise ValueError(f"src_rows and dst_rows must pair up, got {src.size} and {dst.size} rows")
        if self.twin is not None:
            raise ValueError("copy_state does not copy a passive twin's rows: use clone_from")
        self._plant_values[:, dst] = self._plant_values[:, src]
        self._p_opt_stale[dst] = self._p_opt_stale[src]
        self.x[dst] = self.x[src]
        self.filter.state[:, :, dst] = self.filter.state[:, :, src]
        self._sensors[dst] = self._sensors[src]
        self.steps[dst] = self.steps[src]
        self._calm = 0

    def _check_rows(self, rows) -> np.ndarray:
        """``rows`` as an integer index array of this core's plants; ValueError if it is not one."""
        r = np.atleast_1d(np.asarray(rows))
        if r.dtype == bool or not np.issubdtype(r.dtype, np.integer) or r.ndim != 1 or r.size == 0:
            raise ValueError(f"rows must be a non-empty list of plant indices, got {rows!r}")
        if r.min() < 0 or r.max() >= self.n:
            raise ValueError(f"rows must lie within [0, {self.n - 1}], got {rows!r}")
        return r.astype(np.int64)

    def _save(self, rows) -> tuple:
        return (
            self.x[rows].copy(),
            self.pressure[rows].copy(),
            self.filter.state[:, :, rows].copy(),
            self.aw[rows].copy(),
        )

    def _restore(self, rows, saved: tuple) -> None:
        self.x[rows], self.pressure[rows], self.filter.state[:, :, rows], self.aw[rows] = saved

    def action_from_pressure(self, pressure_pa) -> np.ndarray:
        """The action (N x 1) whose command is ``pressure_pa``, clipped to what the action can reach
        ([ambient, max_pressure_bar]; in residual mode also the optimum +- residual_range_bar)."""
        p = np.clip(np.asarray(pressure_pa, dtype=float).reshape(self.n), self.pa, self.pmax)
        if self.cfg.action_mode == "residual":
            a = np.clip((p - self.p_opt) / (self.cfg.residual_range_bar * BAR), -1.0, 1.0)
        else:
            a = 2.0 * (p - self.pa) / (self.pmax - self.pa) - 1.0
        return a.reshape(self.n, 1)

    def step(self, action, active=None):
        """Advance the plants one control step. Returns obs (float32), reward, terminated, truncated, info.

        ``active`` (bool, N): plants left out keep their state (they were just reset, say) and report the
        observation of their reset, a reward of 0, no flags, and an info of zeros but for their travel,
        pressure (also as the command) and a_w as they stand.
        """
        obs, out = self._advance(action, active)
        cols = out.T.copy()
        info = {k: cols[j] for j, k in enumerate(kernel.OUT_FIELDS) if j >= 3}
        info["end_stop"] = info["end_stop"] > 0
        info["guard_active"] = info["guard_active"] > 0
        return obs, cols[0], cols[1] > 0, cols[2] > 0, info

    def step_single(self, action):
        """:meth:`step` for a core of one plant, in Python scalars: (obs (d,), reward, terminated, truncated, info).

        ``tests/test_env.py`` holds its info equal to :meth:`step`'s.
        """
        obs, out = self._advance(action, None)
        reward, term, trunc, info = info_from_row(out[0].tolist())
        return obs[0], reward, term, trunc, info

    def _advance(self, action, active) -> tuple[np.ndarray, np.ndarray]:
        """One control step of the plants ``active`` (all if None): (obs (N x d, float32), out (N x OUT_FIELDS))."""
        raw = np.asarray(action) if not isinstance(action, str | bytes) else np.asarray(action, dtype=object)
        if raw.dtype.kind not in "iuf":  # bools, complex numbers, strings, objects: not an action
            what = type(action).__name__ if raw.dtype.kind == "O" else f"{type(action).__name__} of {raw.dtype}"
            raise ValueError(f"action must be real numbers, one per plant in [-1, 1], got {what}: {action!r}")
        try:
            a = np.ascontiguousarray(raw, dtype=np.float64).reshape(self.n)
        except (TypeError, ValueError) as e:
            raise ValueError(f"action must hold {self.n} number(s), one per plant in [-1, 1], got {action!r}") from e
        act = self._all if active is None else np.asarray(active, dtype=bool)
        self._move_windows()  # for the twin too: it rides on this core's windows
        if self.twin is not None:  # checked before the twin steps, so a refused step leaves both untouched
            self._check_step(a, act)
            twin_out = self.twin._advance(self.twin.action_from_pressure(self.twin.p_opt), active)[1]
            twin = np.stack([twin_out[:, kernel.OUT_SQ], self.twin.episode_peak])  # sum a_w^2, episode peak |z_p''|
        else:
            twin = self._no_twin
        noise = self._draw_noise(act)
        if self.use_kernel:  # the compiled twin of _advance_numpy (kernel.env_step_serial)
            obs = np.empty(self._obs_shape, dtype=np.float32)
            out = np.empty(self._out_shape)
            fn, fixed = self._kernel_call
            if kernel.call(fn, a, act, noise, twin, self._trace_pos, self.record, obs, out, *fixed):
                self._check_step(a, act)  # raises the error the kernel found, before anything moved
        else:
            self._check_step(a, act)
            obs, out = self._advance_numpy(a, act, noise, twin)
        self._trace_pos = (self._trace_pos + 1) % 250
        return obs, out

    def _check_step(self, a: np.ndarray, act: np.ndarray) -> None:
        if not np.all(np.isfinite(a[act])):
            raise ValueError(f"action must be finite, got {a!r}")
        if np.any(act & (self.steps >= self.cfg.max_episode_steps)):
            raise RuntimeError("a plant past the end of its episode was stepped; reset it first")

    def _draw_noise(self, rows: np.ndarray) -> np.ndarray:
        """Sensor noise (N x d) for the plants ``rows`` (bool), from their own generators; zeros if it is off."""
        if not self.cfg.sensor_noise:
            return self._no_noise
        std = np.array(NOISE_STD + ((0.02,) if self.cfg.weighted_obs else ()))
        noise = np.zeros_like(self._no_noise)
        for i in np.flatnonzero(rows):
            noise[i] = self.rngs[i].normal(0.0, std)
        return noise

    def _advance_numpy(self, a, act, noise, twin):
        """The readable reference: command, :func:`nss_gym.sim.step` per plant sample with the valve and Wk
        filter beside it, then the observation and reward (the layout of ``kernel.OUT_FIELDS``)."""
        cfg = self.cfg
        n_sub = cfg.samples_per_step
        frozen = np.flatnonzero(~act)
        saved = self._save(frozen) if frozen.size else None
        cmd, guard_active = self._command(np.clip(a, -1.0, 1.0))
        sq, peak, contact = self._step_numpy(cmd)
        comfort_cost = (sq - twin[0] if self.twin is not None else sq) / n_sub / self.a_ref**2
        stop_cost = cfg.end_stop_penalty * contact / n_sub
        zs = seat_travel(self.x, self.plant.car)[0]
        if cfg.travel_penalty > 0:  # a soft wall before the end stops: travel beyond the soft limit
            lim = cfg.plant.isolator.end_stop.travel_limit_m
            soft = 1e-3 * cfg.travel_soft_limit_mm
            excess = np.maximum(np.abs(zs) - soft, 0.0) / (lim - soft)
            stop_cost = stop_cost + cfg.travel_penalty * excess**2
        episode_peak = np.maximum(self.episode_peak, peak)
        if cfg.peak_penalty > 0:  # the episode's peak seat acceleration above the passive seat's (a bump, say)
            excess = np.maximum(episode_peak - twin[1], 0.0)
            stop_cost = stop_cost + cfg.peak_penalty * (excess - self.peak_excess) / self.a_ref
            self.peak_excess[act] = excess[act]
        self.episode_peak[act] = episode_peak[act]
        reward = -(comfort_cost + stop_cost)
        self.steps[act] += 1
        self._trace[act, self._trace_pos] = self.aw[act]
        if saved is not None:
            self._restore(frozen, saved)
        obs = self._observation(*self._readings(), noise)
        lo, hi = self._obs_lo, self._obs_hi
        terminated = ~(np.all(np.isfinite(self.x), axis=1) & np.all((obs >= lo) & (obs <= hi), axis=1))
        if terminated.any():  # a physical failure: report it with a finite, in-bounds observation
            obs = np.clip(np.nan_to_num(obs, nan=0.0), lo, hi)
            reward = np.where(terminated, FAILURE_REWARD, reward)
        obs[~act] = self._sensors[~act]
        self._sensors[act] = obs[act]
        out = np.column_stack(
            [
                reward, terminated, self.steps >= cfg.max_episode_steps, np.sqrt(sq / n_sub), peak, comfort_cost,
                sq, stop_cost, contact > 0, zs, self.pressure / BAR, cmd / BAR, guard_active, self.aw,
            ]
        ).astype(float)  # fmt: skip
        if frozen.size:  # not stepped: zeros but for the state as it stands (kernel.OUT_FIELDS)
            out[frozen] = 0.0
            out[frozen, kernel.OUT_ZS] = seat_travel(self.x[frozen], self.plant.car)[0]
            out[frozen, kernel.OUT_PRESSURE] = out[frozen, kernel.OUT_COMMAND] = self.pressure[frozen] / BAR
            out[frozen, kernel.OUT_AW] = self.aw[frozen]
        return obs, out

    def _step_numpy(self, cmd):
        """:func:`nss_gym.sim.step` per plant sample, the valve and Wk filter beside it."""
        k = self.steps * self.cfg.samples_per_step - self.road_base.astype(np.int64)  # in the road windows
        sq = np.zeros(self.n)
        peak = np.zeros(self.n)
        contact = np.zeros(self.n)
        lim = self.cfg.plant.isolator.end_stop.travel_limit_m
        for j in range(self.cfg.samples_per_step):
            self.pressure += self.valve_alpha * (cmd - self.pressure)
            z_k, z_k1 = self.roads[self._rows, k + j], self.roads[self._rows, k + j + 1]
            self.x[:], xdot = step(self.x, z_k, z_k1, self.pressure, self.plant)  # in place: the kernel's arrays
            self.aw[:] = self.filter.step(xdot[:, 15])
            sq += self.aw * self.aw
            peak = np.maximum(peak, np.abs(xdot[:, 15]))
            if self.record:
                self.samples["seat_acc_m_s2"][:, j] = xdot[:, 15]
                self.samples["aw_m_s2"][:, j] = self.aw
            contact += np.abs(seat_travel(self.x, self.plant.car)[0]) > lim
        return sq, peak, contact

    def _readings(self):
        """What the sensors read now (sim.outputs): z_s [m], z_s' [m/s], z_p'' and floor acceleration [m/s^2]."""
        zs_idx = self.steps * self.cfg.samples_per_step - self.road_base.astype(np.int64)  # in the road windows
        z0 = self.roads[self._rows, np.minimum(zs_idx, self.road_len - 1)]
        z0_prev = self.roads[self._rows, np.maximum(zs_idx - 1, 0)]
        xdot, _ = derivatives(self.x, z0, (z0 - z0_prev) * self.cfg.plant.fs_hz, self.pressure, self.plant)
        zs, zs_dot = seat_travel(self.x, self.plant.car)
        return zs, zs_dot, xdot[:, 15], xdot[:, 8:15] @ self.plant.car.seat_row

    def _observation(self, zs, zs_dot, acc, floor, noise) -> np.ndarray:
        """The observation (N x d, float32) of the readings, with ``noise`` (N x d) added."""
        obs = sensor_observation(zs, zs_dot, acc, floor, self.pressure, self.ps0)
        if self.cfg.weighted_obs:
            obs = np.concatenate([obs, self.aw[:, None]], axis=1)
        return (obs + noise).astype(np.float32)

    def observe(self) -> np.ndarray:
        """Each plant's last observation (N x d, float32; a fresh array): that of its last step or reset."""
        return self._sensors.copy()

    @property
    def trace(self) -> np.ndarray:
        """a_w at the end of each of the last 250 control steps (N x 250), oldest first [m/s^2]."""
        return np.roll(self._trace, -self._trace_pos, axis=1)


#: The info keys of :meth:`SeatCore.step` (the tail of ``kernel.OUT_FIELDS``).
INFO_KEYS = kernel.OUT_FIELDS[3:]


def info_from_row(row: list) -> tuple[float, bool, bool, dict]:
    """(reward, terminated, truncated, info) of one plant from its row of ``kernel.OUT_FIELDS`` (Python floats).

    The dict is written out key by key: three times faster than ``dict(zip(INFO_KEYS, ...))``, and the single
    env and the SB3 VecEnv build one per plant and step.
    """
    reward, term, trunc, rms, peak, comfort, sq, stop, contact, zs, p_bar, cmd_bar, guard, aw = row
    info = {
        "aw_rms_step_m_s2": rms,
        "seat_acc_peak_m_s2": peak,
        "comfort_cost": comfort,
        "aw_sq_sum": sq,
        "end_stop_cost": stop,
        "end_stop": contact > 0,
        "zs_m": zs,
        "pla_pressure_bar": p_bar,
        "pla_command_bar": cmd_bar,
        "guard_active": guard > 0,
        "aw_m_s2": aw,
    }
    return reward, term > 0, trunc > 0, info
