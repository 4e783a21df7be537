"""NSSSeat-v0: Gymnasium and SB3 conformance, seeding, the vector forms' equality, bad input, fuzzing."""

import copy
import pickle
import warnings

import gymnasium as gym
import numpy as np
import pytest

import nss_gym  # noqa: F401  (registers NSSSeat-v0)
from nss_gym.envs import NSSSeatEnv, NSSSeatSB3VecEnv, NSSSeatVectorEnv

SHORT = {"episode_s": 6.0}  # 300 steps: episodes end within the tests


def rollout(env, seed, n_steps, actions):
    obs, _ = env.reset(seed=seed)
    out = [obs]
    rewards = []
    for k in range(n_steps):
        obs, r, term, trunc, _ = env.step(actions[k])
        out.append(obs)
        rewards.append(r)
        if term or trunc:
            obs, _ = env.reset()
            out.append(obs)
    return np.array(out), np.array(rewards)


def test_gymnasium_check_env_passes_without_warnings():
    from gymnasium.utils.env_checker import check_env

    with warnings.catch_warnings(record=True) as w:
        warnings.simplefilter("always")
        check_env(gym.make("NSSSeat-v0", render_mode="rgb_array").unwrapped)
    assert [str(x.message) for x in w] == []


def test_sb3_check_env_passes_without_warnings():
    from stable_baselines3.common.env_checker import check_env

    with warnings.catch_warnings(record=True) as w:
        warnings.simplefilter("always")
        check_env(NSSSeatEnv())
    assert [str(x.message) for x in w] == []


def test_registration_make_and_make_vec():
    env = gym.make("NSSSeat-v0")
    assert env.spec.max_episode_steps is None  # the env truncates itself, after episode_s * control_hz steps
    env2 = gym.make("nss_gym:NSSSeat-v0")
    assert isinstance(env2.unwrapped, NSSSeatEnv)
    venv = gym.make_vec("NSSSeat-v0", num_envs=3)
    assert isinstance(venv.unwrapped if hasattr(venv, "unwrapped") else venv, NSSSeatVectorEnv)
    obs, _ = venv.reset(seed=0)
    assert obs.shape == (3, 6) and obs.dtype == np.float32


def _episode_steps(step, reset, action):
    reset()
    for k in range(1, 10**5):
        out = step(action)
        if np.any(out[3] if len(out) == 5 else out[2]):
            return k
    raise AssertionError("no episode end")


@pytest.mark.parametrize(
    ("kwargs", "steps"),
    [
        ({}, 1000),
        ({"episode_s": 60.0}, 3000),
        ({"control_hz": 100.0}, 2000),
        ({"episode_s": 6.0, "control_hz": 25.0}, 150),
    ],
)
def test_episode_length_is_episode_s_times_control_hz_through_every_maker(kwargs, steps):
    """gym.make, make_vec (the vector entry point and sync copies of gym.make) and the SB3 VecEnv end the
    episode after episode_s * control_hz steps: no registered limit cuts it short or lengthens it."""
    from nss_gym.envs import NSSSeatSB3VecEnv

    a = np.zeros(1, dtype=np.float32)
    env = gym.make("NSSSeat-v0", **kwargs)
    assert _episode_steps(env.step, lambda: env.reset(seed=0), a) == steps
    for mode in ("vector_entry_point", "sync"):
        venv = gym.make_vec("NSSSeat-v0", num_envs=2, vectorization_mode=mode, **kwargs)
        assert _episode_steps(venv.step, lambda v=venv: v.reset(seed=0), np.zeros((2, 1), np.float32)) == steps, mode
    sb3 = NSSSeatSB3VecEnv(2, **kwargs)
    assert _episode_steps(sb3.step, sb3.reset, np.zeros((2, 1), np.float32)) == steps


def test_seeded_rollouts_are_identical_and_seeds_differ():
    acts = np.random.default_rng(0).uniform(-1, 1, (50, 1)).astype(np.float32)
    a, ra = rollout(NSSSeatEnv(**SHORT), 3, 50, acts)
    b, rb = rollout(NSSSeatEnv(**SHORT), 3, 50, acts)
    c, _ = rollout(NSSSeatEnv(**SHORT), 4, 50, acts)
    np.testing.assert_array_equal(a, b)
    np.testing.assert_array_equal(ra, rb)
    assert not np.array_equal(a, c)


