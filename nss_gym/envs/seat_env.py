"""NSSSeat-v0: active PLA-pressure control of the pneumatic negative-stiffness seat."""

from __future__ import annotations

from dataclasses import fields
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from ..sim import OBS_FIELDS
from .checks import seed_value
from .config import OPTION_KEYS, WEIGHTED_FIELD, EnvConfig
from .core import SeatCore

ENV_KWARGS = tuple(f.name for f in fields(EnvConfig) if f.name != "plant_set")  # plant_set is set from plant


def make_config(kwargs: dict) -> EnvConfig:
    unknown = set(kwargs) - set(ENV_KWARGS)
    if unknown:
        raise ValueError(f"unknown NSSSeat-v0 arguments {sorted(unknown)}; valid: {', '.join(ENV_KWARGS)}")
    return EnvConfig(**kwargs)


def observation_space(cfg: EnvConfig) -> spaces.Box:
    lo, hi = cfg.obs_bounds()
    return spaces.Box(lo, hi, dtype=np.float32)


def scenario_info(sc: dict) -> dict:
    return {k: sc[k] for k in ("road_class", "speed_kmh", "mass_kg", "bump", "plant_index", "valve_time_constant_s")}


class NSSSeatEnv(gym.Env):
    """
    ## Description
    A driver's seat rides on an air spring; two horizontal pneumatic linear actuators (PLAs) form a
    negative-stiffness system that cancels the spring's dynamic stiffness (Palomares et al., Actuators 2020,
    9(4), 126). The seat sits in a 7-DOF car (Table 1) driven over a random ISO 8608 road. The paper holds the
    PLA pressure at the optimum for the passenger's mass (Eqs 14-15) and names active pressure control as
    future work: this environment is that control problem. The plant is integrated at 1 kHz (RK4); the agent
    acts at ``control_hz`` (default 50 Hz). The physics lives in :mod:`nss_gym.sim`.

    ## Action Space
    ``Box(-1, 1, (1,), float32)``: the PLA pressure command, mapped linearly from ambient (-1) to
    ``max_pressure_bar`` (+1): P_cmd = P_a + (a + 1) / 2 (P_max - P_a). Out-of-range actions are clipped; a
    non-finite action raises ``ValueError``. With ``action_mode="residual"`` the action is instead a correction
    to the paper's fixed optimum: P_cmd = P_opt(m) + a * ``residual_range_bar``, within [P_a, P_max], so a = 0
    is the passive-optimum baseline. With ``guard=True`` a fixed rule has the last word on the sensors the
    action answers: if z_s + z_s' ``guard_horizon_s`` lies beyond ``guard_travel_mm`` with the seat moving
    outward the command is at most P_opt - ``guard_stiffen_bar`` (stiffer, pulled back in time for the 50 ms
    valve), and if the floor acceleration exceeds ``guard_shock_m_s2`` (a bump) it is P_opt, unless
    ``guard_shock=False`` (then bumps are the policy's own); ``info["guard_active"]`` says when. The pressure
    follows the command through a proportional valve, a first-order lag of ``valve_time_constant_s``, so it
    stays within [P_a, P_max]. The fixed optimum for a 75 kg passenger, 5.93 bar abs, is a = 0.41 with the
    default P_max = 8 bar abs.

    ## Observation Space
    ``Box(low, high, (6,), float32)`` (7 with ``weighted_obs=True``); the bounds lie far beyond what the
    plant reaches (travel is held to +-40 mm by the end stops):

    | index | observation | unit | bounds |
    |---|---|---|---|
    | 0 | seat travel z_s (LVDT), positive up | mm | +-200 |
    | 1 | seat travel rate | m/s | +-20 |
    | 2 | seat vertical acceleration | m/s^2 | +-1000 |
    | 3 | cabin-floor vertical acceleration under the seat | m/s^2 | +-1000 |
    | 4 | measured PLA pressure | bar abs | 0-12 |
    | 5 | air-spring levelled pressure (what the levelling valve holds; it tells the mass) | bar abs | 0-12 |
    | 6 | Wk-weighted seat acceleration (only with ``weighted_obs``) | m/s^2 | +-1000 |

    With ``sensor_noise=True`` Gaussian noise is added (std 0.05 mm, 0.005 m/s, 0.02 m/s^2, 0.02 m/s^2,
    0.01 bar, 0.01 bar, 0.02 m/s^2).

    With ``history_steps=K`` (memory of the past, for a policy without one of its own) the readings above (d of
    them: 6, or 7) are followed by the K readings before them, newest first (d each, the same units, noise and
    bounds: slots d .. (K + 1) d - 1), and by the last K actions, newest first (the action space's [-1, 1],
    clipped as applied): ``Box`` of d (K + 1) + K. At reset the past readings are the first one repeated (the
    seat stood still before the episode) and the past actions 0.

    With ``preview_s=P`` > 0 (a road look-ahead sensor: a camera or lidar reading the road in front of the
    wheels) the observation ends with ``preview_points`` K road elevations [mm] on the front-left wheel's track
    (the driver's side), and with ``preview_tracks=2`` K more on the front-right's, at P / K, 2 P / K, ..., P
    seconds of travel ahead at the episode's speed, each relative to the road under that wheel now (so a bump
    ahead reads positive, and the flat road beyond it negative while the wheel is on it); bounds +-1000 mm;
    Gaussian noise of std ``preview_noise_m`` [m] on each. Past the episode's end the road's last elevation is
    held. The preview MPC (``agents.PreviewMPC(preview_s=P)``) plans
    on the same road data (``SeatCore.road_seen``).

    ## Rewards
    ``r = -mean(a_w^2) / a_ref^2 - end_stop_penalty * f_contact`` over the control step, with a_w the
    ISO 2631-1 Wk-weighted seat acceleration (streaming filter at 1 kHz), a_ref = ``reward_reference_m_s2``
    (0.315 m/s^2, ISO 2631-1's "not uncomfortable" limit; with ``reward_per_road=True`` the passive optimum's
    Wk rms on the episode's road class, ``core.ROAD_REFERENCE_M_S2``, so every class weighs alike) and
    f_contact the fraction of the step's plant samples with the seat on an end stop (+-40 mm). ``info``
    carries both terms.

    ``reward_baseline="passive"`` steps a twin of every plant on the same road at the fixed optimum pressure and
    replaces mean(a_w^2) by mean(a_w^2) - mean(a_w,passive^2): the twin does not depend on the actions, so the
    best policy is the same, but the road's share of the cost is gone and the agent is credited with what its
    pressure changed (zero for a = 0 in residual mode). ``travel_penalty`` and ``peak_penalty`` add costs
    (into ``end_stop_cost``) for travel near the end stops and for an episode peak seat acceleration above the
    twin's: each step is charged the change of ``peak_penalty * max(P - P_twin, 0) / a_ref``, P and P_twin the
    peaks |z_p''| of the episode so far, so an episode's charges sum to its final excess (Table 3's metric: the
    peak over the bump), not to every step's brief excess on a random road. ``penalty_baseline="passive"``
    charges the end-stop and travel penalties against the twin's in the same way: each step costs the agent's
    less the twin's (negative where the agent avoids a contact the passive seat meets), so the contacts any
    seat meets on the road (a rough road, a heavy passenger) no longer weigh in the return, only those the
    pressure adds or avoids; a = 0 costs nothing.

    ## Starting State
    At reset a scenario is drawn from the env's generator: road class (uniform over ``road_classes``), speed
    (the paper's for the class, within +-``speed_jitter``), passenger mass (uniform in ``mass_range_kg``) and a
    speed bump with probability ``bump_probability``; with probability ``flat_bump_probability`` (drawn last, and
    not when an option sets the road, speed or bump) Table 3's scenario instead: a flat road and the bump met 0.5-2 s
    after reset at a speed within 30-50 km/h, reported as class A (whose a_ref rewards it). The air spring is
    levelled for the mass, the car rests in static equilibrium on the road under it, the PLAs start vented
    (ambient). ``reset(options=...)`` sets any of ``road_class``, ``speed_kmh``, ``mass_kg``, ``bump`` (bool),
    ``road_seed`` (the road realisation), ``bump_at_s`` (when the front wheels meet the bump), ``flat_road`` (bool:
    no random profile) and, with ``plant="ensemble"``, ``plant_index`` (the member, 0 .. size - 1; drawn uniformly
    otherwise) and ``valve_time_constant_s`` (the episode's valve lag [s]; drawn within +-``valve_jitter``
    otherwise) exactly.
    ``info["scenario"]`` reports what was drawn: road class, speed, mass, bump, plant index, valve lag.

    ## Episode End
    Truncated after ``episode_s * control_hz`` steps (default 20 s x 50 Hz = 1000), by the env itself: the
    registration sets no step limit, so ``gym.make`` and ``make_vec`` keep the episode the arguments ask for.
    Terminated only on a physical failure: the state no longer finite or an observation outside its bounds
    (that step's reward is -100 and its observation is clipped into the bounds). The reset options refuse
    speeds above each class's cap (``MAX_SPEED_KMH``: 200 km/h on A-D, twice the class's speed on E-H);
    within them no plant failed in ``benchmarks/option_limits.py`` (every class at its cap, 40-150 kg, bumps,
    the pressure held, vented, highest or switched at random), while at 5 times the caps class H at 200 km/h
    failed in 32 of its 96 runs (``--factor 5``).

    ## Arguments
    | name | type | default | meaning |
    |---|---|---|---|
    | road_classes | str | "ABCD" | ISO 8608 classes drawn at reset (A-H) |
    | speed_jitter | float | 0.1 | relative spread of the speed around the class speed [-] |
    | mass_range_kg | (float, float) | (60, 90) | passenger mass range [kg], within 40-150 |
    | bump_probability | float | 0.0 | chance of an Eq 17 speed bump in an episode [-] |
    | flat_bump_probability | float | 0.0 | chance that an episode is Table 3's instead: a flat road, the bump met |
    | | | | 0.5-2 s after reset at 30-50 km/h, a_ref class A's [-] |
    | episode_s | float | 20.0 | episode length [s], within [6, 600], a whole number of control steps |
    | control_hz | float | 50.0 | control rate [Hz]; divides the 1 kHz plant rate |
    | valve_time_constant_s | float | 0.05 | PLA valve lag [s] (proportional valves: 50-100 ms), within (0, 2] |
    | valve_jitter | float | 0.0 | each episode's valve lag drawn uniformly within +-this fraction of nominal [-] |
    | max_pressure_bar | float | 8.0 | highest PLA pressure [bar abs], <= 11 (ISO 15552 rating) |
    | action_mode | str | "absolute" | "absolute": the action spans ambient..max_pressure_bar; "residual": the |
    | | | | passive optimum for the mass (read off the levelled air-spring pressure) + a * residual_range_bar |
    | residual_range_bar | float | 2.0 | the pressure span of a = +-1 in residual mode [bar] |
    | guard | bool | False | residual mode: override the command near the end stops and on shocks (below) |
    | guard_travel_mm | float | 35.0 | predicted travel beyond which the guard stiffens the seat [mm] |
    | guard_horizon_s | float | 0.1 | look-ahead of the predicted travel z_s + z_s' t [s] |
    | guard_stiffen_bar | float | 2.0 | how far below the optimum the guard holds the command then [bar] |
    | guard_shock_m_s2 | float | 2.0 | floor acceleration above which the guard commands the optimum [m/s^2] |
    | guard_shock | bool | True | the guard's shock rule on; False: the travel rule alone (bumps left to the policy) |
    | reward_reference_m_s2 | float | 0.315 | a_ref of the reward [m/s^2] |
    | reward_per_road | bool | False | a_ref per road class instead: the passive optimum's Wk rms on it [m/s^2] |
    | reward_baseline | str | "none" | "passive": the comfort term against a passive twin on the same road |
    | penalty_baseline | str | "none" | "passive": end-stop and travel penalties against the twin's; needs |
    | | | | reward_baseline="passive" |
    | end_stop_penalty | float | 1.0 | penalty per step fully on an end stop [-] |
    | travel_penalty | float | 0.0 | weight of ((abs(z_s) - soft limit) / (40 mm - soft limit))^2 per step [-] |
    | travel_soft_limit_mm | float | 30.0 | where the travel penalty starts [mm], below the +-40 mm end stops |
    | peak_penalty | float | 0.0 | weight of (episode peak seat acceleration - the passive twin's, if above) / a_ref; |
    | | | | needs reward_baseline="passive" [-] |
    | sensor_noise | bool | False | add sensor noise to the observation |
    | weighted_obs | bool | False | append the Wk-weighted acceleration to the observation |
    | history_steps | int | 0 | past control steps the observation carries (readings and actions), 0-100 [steps] |
    | preview_s | float | 0.0 | road look-ahead [s], within [0, 1]; 0: none (the observation without it) |
    | preview_points | int | 5 | road elevations the look-ahead adds, spread over preview_s, 1-50 (one plant |
    | | | | sample each at least) [-] |
    | preview_tracks | int | 1 | the tracks the look-ahead reads: 1, the front-left wheel's; 2, both front wheels' [-] |
    | preview_noise_m | float | 0.0 | the look-ahead sensor's noise, std of each elevation, within [0, 0.05] [m] |
    | plant | str or PlantParams | "nominal" | "nominal": the calibrated plant; "ensemble": each episode on a member |
    | | | | of the plausible-plant ensemble (:mod:`nss_gym.ensemble`: the seat's damping, guide friction and |
    | | | | PLA seal friction as refits on other roads give them), drawn at reset or chosen with the |
    | | | | ``plant_index`` reset option; a PlantParams: the nominal set with those parameters (:mod:`nss_gym.params`) |
    | road_scale | dict or None | None | ISO 8608 amplitude factor per road class, within [0.5, 2] [-]; classes |
    | | | | it leaves out keep the calibrated ``road.PAPER_ROAD_SCALE`` |
    | backend | str | "auto" | "numba" (compiled core, :mod:`nss_gym.kernel`), "numpy" (the reference), "auto" |

    Unknown arguments, or values outside the stated ranges, raise ``ValueError``.

    ## Version History
    * v0: initial version; the plant recalibrated with one seat structure for both seats (the guide's friction
      on the conventional seat too), and the ``plant="ensemble"`` and ``road_scale`` arguments added; then
      ``valve_jitter`` and the ``valve_time_constant_s`` reset option, and ``peak_penalty`` charged on the
      episode's peak instead of every step's (the reward with ``peak_penalty > 0`` changed); then no registered
      ``max_episode_steps`` (it cut ``gym.make(..., episode_s=60)`` to 1000 steps); then ``history_steps``
      (default 0: the observation as before); then ``guard_shock`` (default True: the guard as before); then
      an ``episode_s`` that is not a whole number of control steps refused (it was rounded half to even), and a
      refused step no longer draws the sensor noise (the episode after it is the one without it); then the road
      look-ahead, ``preview_s``, ``preview_points``, ``preview_tracks`` and ``preview_noise_m`` (default
      ``preview_s=0``: the observation as before, bit for bit); then ``penalty_baseline`` (default "none": the
      reward as before, bit for bit); then ``flat_bump_probability`` (default 0: the scenarios as before, bit for
      bit).
    """

    metadata = {"render_modes": ["rgb_array"], "render_fps": 50}

    def __init__(self, render_mode: str | None = None, **kwargs: Any):
        if render_mode not in (None, "rgb_array"):
            raise ValueError(f"render_mode must be None or 'rgb_array', got {render_mode!r}")
        self.config = make_config(kwargs)
        self.render_mode = render_mode
        self.metadata = {**self.metadata, "render_fps": round(self.config.control_hz)}
        self._core = SeatCore(1, self.config)
        self.action_space = spaces.Box(-1.0, 1.0, shape=(1,), dtype=np.float32)
        self.observation_space = observation_space(self.config)
        self._renderer = None
        self._ready = False

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None):
        self._ready = False  # a reset that raises leaves the env needing one
        super().reset(seed=seed_value("seed", seed))
        self._core.rngs[0] = self.np_random
        self._core.reset_plants([0], options)
        self._ready = True
        return self._core.observe()[0], self._info()

    def step(self, action):
        if not self._ready:
            raise RuntimeError(
                "call reset() before step() (and again after an episode ends, a failed reset or close())"
            )
        obs, reward, terminated, truncated, info = self._core.step_single(action)
        info["scenario"] = dict(self._scenario)
        if terminated or truncated:
            self._ready = False
        return obs, reward, terminated, truncated, info

    def _info(self) -> dict:
        self._scenario = scenario_info(self._core.scenario[0])  # the episode's, built once at its reset
        return {"scenario": dict(self._scenario), "aw_m_s2": float(self._core.aw[0])}

    def render(self):
        if self.render_mode != "rgb_array":
            gym.logger.warn("render() needs render_mode='rgb_array'")
            return None
        if self._renderer is None:
            from .render import SeatRenderer

            self._renderer = SeatRenderer(self.config)
        return self._renderer.draw(self._core, 0)

    def close(self):
        self._ready = False
        if self._renderer is not None:
            self._renderer.close()
            self._renderer = None


OBS_NAMES = [f[0] for f in OBS_FIELDS] + [WEIGHTED_FIELD[0]]
__all__ = ["ENV_KWARGS", "OBS_NAMES", "OPTION_KEYS", "NSSSeatEnv"]
