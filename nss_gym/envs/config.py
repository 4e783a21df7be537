"""The environments' arguments (:class:`EnvConfig`), their ranges and the constants behind them, and the reset
options' check: what an env is asked to be, checked once, before a core is built."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .. import kernel, members, road
from ..params import BAR
from ..sim import OBS_FIELDS, PlantParams
from .checks import choice, flag, real, seed_value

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
#: Most past control steps ``history_steps`` takes: 100, 2 s at 50 Hz (chosen: a full period of the Wk band's
#: lower end, 0.5 Hz; the observation grows by 7-8 numbers a step).
MAX_HISTORY_STEPS = 100
#: Bounds of the past actions in the observation with ``history_steps`` (the action space's).
ACTION_BOUND = 1.0
#: Farthest look-ahead ``preview_s`` takes [s]. Chosen: 1 s is 33 m at 120 km/h, the range of the stereo cameras
#: of production road-preview suspensions; it also fits a plant's road window (ROAD_WINDOW, ~1 s at 1 kHz).
MAX_PREVIEW_S = 1.0
#: Most road points ``preview_points`` takes (chosen: one every 20 ms over 1 s, the control period at 50 Hz).
MAX_PREVIEW_POINTS = 50
#: Largest look-ahead sensor noise ``preview_noise_m`` takes [m] (chosen: 5 cm, beyond which the sensor reads
#: less than class D's roughness over a metre).
MAX_PREVIEW_NOISE_M = 0.05
#: The range ``residual_range_bar`` takes [bar] (the env's and the preview MPC's, which confines its commands to
#: an agent's range with it).
RESIDUAL_RANGE_BAR = (0.05, 10.0)
#: Bounds of the look-ahead elevations in the observation [mm] (chosen: beyond any ISO 8608 road's change over
#: 1 s of travel, as the other bounds lie beyond what the plant reaches; no road makes the plant "fail").
PREVIEW_BOUND_MM = 1000.0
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


@dataclass(frozen=True)
class EnvConfig:
    """Constructor arguments of the environments (see :class:`nss_gym.envs.NSSSeatEnv`)."""

    road_classes: str = "ABCD"
    speed_jitter: float = 0.1
    mass_range_kg: tuple[float, float] = (60.0, 90.0)
    bump_probability: float = 0.0
    #: chance that an episode is Table 3's scenario instead: a flat road, the Eq 17 bump met 0.5-2 s after reset
    #: at a speed drawn within Table 3's 30-50 km/h, a_ref class A's (as eval.py's Table 3 runs it)
    flat_bump_probability: float = 0.0
    episode_s: float = 20.0
    control_hz: float = 50.0
    valve_time_constant_s: float = 0.05
    #: relative spread of the valve's time constant: each episode's is drawn uniformly within +-this of nominal
    valve_jitter: float = 0.0
    max_pressure_bar: float = 8.0
    reward_reference_m_s2: float = 0.315
    reward_per_road: bool = False
    reward_baseline: str = "none"
    #: "passive": the end-stop and soft-travel penalties charged against the passive twin's on the same road
    #: (needs reward_baseline="passive"); "none": charged whole
    penalty_baseline: str = "none"
    end_stop_penalty: float = 1.0
    travel_penalty: float = 0.0
    travel_soft_limit_mm: float = 30.0
    peak_penalty: float = 0.0
    sensor_noise: bool = False
    weighted_obs: bool = False
    #: past control steps the observation carries: the sensors' last K readings and the last K actions
    history_steps: int = 0
    #: look-ahead [s]: the observation gains ``preview_points`` road elevations over the next ``preview_s`` of
    #: travel on the front-left wheel's track (0: no look-ahead, the observation without it)
    preview_s: float = 0.0
    preview_points: int = 5
    #: the wheel tracks the look-ahead reads: 1, the front-left's (the driver's side); 2, both front wheels'
    preview_tracks: int = 1
    #: the look-ahead sensor's noise: Gaussian, this standard deviation [m], on each elevation it reads
    preview_noise_m: float = 0.0
    action_mode: str = "absolute"
    residual_range_bar: float = 2.0
    guard: bool = False
    guard_travel_mm: float = 35.0
    guard_horizon_s: float = 0.1
    guard_stiffen_bar: float = 2.0
    guard_shock_m_s2: float = 2.0
    #: the guard's shock rule on (False: bumps are left to the policy, the travel rule alone guards)
    guard_shock: bool = True
    #: "nominal", "ensemble" (see :data:`PLANT_SETS`), or a PlantParams (then "nominal" with those parameters)
    plant: PlantParams | str = "nominal"
    backend: str = "auto"
    #: ISO 8608 amplitude factor per road class within [0.5, 2]; classes it leaves out (and None) keep the
    #: calibrated ``road.PAPER_ROAD_SCALE``
    road_scale: dict | None = None
    #: Set from ``plant``: "nominal" or "ensemble" (kept through ``dataclasses.replace``).
    plant_set: str = "nominal"

    def __post_init__(self) -> None:
        self._check_plant_and_roads()
        self._check_episode_and_valve()
        self._check_reward()
        self._check_action_and_backend()

    def _check_plant_and_roads(self) -> None:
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
                isinstance(c, str)
                and c in road.CLASSES
                and len(c) == 1
                and isinstance(v, int | float | np.floating)
                and not isinstance(v, bool)
                and 0.5 <= v <= 2.0
                for c, v in rs.items()
            ):
                raise ValueError(f"road_scale must map road classes (A-H) to factors within [0.5, 2], got {rs!r}")
        cls = self.road_classes
        if not (isinstance(cls, str) and cls and all(c in road.CLASSES for c in cls)):
            raise ValueError(f"road_classes must be letters from {road.CLASSES} (ISO 8608), got {cls!r}")
        set_(self, "speed_jitter", real("speed_jitter", self.speed_jitter, 0.0, 0.5))

    def _check_episode_and_valve(self) -> None:
        set_ = object.__setattr__
        mlo, mhi = self.plant.isolator.mass_range_kg
        mr = self.mass_range_kg
        if not (isinstance(mr, tuple | list) and len(mr) == 2):
            raise ValueError(f"mass_range_kg must be (min, max) within [{mlo:g}, {mhi:g}] kg, got {mr!r}")
        lo = real("mass_range_kg[0]", mr[0], mlo, mhi, unit="kg")
        hi = real("mass_range_kg[1]", mr[1], lo, mhi, unit="kg")
        set_(self, "mass_range_kg", (lo, hi))
        set_(self, "bump_probability", real("bump_probability", self.bump_probability, 0.0, 1.0))
        set_(self, "flat_bump_probability", real("flat_bump_probability", self.flat_bump_probability, 0.0, 1.0))
        episode_s = real("episode_s", self.episode_s, 6.0, 600.0, unit="s")
        hz = real("control_hz", self.control_hz, 1.0, 500.0, unit="Hz")
        ratio = self.plant.fs_hz / hz
        if not (1.0 <= ratio and abs(ratio - round(ratio)) < 1e-9):
            raise ValueError(
                f"control_hz must be within [1, 500] Hz and divide the plant rate {self.plant.fs_hz:g} Hz, "
                f"got {self.control_hz}"
            )
        steps = episode_s * hz
        if abs(steps - round(steps)) > 1e-6:  # not rounded either way: 6.01 s at 50 Hz is 300.5 steps
            raise ValueError(
                f"episode_s must be a whole number of control steps (1/control_hz = {1.0 / hz:g} s) within "
                f"[6, 600] s, got {self.episode_s!r} s ({steps:.2f} steps)"
            )
        set_(self, "episode_s", episode_s)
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

    def _check_reward(self) -> None:
        set_, iso = object.__setattr__, self.plant.isolator
        pa, pmax = iso.ambient_pressure_pa / BAR, iso.max_pla_pressure_pa / BAR
        set_(self, "max_pressure_bar", real("max_pressure_bar", self.max_pressure_bar, pa + 0.5, pmax, unit="bar abs"))
        lim_mm = self._travel_limit_mm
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
        choice("penalty_baseline", self.penalty_baseline, REWARD_BASELINES)
        if self.penalty_baseline == "passive" and self.reward_baseline != "passive":
            raise ValueError("penalty_baseline='passive' needs reward_baseline='passive' (the twin it charges against)")
        for name in ("reward_per_road", "sensor_noise", "weighted_obs", "guard", "guard_shock"):
            set_(self, name, flag(name, getattr(self, name)))
        k = self.history_steps
        if not (isinstance(k, int | np.integer) and not isinstance(k, bool) and 0 <= k <= MAX_HISTORY_STEPS):
            raise ValueError(f"history_steps must be a whole number within [0, {MAX_HISTORY_STEPS}], got {k!r}")
        set_(self, "history_steps", int(k))
        self._check_preview()

    def _check_preview(self) -> None:
        set_ = object.__setattr__
        p = real("preview_s", self.preview_s, 0.0, MAX_PREVIEW_S, unit="s")
        set_(self, "preview_s", p)
        k = self.preview_points
        if not (isinstance(k, int | np.integer) and not isinstance(k, bool) and 1 <= k <= MAX_PREVIEW_POINTS):
            raise ValueError(f"preview_points must be a whole number within [1, {MAX_PREVIEW_POINTS}], got {k!r}")
        set_(self, "preview_points", int(k))
        t = self.preview_tracks
        if not (isinstance(t, int | np.integer) and not isinstance(t, bool) and t in (1, 2)):
            raise ValueError(f"preview_tracks must be 1 (the front-left wheel's) or 2 (both front wheels'), got {t!r}")
        set_(self, "preview_tracks", int(t))
        if p > 0 and look_ahead_samples(p, self.plant.fs_hz) < k:
            raise ValueError(
                f"preview_points must be at most preview_s x the plant rate (one road sample each: "
                f"{look_ahead_samples(p, self.plant.fs_hz)} in {p:g} s), got {k}"
            )
        set_(self, "preview_noise_m", real("preview_noise_m", self.preview_noise_m, 0.0, MAX_PREVIEW_NOISE_M, unit="m"))

    def _check_action_and_backend(self) -> None:
        set_, lim_mm = object.__setattr__, self._travel_limit_mm
        choice("action_mode", self.action_mode, ACTION_MODES)
        residual = real("residual_range_bar", self.residual_range_bar, *RESIDUAL_RANGE_BAR, unit="bar")
        set_(self, "residual_range_bar", residual)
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
    def guard_shock_threshold_m_s2(self) -> float:
        """The floor acceleration above which the guard commands the optimum [m/s^2]: ``guard_shock_m_s2``,
        or infinity (never) with ``guard_shock=False``."""
        return self.guard_shock_m_s2 if self.guard_shock else float("inf")

    @property
    def _travel_limit_mm(self) -> float:
        """The end stops' travel [mm]: the bound of the soft limit and the guard's travel."""
        return 1e3 * self.plant.isolator.end_stop.travel_limit_m

    @property
    def samples_per_step(self) -> int:
        return round(self.plant.fs_hz / self.control_hz)

    @property
    def max_episode_steps(self) -> int:
        return round(self.episode_s * self.control_hz)

    @property
    def sensor_dim(self) -> int:
        """The sensors' readings of one instant: the observation without ``history_steps``' past."""
        return len(OBS_FIELDS) + (1 if self.weighted_obs else 0)

    @property
    def preview_dim(self) -> int:
        """The look-ahead's road elevations in the observation: ``preview_points`` per track read, none with
        ``preview_s`` 0."""
        return self.preview_points * self.preview_tracks if self.preview_s > 0 else 0

    @property
    def preview_offsets(self) -> np.ndarray:
        """Where the look-ahead reads the road: plant samples ahead of the front wheels' current one, the
        ``preview_points`` spread evenly over ``preview_s`` (the last at preview_s), as integers; empty without."""
        n = look_ahead_samples(self.preview_s, self.plant.fs_hz)
        k = self.preview_points if self.preview_dim else 0
        return np.round(np.arange(1, k + 1) * (n / k)).astype(np.int64) if k else np.zeros(0, dtype=np.int64)

    @property
    def preview_reach(self) -> int:
        """Plant samples beyond the front wheels' current one that the observation's look-ahead reads (0 without):
        a road window must hold them."""
        offsets = self.preview_offsets
        return int(offsets[-1]) if offsets.size else 0

    @property
    def obs_dim(self) -> int:
        """The observation: the readings now, the ``history_steps`` readings before them and as many actions, and
        the look-ahead's ``preview_dim`` road elevations."""
        return self.sensor_dim * (self.history_steps + 1) + self.history_steps + self.preview_dim

    def sensor_bounds(self) -> tuple[np.ndarray, np.ndarray]:
        """Bounds of one instant's readings (leaving them is a failure of the plant)."""
        extra = 1 if self.weighted_obs else 0
        lo = np.array(OBS_LOW + (-AW_BOUND,) * extra, dtype=np.float32)
        hi = np.array(OBS_HIGH + (AW_BOUND,) * extra, dtype=np.float32)
        return lo, hi

    def obs_bounds(self) -> tuple[np.ndarray, np.ndarray]:
        """Bounds of the observation: the readings' for now and each past step, the action space's for actions."""
        k = self.history_steps
        lo, hi = self.sensor_bounds()
        act = np.full(k, ACTION_BOUND, dtype=np.float32)
        ahead = np.full(self.preview_dim, PREVIEW_BOUND_MM, dtype=np.float32)
        return np.concatenate([np.tile(lo, k + 1), -act, -ahead]), np.concatenate([np.tile(hi, k + 1), act, ahead])


def look_ahead_samples(preview_s: float, fs_hz: float) -> int:
    """Plant samples of road a look-ahead of ``preview_s`` [s] has seen beyond the front wheels' current one, at
    the plant rate ``fs_hz`` [Hz]: the env's ``preview_s`` and the preview MPC's both count it so."""
    return int(preview_s * fs_hz + 1e-9)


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