def test_single_vector_and_sb3_forms_give_the_same_trajectories():
    """Across an episode boundary (NEXT_STEP autoreset for Gymnasium, same-step for SB3)."""
    n, steps, seed = 3, 320, 11
    acts = np.random.default_rng(1).uniform(-1, 1, (steps + 1, n, 1)).astype(np.float32)
    singles = []
    for i in range(n):
        env = NSSSeatEnv(**SHORT)
        obs, _ = env.reset(seed=seed + i)
        traj, rew, k = [obs], [], 0
        while len(rew) < steps:
            obs, r, term, trunc, _ = env.step(acts[k, i])
            k += 1
            traj.append(obs)
            rew.append(r)
            if term or trunc:
                obs, _ = env.reset()
                traj.append(obs)
                k += 1  # the vector env spends one step on the reset (NEXT_STEP)
        singles.append((np.array(traj), np.array(rew)))

    venv = NSSSeatVectorEnv(num_envs=n, **SHORT)
    obs, _ = venv.reset(seed=seed)
    vt, vr, vd = [obs], [], []
    for k in range(steps + 1):
        obs, r, term, trunc, _ = venv.step(acts[k])
        vt.append(obs)
        vr.append(r)
        vd.append(term | trunc)
    vt, vr = np.array(vt), np.array(vr)
    for i in range(n):
        traj, rew = singles[i]
        # the vector trajectory has the same observations in the same order (reset obs replace a step)
        np.testing.assert_allclose(vt[: len(traj), i], traj, rtol=1e-5, atol=1e-6)
        after_end = [k for k in range(1, len(vr)) if vd[k - 1][i]]
        assert after_end and all(vr[k, i] == 0.0 and not vd[k][i] for k in after_end)  # NEXT_STEP's reset step
        nonzero = [r for k, r in enumerate(vr[:, i]) if not (k > 0 and vd[k - 1][i])]
        np.testing.assert_allclose(nonzero[: len(rew)], rew, rtol=1e-6, atol=1e-9)

    sb3 = NSSSeatSB3VecEnv(num_envs=n, **SHORT)
    sb3.seed(seed)
    obs = sb3.reset()
    st, sr = [obs], []
    k = 0
    for _ in range(steps):
        sb3.step_async(acts[k])
        obs, r, done, infos = sb3.step_wait()
        sr.append(r)
        st.append(obs)
        k += 1
        if done.any():
            k += 1  # keep the action stream aligned with the NEXT_STEP form
            for i in np.flatnonzero(done):
                assert infos[i]["TimeLimit.truncated"]
                np.testing.assert_allclose(infos[i]["terminal_observation"], singles[i][0][300], rtol=1e-5, atol=1e-6)
    st, sr = np.array(st), np.array(sr)
    for i in range(n):
        traj, rew = singles[i]
        np.testing.assert_allclose(sr[:, i], rew[: len(sr)], rtol=1e-5, atol=1e-6)
        np.testing.assert_allclose(st[:300, i], traj[:300], rtol=1e-5, atol=1e-6)


def test_noisy_guarded_single_and_vector_envs_agree_across_an_episode_boundary():
    """Sensor noise is drawn at reset (the first observation) and at each step from the plant's own generator,
    and the guard reads the noisy sensors: sub-env i of the vector env must still be the single env seeded s+i."""
    kw = dict(episode_s=6.0, sensor_noise=True, weighted_obs=True, action_mode="residual", guard=True)
    n, seed = 2, 3
    venv = NSSSeatVectorEnv(num_envs=n, **kw)
    v_obs, _ = venv.reset(seed=seed)
    singles = [NSSSeatEnv(**kw) for _ in range(n)]
    for i, env in enumerate(singles):
        np.testing.assert_array_equal(env.reset(seed=seed + i)[0], v_obs[i])
    rng = np.random.default_rng(0)
    ended = [False] * n
    for _ in range(330):  # past the 300-step episode, into the next
        a = rng.uniform(-1, 1, (n, 1)).astype(np.float32)
        v_obs, v_r, _, _, _ = venv.step(a)
        for i, env in enumerate(singles):
            if ended[i]:  # the vector env spends this step on the reset (NEXT_STEP)
                obs, _ = env.reset()
                ended[i] = False
            else:
                obs, r, term, trunc, _ = env.step(a[i])
                ended[i] = term or trunc
                assert r == v_r[i]
            np.testing.assert_array_equal(obs, v_obs[i])


def test_single_env_info_is_the_vector_envs_in_python_scalars():
    """NSSSeatEnv builds its info key by key (SeatCore.step_single); it must say what the batched step says."""
    env = NSSSeatEnv(**SHORT, action_mode="residual", guard=True, guard_travel_mm=5.0)
    venv = NSSSeatVectorEnv(num_envs=1, **SHORT, action_mode="residual", guard=True, guard_travel_mm=5.0)
    env.reset(seed=4)
    venv.reset(seed=4)
    rng = np.random.default_rng(2)
    guarded = 0
    for _ in range(60):
        a = rng.uniform(-1, 1, 1).astype(np.float32)
        obs, r, term, trunc, info = env.step(a)
        v_obs, v_r, v_term, v_trunc, v_info = venv.step(a[None])
        np.testing.assert_array_equal(obs, v_obs[0])
        assert (r, term, trunc) == (v_r[0], v_term[0], v_trunc[0])
        assert set(info) == set(v_info)
        for key, value in info.items():
            if key == "scenario":
                assert value == v_info[key][0]
            else:
                assert type(value) in (float, bool) and value == v_info[key][0], key
        guarded += info["guard_active"]
    assert 0 < guarded < 60


