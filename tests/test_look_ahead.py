"""The road look-ahead sensor (``preview_s``): what its slots mean, that it is the road the preview MPC plans on,
and that without it (the default) nothing changes."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import nss_gym  # noqa: F401  (registers NSSSeat-v0)
from nss_gym import kernel
from nss_gym.envs import NSSSeatSB3VecEnv, NSSSeatVectorEnv
from nss_gym.envs.config import PREVIEW_BOUND_MM, EnvConfig
from nss_gym.envs.core import SeatCore

NEEDS_NUMBA = pytest.mark.skipif(not kernel.HAVE_NUMBA, reason="no numba")
BACKENDS = ["numpy", pytest.param("numba", marks=NEEDS_NUMBA)]
#: the training env's kind of options: noisy sensors, history, residual actions, the passive twin
TRAINING_LIKE = {"action_mode": "residual", "reward_baseline": "passive", "sensor_noise": True, "weighted_obs": True,
                 "history_steps": 2, "peak_penalty": 30.0, "bump_probability": 0.5}  # fmt: skip


def make_core(n: int, backend: str = "numba", road_window=None, seed: int = 0, **kw) -> SeatCore:
    core = SeatCore(n, EnvConfig(backend=backend, episode_s=6.0, **kw), road_window=road_window)
    for i in range(n):
        core.rngs[i] = np.random.default_rng(seed + i)
    core.reset_plants(np.arange(n))
    return core


def drive(core: SeatCore, steps: int, seed: int = 3) -> list[np.ndarray]:
    """The observations of ``steps`` steps of random actions (the reset's first)."""
    rng = np.random.default_rng(seed)
    seen = [core.observe()]
    for _ in range(steps):
        seen.append(core.step(rng.uniform(-1, 1, (core.n, 1)))[0])
    return seen


@pytest.mark.parametrize("backend", BACKENDS)
def test_without_preview_the_observation_is_as_it_was_bit_for_bit(backend):
    """``preview_s=0`` (the default): no slot added, and the points and noise asked for change nothing, nor the
    plants' generators (the next episode's draws)."""
    plain = make_core(2, backend, **TRAINING_LIKE)
    asked = make_core(2, backend, preview_s=0.0, preview_points=9, preview_noise_m=0.01, **TRAINING_LIKE)
    assert asked.cfg.obs_dim == plain.cfg.obs_dim and asked.cfg.preview_dim == 0
    for a, b in zip(drive(plain, 40), drive(asked, 40), strict=True):
        np.testing.assert_array_equal(a, b)
    assert plain.rngs[0].random() == asked.rngs[0].random()


@pytest.mark.parametrize(
    "backend, tracks", [("numpy", 1), *(pytest.param("numba", t, marks=NEEDS_NUMBA) for t in (1, 2))]
)
def test_the_look_ahead_reads_the_front_tracks_ahead_relative_to_the_road_under_the_wheel(backend, tracks):
    """Slot d + j is the front-left wheel's road (fl, the driver's side) at (j + 1) / K of ``preview_s`` ahead of
    the sample under it now, less that sample's elevation, in mm, and with ``preview_tracks=2`` slot d + K + j the
    front-right's: checked against the scenario's road drawn whole again (not the core's windows), across moves
    of the windows and to the episode's end (where the road's last sample is held), after the reading slots and
    the history."""
    k, p = 4, 0.2
    kw = {"preview_s": p, "preview_points": k, "preview_tracks": tracks}
    core = make_core(2, backend, road_window=256, **kw, **TRAINING_LIKE)
    d = core.cfg.obs_dim - k * tracks
    assert core.cfg.obs_dim == 7 * 3 + 2 + k * tracks
    offsets = np.array([50, 100, 150, 200])  # p / k = 0.05 s = 50 samples at 1 kHz
    np.testing.assert_array_equal(core.cfg.preview_offsets, offsets)
    roads = [core.make_road(core.scenario[i]) for i in range(2)]
    plain = make_core(2, backend, road_window=256, **TRAINING_LIKE)
    m = core.cfg.samples_per_step
    last = core.n_samples - 1
    for step, (got, ref) in enumerate(zip(drive(core, 300), drive(plain, 300), strict=True)):
        np.testing.assert_array_equal(got[:, :d], ref)  # the readings and the past: as without the look-ahead
        for i in range(2):
            k0 = step * m
            want = [1e3 * (roads[i][np.minimum(k0 + offsets, last), c] - roads[i][k0, c]) for c in (0, 1)]
            np.testing.assert_allclose(got[i, d:], np.concatenate(want[:tracks]), rtol=1e-6, atol=1e-5)  # mm, float32
            assert step in (0, 300) or not np.allclose(got[i, d : d + k], want[1], atol=1e-3)  # left first, not right
    assert core.steps[0] == 300 and np.all(got[:, -1] == 0.0)  # at the end: the held last sample is under the wheel
    lo, hi = core.cfg.obs_bounds()
    assert np.all(hi[d:] == PREVIEW_BOUND_MM) and np.all(lo[d:] == -PREVIEW_BOUND_MM)


def test_a_bump_enters_the_look_ahead_preview_s_before_the_front_wheels_meet_it():
    """On a flat road with a speed bump at 1 s: the farthest point (0.1 s ahead) reads zero until the control step
    at which the bump lies within 0.1 s, the nearest (0.02 s) until 0.02 s before it; and the wheel on the bump
    reads the flat road ahead as lower."""
    env = gym.make("NSSSeat-v0", preview_s=0.1, preview_points=5)
    env.reset(seed=0, options={"flat_road": True, "bump_at_s": 1.0, "road_class": "A", "speed_kmh": 36.0})
    first, seen = {}, {}
    for step in range(1, 60):
        obs = env.step(np.zeros(1, np.float32))[0]
        seen[step] = obs[-5:]
        for j in np.flatnonzero(np.abs(obs[-5:]) > 1e-3):
            first.setdefault(int(j), step)
    assert first[4] == 46  # 0.92 s: its point at 1.02 s is on the bump (which rises from 0 at 1.00 s)
    assert first[0] == 50  # 1.00 s: the nearest point, 0.02 s ahead, at 1.02 s too
    assert [first[j] for j in range(5)] == [50, 49, 48, 47, 46]
    assert np.all(seen[53] < -1.0)  # 1.06 s: the wheel on the bump, the flat road beyond it reads below it
    assert np.all(seen[59] == 0.0)  # past the bump, flat again


def test_the_look_ahead_noise_is_the_sensors_own_and_reproducible():
    """``preview_noise_m``: Gaussian noise of that standard deviation [m] on each elevation read, its own generator
    per episode (the same seed, the same noise; the readings before it untouched); none with 0."""
    sigma, k = 0.004, 10
    kw = {"preview_s": 0.1, "preview_points": 5, "preview_tracks": 2}
    clean = drive(make_core(3, **kw), 150)
    noisy = drive(make_core(3, **kw, preview_noise_m=sigma), 150)
    again = drive(make_core(3, **kw, preview_noise_m=sigma), 150)
    err = 1e-3 * np.array([n[:, -k:] - c[:, -k:] for n, c in zip(noisy, clean, strict=True)])  # [m]
    for n, c, a in zip(noisy, clean, again, strict=True):
        np.testing.assert_array_equal(n[:, :-k], c[:, :-k])
        np.testing.assert_array_equal(n, a)
    # 3 plants x 151 readings x 10 elevations: the sample std within 5 % (its own spread is 1 %)
    assert np.std(err) == pytest.approx(sigma, rel=0.05) and abs(np.mean(err)) < 3 * sigma / np.sqrt(err.size)
    assert np.std(err[:, 0]) > 0.5 * sigma and np.std(err[:, :, 0]) > 0.5 * sigma  # every plant, every point


def test_vector_and_sb3_envs_carry_the_look_ahead_as_the_single_env_does():
    """Plant i of the vector env and of the SB3 VecEnv seeded s follows the single env seeded s + i, look-ahead and
    its noise included, over a reset; and gymnasium's env checker passes the env with it."""
    kw = {"preview_s": 0.1, "preview_points": 5, "preview_noise_m": 0.002, "sensor_noise": True, "episode_s": 6.0}
    check_env(gym.make("NSSSeat-v0", **kw).unwrapped, skip_render_check=True)
    single = [gym.make("NSSSeat-v0", **kw) for _ in range(2)]
    vec, sb3 = NSSSeatVectorEnv(2, **kw), NSSSeatSB3VecEnv(2, **kw)
    sb3.seed(11)
    want = [e.reset(seed=11 + i)[0] for i, e in enumerate(single)]
    assert vec.single_observation_space.shape == sb3.observation_space.shape == (6 + 5,)
    np.testing.assert_array_equal(vec.reset(seed=11)[0], want)
    np.testing.assert_array_equal(sb3.reset(), want)
    a = np.full((2, 1), 0.3, dtype=np.float32)
    for _ in range(300):  # one whole episode: the SB3 VecEnv resets its plants at its end
        want = [e.step(a[0])[0] for e in single]
        got_vec, got_sb3 = vec.step(a)[0], sb3.step(a)[0]
    np.testing.assert_array_equal(got_vec[:, :-5], np.array(want)[:, :-5])
    np.testing.assert_array_equal(got_vec, want)
    assert not np.array_equal(got_sb3, want)  # the SB3 VecEnv has reset: its first observation of the next episode
    np.testing.assert_array_equal(got_sb3, [e.reset()[0] for e in single])


@pytest.mark.parametrize(
    "kwargs, message",
    [
        ({"preview_s": -0.1}, r"preview_s must be within \[0, 1\] s"),
        ({"preview_s": 1.5}, r"preview_s must be within \[0, 1\] s"),
        ({"preview_s": "0.1"}, r"preview_s must be within \[0, 1\] s"),
        ({"preview_s": True}, r"preview_s must be within"),
        ({"preview_s": float("nan")}, r"preview_s must be within"),
        ({"preview_s": 0.1, "preview_points": 0}, r"preview_points must be a whole number within \[1, 50\]"),
        ({"preview_s": 0.1, "preview_points": 51}, r"preview_points must be a whole number within \[1, 50\]"),
        ({"preview_s": 0.1, "preview_points": 2.5}, r"preview_points must be a whole number"),
        ({"preview_s": 0.1, "preview_points": True}, r"preview_points must be a whole number"),
        ({"preview_s": 0.003, "preview_points": 5}, r"preview_points must be at most preview_s x the plant rate"),
        ({"preview_s": 0.1, "preview_tracks": 3}, r"preview_tracks must be 1 \(the front-left wheel's\) or 2"),
        ({"preview_s": 0.1, "preview_tracks": 2.0}, r"preview_tracks must be 1"),
        ({"preview_s": 0.1, "preview_noise_m": -0.001}, r"preview_noise_m must be within \[0, 0.05\] m"),
        ({"preview_s": 0.1, "preview_noise_m": 0.1}, r"preview_noise_m must be within \[0, 0.05\] m"),
    ],
)
def test_bad_look_ahead_arguments_are_refused_by_name(kwargs, message):
    with pytest.raises(ValueError, match=message):
        gym.make("NSSSeat-v0", **kwargs)
    assert EnvConfig(preview_s=0.003, preview_points=3).preview_offsets.tolist() == [1, 2, 3]


def test_the_env_look_ahead_and_the_preview_mpc_plan_on_the_same_road():
    """The preview MPC's planner, with the same ``preview_s``, holds for every plant the road its env reads: the
    front-left track at the observation's points equals the planner's road there (relative to the sample under
    the wheel), and beyond what the sensor has seen the planner's road holds still (``SeatCore.road_seen``)."""
    from agents import PreviewMPC

    p, k = 0.1, 5
    core = make_core(2, "numpy", road_window=256, action_mode="absolute", preview_s=p, preview_points=k)
    obs = drive(core, 23)[-1]
    mpc = PreviewMPC(horizon_s=0.5, samples=6, preview_s=p)
    mpc.bind(core)
    mpc._clone()
    offsets = core.cfg.preview_offsets
    for i in range(2):
        road = mpc.planner.roads[6 * i]
        np.testing.assert_allclose(obs[i, -k:], 1e3 * (road[offsets, 0] - road[0, 0]), rtol=1e-6, atol=1e-5)
        np.testing.assert_array_equal(road[: 25 * 20 + 1], core.road_seen(i, p, 25 * 20 + 1))
        assert np.all(road[offsets[-1] : 25 * 20 + 1, :2] == road[offsets[-1], :2])  # nothing seen beyond P
    with pytest.raises(ValueError, match="n must be a whole number of road samples"):
        core.road_seen(0, p, 0)
    with pytest.raises(ValueError, match=r"i must be a plant index within \[0, 1\]"):
        core.road_seen(2, p, 10)
    with pytest.raises(ValueError, match="preview_s must be within"):
        core.road_seen(0, -0.1, 10)
    other = make_core(2, "numpy", action_mode="absolute", preview_s=p, preview_points=k, preview_tracks=2)
    with pytest.raises(ValueError, match="clone_from needs cores with the same plant parameters"):
        other.clone_from(core, 0, [0])