@pytest.mark.parametrize("action", [np.zeros(2, dtype=np.float32), [[0.1, 0.2]], []])
def test_an_action_of_the_wrong_size_or_kind_raises(action):
    env = NSSSeatEnv(**SHORT)
    env.reset(seed=0)
    with pytest.raises(ValueError, match="action must hold 1 number"):
        env.step(action)


@pytest.mark.parametrize("kwargs", [{}, {"action_mode": "residual", "reward_baseline": "passive"}])
def test_env_pickles_and_deepcopies(kwargs):
    """A clone steps as the original, and goes on doing so across a reset to another passenger (the core's
    per-plant arrays are views the kernel shares: a clone must share them the same way)."""
    env = NSSSeatEnv(**SHORT, **kwargs)
    env.reset(seed=5)
    env.step(np.array([0.1], dtype=np.float32))
    for clone in (lambda e: pickle.loads(pickle.dumps(e)), copy.deepcopy):
        twin = clone(env)
        for k in range(6):
            if k == 3:
                opts = {"mass_kg": 130.0, "road_class": "C", "road_seed": 7}
                np.testing.assert_array_equal(env.reset(options=opts)[0], twin.reset(options=opts)[0])
            a = env.step(np.array([0.3], dtype=np.float32))
            b = twin.step(np.array([0.3], dtype=np.float32))
            np.testing.assert_array_equal(a[0], b[0])
            assert a[1:4] == b[1:4] and a[4] == b[4]
        assert twin.unwrapped._core.mass[0] == 130.0


def test_options_set_the_scenario_exactly():
    env = NSSSeatEnv()
    _, info = env.reset(seed=0, options={"road_class": "C", "speed_kmh": 55.0, "mass_kg": 82.5, "bump": True})
    expected = {
        "road_class": "C",
        "speed_kmh": 55.0,
        "mass_kg": 82.5,
        "bump": True,
        "plant_index": None,
        "valve_time_constant_s": 0.05,
    }
    assert info["scenario"] == expected
    obs, _ = env.reset(seed=0, options={"mass_kg": 75.0})
    assert obs[5] == pytest.approx(3.77, abs=0.01)  # the air spring is levelled for the mass


def test_valve_lag_and_action_mapping():
    env = NSSSeatEnv()
    obs, _ = env.reset(seed=0)
    assert obs[4] == pytest.approx(1.01325, abs=1e-5)  # vented at reset
    obs, *_ = env.step(np.array([1.0], dtype=np.float32))  # full command: 8 bar abs through a 50 ms lag
    expect = 1.01325 + (8.0 - 1.01325) * (1 - np.exp(-0.02 / 0.05))
    assert obs[4] == pytest.approx(expect, rel=1e-4)
    for _ in range(25):
        obs, *_ = env.step(np.array([5.0], dtype=np.float32))  # clipped to +1
    assert obs[4] == pytest.approx(8.0, rel=1e-3)


def test_the_vector_env_renders_one_frame_per_sub_env():
    """As Gymnasium's vector envs: a tuple of num_envs frames, each of its own plant (two plants on other roads
    draw other pictures)."""
    venv = NSSSeatVectorEnv(num_envs=2, render_mode="rgb_array", episode_s=6.0, road_classes="D")
    venv.reset(seed=0)
    for _ in range(30):
        venv.step(np.array([[1.0], [-1.0]], dtype=np.float32))
    frames = venv.render()
    assert isinstance(frames, tuple) and len(frames) == 2 and all(f.shape == (360, 640, 3) for f in frames)
    assert not np.array_equal(frames[0], frames[1])
    venv.close()


def test_rendering_returns_frames_and_record_video_works(tmp_path):
    env = gym.make("NSSSeat-v0", render_mode="rgb_array", episode_s=6.0, max_episode_steps=300)
    env.reset(seed=0)
    frame = env.render()
    assert frame.shape == (360, 640, 3) and frame.dtype == np.uint8 and frame.std() > 0
    env = gym.wrappers.RecordVideo(env, str(tmp_path / "video"), episode_trigger=lambda e: True)
    env.reset(seed=0)
    for _ in range(10):
        env.step(env.action_space.sample())
    env.close()
    videos = list((tmp_path / "video").glob("*.mp4"))
    assert len(videos) == 1 and videos[0].stat().st_size > 1000


@pytest.mark.parametrize(
    ("kwargs", "msg"),
    [
        ({"wheels": 4}, "unknown NSSSeat-v0 arguments"),
        ({"road_classes": "AZ"}, "road_classes must be letters from ABCDEFGH"),
        ({"mass_range_kg": (20.0, 90.0)}, r"\[40, 150\] kg"),
        ({"max_pressure_bar": 15.0}, "max_pressure_bar must be within"),
        ({"control_hz": 33.0}, "control_hz must be within"),
    ],
)
def test_bad_constructor_arguments_raise(kwargs, msg):
    with pytest.raises(ValueError, match=msg):
        NSSSeatEnv(**kwargs)


@pytest.mark.parametrize(
    ("options", "msg"),
    [
        ({"roughness": 1}, "unknown reset options"),
        ({"road_class": "J"}, "A, B, C, D, E, F, G, H"),
        ({"mass_kg": 200.0}, r"\[40, 150\] kg"),
        ({"speed_kmh": -5.0}, r"\[1, 200\] km/h"),
        ({"bump": "yes"}, "bump must be a bool"),
    ],
)
def test_bad_options_raise(options, msg):
    with pytest.raises(ValueError, match=msg):
        NSSSeatEnv().reset(seed=0, options=options)


def test_non_finite_action_raises():
    env = NSSSeatEnv()
    env.reset(seed=0)
    with pytest.raises(ValueError, match="finite"):
        env.step(np.array([np.nan], dtype=np.float32))


@pytest.mark.parametrize("baseline", ["none", "passive"])
@pytest.mark.parametrize("backend", ["numba", "numpy"])
def test_a_refused_step_leaves_the_episode_as_if_it_had_not_been_asked_for(backend, baseline):
    """A non-finite action is refused before anything moves: the sensor-noise generator, the road windows and the
    passive twin, so the episode after it is the one without it, observation for observation and reward too."""
    kw = {"backend": backend, "sensor_noise": True, "reward_baseline": baseline, "episode_s": 6.0}

    def episode(refuse: bool):
        env = NSSSeatVectorEnv(num_envs=2, **kw)
        env.reset(seed=3)
        seen = []
        for k in range(6):
            if refuse and k == 2:
                with pytest.raises(ValueError, match="finite"):
                    env.step(np.array([[np.nan], [0.0]], dtype=np.float32))
            obs, r, *_ = env.step(np.full((2, 1), 0.2, dtype=np.float32))
            seen.append(np.concatenate([obs.ravel(), r]))
        return np.array(seen)

    np.testing.assert_array_equal(episode(True), episode(False))


def test_fuzz_random_and_extreme_actions_stay_finite():
    venv = NSSSeatVectorEnv(
        num_envs=8, episode_s=6.0, road_classes="ABCDEFGH", mass_range_kg=(40.0, 150.0), bump_probability=0.5
    )
    obs, _ = venv.reset(seed=123)
    rng = np.random.default_rng(0)
    lo, hi = venv.single_observation_space.low, venv.single_observation_space.high
    for k in range(700):  # two episodes and more, with autoresets
        mode = k % 3
        a = rng.uniform(-1, 1, (8, 1)) if mode == 0 else np.full((8, 1), 1e6 if mode == 1 else -1e6)
        obs, r, term, _, _ = venv.step(a.astype(np.float32))
        assert np.all(np.isfinite(obs)) and np.all(np.isfinite(r))
        assert np.all(obs >= lo) and np.all(obs <= hi)
        assert not term.any()


def test_sensor_noise_and_weighted_observation_options():
    clean, _ = NSSSeatEnv().reset(seed=2)
    noisy_env = NSSSeatEnv(sensor_noise=True)
    noisy, _ = noisy_env.reset(seed=2)
    again, _ = NSSSeatEnv(sensor_noise=True).reset(seed=2)
    assert not np.array_equal(clean, noisy)
    np.testing.assert_array_equal(noisy, again)  # the noise is drawn from the env's seeded generator
    assert abs(noisy[4] - clean[4]) < 0.1  # 0.01 bar std
    env = NSSSeatEnv(weighted_obs=True)
    obs, _ = env.reset(seed=0)
    assert obs.shape == (7,) and env.observation_space.contains(obs)
    for _ in range(20):
        obs, _, _, _, info = env.step(np.array([0.0], dtype=np.float32))
    assert obs[6] == pytest.approx(info["aw_m_s2"], rel=1e-5)  # the streaming Wk output


def test_residual_action_zero_is_the_passive_optimum():
    """action_mode="residual": a = 0 is the paper's fixed optimum for the mass, step for step."""
    from nss_gym.isolator import optimum_pressure_pa

    opts = {"road_class": "C", "mass_kg": 82.0}
    res, ab = gym.make("NSSSeat-v0", action_mode="residual"), gym.make("NSSSeat-v0")
    o1, _ = res.reset(seed=3, options=opts)
    o2, _ = ab.reset(seed=3, options=opts)
    core = ab.unwrapped._core
    a_opt = core.action_from_pressure([optimum_pressure_pa(82.0, core.cfg.plant.isolator)])[0]
    assert -1 < a_opt[0] < 1
    for _ in range(200):
        o1, r1, *_, i1 = res.step(np.zeros(1))
        o2, r2, *_ = ab.step(a_opt)
    np.testing.assert_allclose(o1, o2, rtol=1e-6, atol=1e-6)
    assert r1 == pytest.approx(r2, rel=1e-9)
    assert i1["pla_pressure_bar"] == pytest.approx(optimum_pressure_pa(82.0, core.cfg.plant.isolator) / 1e5, rel=1e-3)
    # +-1 spans residual_range_bar around the optimum, within [ambient, max_pressure_bar]
    c = res.unwrapped._core
    np.testing.assert_allclose(c.command_pa(np.array([[1.0]])), min(c.p_opt[0] + 2e5, c.pmax))
    np.testing.assert_allclose(c.action_from_pressure(c.command_pa(np.array([[-0.3]]))), [[-0.3]])


def test_passive_baseline_reward_is_zero_for_the_passive_action_and_rewards_doing_better():
    """reward_baseline="passive": the comfort term is measured against the fixed optimum on the same road."""
    from nss_gym.envs import NSSSeatSB3VecEnv

    kw = {"action_mode": "residual", "episode_s": 6.0, "end_stop_penalty": 0.0}
    env = NSSSeatSB3VecEnv(4, reward_baseline="passive", **kw)
    env.seed(0)
    obs = env.reset()
    total0 = sum(env.step(np.zeros((4, 1)))[1] for _ in range(100))
    np.testing.assert_array_equal(total0, 0.0)
    # a law that lowers the Wk rms (it cancels the seat acceleration with the NSS force) scores above zero,
    # and the reward differs from the plain env's by the twin's cost alone
    plain = NSSSeatSB3VecEnv(4, **kw)
    plain.seed(0)
    env.reset(), plain.reset()
    obs = env.reset()
    gain, raw = np.zeros(4), np.zeros(4)
    for _ in range(250):
        a = -np.sign(obs[:, 2:3] * obs[:, 0:1])
        obs, r, _, _ = env.step(a)
        raw += plain.step(a)[1]
        gain += r
    assert np.all(gain > 0) and np.all(raw < 0)


def test_per_road_reward_reference():
    from nss_gym.envs.core import ROAD_REFERENCE_M_S2

    env = gym.make("NSSSeat-v0", reward_per_road=True)
    env.reset(seed=0, options={"road_class": "D"})
    assert env.unwrapped._core.a_ref[0] == ROAD_REFERENCE_M_S2["D"]
    env.reset(seed=0, options={"road_class": "A"})
    assert env.unwrapped._core.a_ref[0] == ROAD_REFERENCE_M_S2["A"]
    assert list(ROAD_REFERENCE_M_S2.values()) == sorted(ROAD_REFERENCE_M_S2.values())  # rougher roads, more


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"action_mode": "relative"}, "action_mode must be one of"),
        ({"residual_range_bar": 0.0}, "residual_range_bar must be within"),
        ({"reward_baseline": "zero"}, "reward_baseline must be one of"),
        ({"reward_per_road": "yes"}, "reward_per_road must be a bool"),
        ({"travel_soft_limit_mm": 45.0}, r"travel_soft_limit_mm must be within \(0, 40\) mm"),
        ({"travel_penalty": -1.0}, r"travel_penalty must be within \[0, 1000\]"),
        ({"peak_penalty": 1.0}, "peak_penalty > 0 needs reward_baseline='passive'"),
        ({"penalty_baseline": "twin"}, "penalty_baseline must be one of"),
        ({"penalty_baseline": "passive"}, "penalty_baseline='passive' needs reward_baseline='passive'"),
    ],
)
def test_new_arguments_are_checked(kwargs, message):
    with pytest.raises(ValueError, match=message):
        gym.make("NSSSeat-v0", **kwargs)


def test_sb3_env_pins_scenarios_at_every_reset():
    from nss_gym.envs import NSSSeatSB3VecEnv

    scen = [
        {"road_class": "B", "mass_kg": 61.0, "road_seed": 5, "speed_kmh": 95.0},
        {"road_class": "D", "mass_kg": 89.0},
    ]
    env = NSSSeatSB3VecEnv(2, scenarios=scen, episode_s=6.0)
    env.seed(0)
    env.reset()
    first = env.core.roads.copy()
    for _ in range(300):  # past the end of an episode: the automatic reset keeps the scenario
        _, _, done, _ = env.step(np.zeros((2, 1)))
    assert done.all() and env.core.steps.max() == 0  # both ended at 300 steps and started over
    assert [s["road_class"] for s in env.core.scenario] == ["B", "D"]
    assert [s["mass_kg"] for s in env.core.scenario] == [61.0, 89.0]
    np.testing.assert_array_equal(env.core.roads[0], first[0])  # road_seed pinned too
    with pytest.raises(ValueError, match="scenarios must hold num_envs"):
        NSSSeatSB3VecEnv(3, scenarios=scen)


def test_travel_and_peak_penalties_cost_only_what_they_name():
    """The soft travel wall costs only beyond its limit; the peak term only above the passive twin's peak."""
    kw = {"action_mode": "residual", "episode_s": 6.0, "reward_baseline": "passive", "end_stop_penalty": 0.0}
    opts = {"road_class": "D", "mass_kg": 75.0}
    soft = gym.make("NSSSeat-v0", travel_penalty=1.0, travel_soft_limit_mm=1.0, **kw)
    soft.reset(seed=0, options=opts)
    costs, travel = [], []
    for _ in range(200):
        *_, info = soft.step(np.zeros(1))
        costs.append(info["end_stop_cost"])
        travel.append(abs(info["zs_m"]))
    costs, travel = np.array(costs), np.array(travel)
    assert np.all((costs > 0) == (travel > 1e-3))
    np.testing.assert_allclose(costs, np.maximum(travel - 1e-3, 0) ** 2 / (0.039**2), rtol=1e-9)
    peak = gym.make("NSSSeat-v0", peak_penalty=1.0, **kw)
    peak.reset(seed=0, options=opts)
    assert all(peak.step(np.zeros(1))[4]["end_stop_cost"] == 0.0 for _ in range(100))  # the twin's own peaks
    peak.reset(seed=0, options=opts)
    assert any(peak.step(np.ones(1))[4]["end_stop_cost"] > 0.0 for _ in range(100))  # +2 bar: a softer seat


def test_penalty_baseline_charges_only_the_penalties_the_pressure_changed():
    """penalty_baseline="passive": each step's end-stop and travel cost is the agent's less the passive seat's on
    the same road (run apart, at a = 0), so a = 0 costs nothing however often the road forces the end stops."""
    kw = dict(episode_s=6.0, action_mode="residual", reward_baseline="passive", end_stop_penalty=60.0,
              travel_penalty=60.0, travel_soft_limit_mm=25.0)  # fmt: skip
    opts = {"road_class": "E", "speed_kmh": 50.0, "mass_kg": 110.0, "road_seed": 3}
    against, whole, passive = NSSSeatEnv(penalty_baseline="passive", **kw), NSSSeatEnv(**kw), NSSSeatEnv(**kw)
    for env in (against, whole, passive):
        env.reset(seed=0, options=opts)
    contacts, moved, rng = 0, 0, np.random.default_rng(0)
    for _ in range(300):
        a = rng.uniform(-1.0, 1.0, 1).astype(np.float32)
        _, r_against, *_, info = against.step(a)
        _, r_whole, *_, info_whole = whole.step(a)
        *_, info_passive = passive.step(np.zeros(1, dtype=np.float32))
        contacts += info_passive["end_stop"]
        moved += info_whole["end_stop_cost"] != info_passive["end_stop_cost"]
        assert info["end_stop_cost"] == pytest.approx(
            info_whole["end_stop_cost"] - info_passive["end_stop_cost"], rel=1e-12, abs=1e-9
        )
        assert r_against == pytest.approx(r_whole + info_passive["end_stop_cost"], rel=1e-12, abs=1e-9)
    assert contacts > 0 and moved > 0  # the road forces end stops on the passive seat, and the actions move them
    against.reset(seed=0, options=opts)
    assert all(against.step(np.zeros(1, dtype=np.float32))[4]["end_stop_cost"] == 0.0 for _ in range(300))


@pytest.mark.parametrize("shock_rule", [True, False])
def test_guard_overrides_only_where_it_says(shock_rule):
    """guard=True: P_opt - guard_stiffen_bar when the seat heads for an end stop, P_opt on a shock (unless
    guard_shock=False: then a shock is like any other step), else the agent's own command."""
    env = gym.make("NSSSeat-v0", action_mode="residual", guard=True, guard_shock=shock_rule)
    env.reset(seed=0, options={"road_class": "D", "mass_kg": 90.0})
    core = env.unwrapped._core
    cfg = core.cfg
    seen = {"travel": 0, "shock": 0, "free": 0}
    shocks_let_through = 0
    for _ in range(1000):
        s = core._sensors[0].astype(float)
        *_, info = env.step(np.ones(1))  # always ask for the softest seat
        ahead = s[0] + 1e3 * s[1] * cfg.guard_horizon_s
        travel = abs(ahead) > cfg.guard_travel_mm and s[0] * s[1] > 0
        shock = abs(s[3]) > cfg.guard_shock_m_s2
        shocks_let_through += shock and not shock_rule
        shock = shock and shock_rule
        cmd = info["pla_command_bar"]
        if shock:
            assert cmd == pytest.approx(core.p_opt[0] / 1e5)
            seen["shock"] += 1
        elif travel:
            assert cmd == pytest.approx(core.p_opt[0] / 1e5 - cfg.guard_stiffen_bar)
            seen["travel"] += 1
        else:
            assert cmd == pytest.approx(min(core.p_opt[0] / 1e5 + cfg.residual_range_bar, cfg.max_pressure_bar))
            seen["free"] += 1
        assert info["guard_active"] == (travel or shock)
    assert all(v > 0 for k, v in seen.items() if shock_rule or k != "shock"), seen
    assert shocks_let_through > 0 or shock_rule  # without the rule, shocks were met and left to the agent
    with pytest.raises(ValueError, match="guard=True needs action_mode='residual'"):
        gym.make("NSSSeat-v0", guard=True)


def test_every_argument_is_in_the_docstring_table():
    from dataclasses import fields

    from nss_gym.envs.core import EnvConfig

    doc = NSSSeatEnv.__doc__
    assert [f.name for f in fields(EnvConfig) if f.name != "plant_set" and f"| {f.name} |" not in doc] == []


def test_plant_ensemble_members_drawn_at_reset_or_chosen():
    from nss_gym import ensemble
    from nss_gym.params import seat_values

    env = gym.make("NSSSeat-v0", plant="ensemble", episode_s=6.0)
    seen = set()
    for seed in range(12):
        _, info = env.reset(seed=seed)
        k = info["scenario"]["plant_index"]
        assert 0 <= k < ensemble.size()
        np.testing.assert_allclose(env.unwrapped._core.seat[:, 0], ensemble.seat_values(k))
        seen.add(k)
    assert len(seen) >= 3  # drawn, not fixed
    _, info = env.reset(seed=0, options={"plant_index": 2})
    assert info["scenario"]["plant_index"] == 2
    for bad in (ensemble.size(), -1, 1.5, "0", True):
        with pytest.raises(ValueError, match="plant_index must be an integer within"):
            env.reset(seed=0, options={"plant_index": bad})
    nominal = gym.make("NSSSeat-v0", episode_s=6.0)
    _, info = nominal.reset(seed=0)
    assert info["scenario"]["plant_index"] is None
    np.testing.assert_allclose(nominal.unwrapped._core.seat[:, 0], seat_values(nominal.unwrapped.config.plant.isolator))
    with pytest.raises(ValueError, match="plant_index needs the plant ensemble"):
        nominal.reset(seed=0, options={"plant_index": 0})
    with pytest.raises(ValueError, match="plant must be one of"):
        gym.make("NSSSeat-v0", plant="bogus")


def test_road_scale_sets_the_iso_amplitude_of_the_episode_roads():
    """Road amplitude goes as sqrt(scale) (Eq 16: the PSD is linear in it); the classes left out keep the fit's."""
    from nss_gym.road import PAPER_ROAD_SCALE

    opts = {"road_class": "C", "road_seed": 5, "speed_kmh": 90.0}
    roads = {}
    for scale in (None, {"C": 2.0}, {"A": 2.0}):
        env = NSSSeatEnv(episode_s=6.0, road_scale=scale)
        env.reset(seed=0, options=opts)
        roads[str(scale)] = env._core.roads[0].copy()
    ratio = np.std(roads["{'C': 2.0}"]) / np.std(roads["None"])
    assert ratio == pytest.approx(np.sqrt(2.0 / PAPER_ROAD_SCALE["C"]), rel=1e-9)
    np.testing.assert_array_equal(roads["{'A': 2.0}"], roads["None"])
    for bad in ({"C": 3.0}, {"Z": 1.0}, [1.0], {"C": "1"}):
        with pytest.raises(ValueError, match="road_scale must map road classes"):
            NSSSeatEnv(road_scale=bad)


def test_flat_bump_episodes_are_table3s_scenario():
    """flat_bump_probability draws Table 3's scenario (a flat road, the Eq 17 bump met 0.5-2 s after reset, at
    30-50 km/h, rewarded with class A's a_ref) in that share of the episodes, never against what an option sets,
    and the road of every other episode as before, bit for bit."""
    env = NSSSeatEnv(episode_s=6.0, flat_bump_probability=0.5, reward_per_road=True)
    before = NSSSeatEnv(episode_s=6.0, reward_per_road=True)
    flat = []
    for seed in range(40):
        _, info = env.reset(seed=seed)
        sc = env.unwrapped._core.scenario[0]
        if sc["flat_road"]:
            flat.append(sc["speed_kmh"])
            assert sc["bump"] and sc["road_class"] == "A" and 0.5 <= sc["bump_at_s"] <= 2.0
            assert env.unwrapped._core.a_ref[0] == 0.111
            assert not np.any(env.unwrapped._core.roads[0][: int(0.4 * 1000)])  # flat before the bump
        else:
            _, ref = before.reset(seed=seed)
            assert info["scenario"] == ref["scenario"]
            np.testing.assert_array_equal(env.unwrapped._core.roads[0], before.unwrapped._core.roads[0])
    assert 10 <= len(flat) <= 30 and 30.0 <= min(flat) and max(flat) <= 50.0 and max(flat) - min(flat) > 10.0
    for opts in ({"road_class": "C"}, {"speed_kmh": 80.0}, {"bump": False}, {"flat_road": False}):
        for seed in range(10):
            env.reset(seed=seed, options=opts)
            assert not env.unwrapped._core.scenario[0]["flat_road"]
    with pytest.raises(ValueError, match=r"^flat_bump_probability must be within \[0, 1\]"):
        NSSSeatEnv(flat_bump_probability=1.5)


def test_valve_lag_drawn_within_its_spread_or_chosen():
    """valve_jitter draws each episode's valve lag within +-spread of nominal; the option pins it; the pressure's
    step response follows the lag drawn (63 % of a step after one time constant)."""
    env = NSSSeatEnv(episode_s=6.0, valve_jitter=0.5, action_mode="residual")
    taus = []
    for seed in range(20):
        _, info = env.reset(seed=seed, options={"flat_road": True})
        taus.append(info["scenario"]["valve_time_constant_s"])
    assert 0.025 <= min(taus) < 0.035 and 0.065 < max(taus) <= 0.075
    for tau in (0.025, 0.075):
        _, info = env.reset(seed=0, options={"flat_road": True, "valve_time_constant_s": tau})
        assert info["scenario"]["valve_time_constant_s"] == tau
        core = env._core
        p0, target = core.pressure[0], core.p_opt[0]
        steps = round(tau * env.config.control_hz) if tau * env.config.control_hz >= 1 else 1
        for _ in range(steps):
            env.step(np.zeros(1))
        t = steps / env.config.control_hz
        expected = 1.0 - np.exp(-t / tau)
        assert (core.pressure[0] - p0) / (target - p0) == pytest.approx(expected, abs=1e-3)
    nominal = NSSSeatEnv(episode_s=6.0)
    assert {nominal.reset(seed=s)[1]["scenario"]["valve_time_constant_s"] for s in range(3)} == {0.05}
    for bad in (0.0, -0.01, 3.0, "0.05", True):
        with pytest.raises(ValueError, match="valve_time_constant_s must be within"):
            env.reset(seed=0, options={"valve_time_constant_s": bad})
    for bad in (-0.1, 0.95, "0.5"):
        with pytest.raises(ValueError, match="valve_jitter must be within"):
            NSSSeatEnv(valve_jitter=bad)


def test_peak_penalty_sums_to_the_episode_peaks_excess_over_the_passive_twin():
    """An episode's peak-penalty charges add up to peak_penalty * max(P - P_passive, 0) / a_ref, with P the
    agent's peak |z_p''| over the episode and P_passive that of the passive seat on the same road (run apart)."""
    opts = {"road_class": "D", "mass_kg": 75.0, "bump_at_s": 2.0, "road_seed": 3}
    kw = dict(episode_s=6.0, action_mode="residual", reward_baseline="passive", end_stop_penalty=0.0)
    env = NSSSeatEnv(peak_penalty=2.0, **kw)
    passive = NSSSeatEnv(**kw)
    env.reset(seed=0, options=opts)
    passive.reset(seed=0, options=opts)
    charged, peak, peak_passive, done = 0.0, 0.0, 0.0, False
    while not done:
        *_, trunc, info = env.step(np.ones(1))  # the softest seat: higher peaks over the bump
        *_, info_p = passive.step(np.zeros(1))
        charged += info["end_stop_cost"]
        peak, peak_passive = max(peak, info["seat_acc_peak_m_s2"]), max(peak_passive, info_p["seat_acc_peak_m_s2"])
        done = trunc
    assert peak > peak_passive  # the case the penalty is for
    a_ref = env.config.reward_reference_m_s2
    assert charged == pytest.approx(2.0 * (peak - peak_passive) / a_ref, rel=1e-9)


def test_sensor_noise_is_the_episode_s_own_stream_with_the_stated_spread():
    """Each episode's noise comes from a generator of its own, drawn NOISE_CHUNK steps at a time: the plant's
    generator gives it one number, so the next episode's scenario is the same however long this one ran; each
    reading's noise has the std ``NOISE_STD`` says, and no row of a block is given twice."""
    from nss_gym.envs.core import NOISE_STD, EnvConfig, SeatCore
    from nss_gym.envs.noise import NOISE_CHUNK

    scenarios = []
    for episode_s in (6.0, 7.3):
        core = SeatCore(1, EnvConfig(sensor_noise=True, episode_s=episode_s))
        core.rngs[0] = np.random.default_rng(4)
        core.reset_plants([0])
        for _ in range(core.cfg.max_episode_steps):
            core.step(np.zeros(1))
        core.reset_plants([0])
        scenarios.append(dict(core.scenario[0]))
    assert scenarios[0] == scenarios[1]
    core = SeatCore(2, EnvConfig(sensor_noise=True, weighted_obs=True))
    core.rngs = [np.random.default_rng(4), np.random.default_rng(5)]
    core.reset_plants([0, 1])
    draws = np.array([core._draw_noise(np.array([True, True])) for _ in range(20 * NOISE_CHUNK)])  # (steps, 2, 7)
    np.testing.assert_allclose(draws.std(axis=0), np.tile((*NOISE_STD, 0.02), (2, 1)), rtol=0.1)
    assert len(np.unique(draws[:, 0, 0])) == draws.shape[0]  # fresh numbers every step, blocks included
    assert not np.array_equal(draws[:, 0], draws[:, 1])
