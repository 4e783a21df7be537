"""Every bad input to the envs is a one-line ValueError naming it and its valid range, never a NaN reward, a
ZeroDivisionError, a silent reshape or a silent coercion of a string or a bool; numpy scalars are accepted."""

import math
import sys

import numpy as np
import pytest

from agents import training as train
from nss_gym.envs import NSSSeatEnv, NSSSeatSB3VecEnv, NSSSeatVectorEnv
from nss_gym.envs.core import EnvConfig

SHORT = {"episode_s": 6.0}
INF, NAN = float("inf"), float("nan")

# -- 8. constructor arguments --------------------------------------------------------------------------------------

#: each numeric argument with a value beyond its range
OUT_OF_RANGE = {
    "speed_jitter": 0.6,
    "bump_probability": 1.5,
    "flat_bump_probability": -0.1,
    "episode_s": 1e9,
    "control_hz": 0.0,
    "valve_time_constant_s": 5.0,
    "valve_jitter": 0.95,
    "max_pressure_bar": 100.0,
    "reward_reference_m_s2": 1e-9,
    "end_stop_penalty": 1e300,
    "travel_penalty": 1e6,
    "travel_soft_limit_mm": 0.0,
    "peak_penalty": -1.0,
    "residual_range_bar": 100.0,
    "guard_travel_mm": 50.0,
    "guard_horizon_s": 2.0,
    "guard_stiffen_bar": -1.0,
    "guard_shock_m_s2": 0.0,
}
NOT_NUMBERS = ["1", None, NAN, INF, -INF, True, 1 + 0j]
NUMERIC_CASES = [(k, v) for k in OUT_OF_RANGE for v in [*NOT_NUMBERS, OUT_OF_RANGE[k]]]
BOOL_CASES = [(k, v) for k in ("reward_per_road", "sensor_noise", "weighted_obs", "guard", "guard_shock") for v in
              ("yes", "False", 1, 0, None, 1.0)]  # fmt: skip
CHOICE_CASES = [(k, v) for k in ("action_mode", "reward_baseline", "backend") for v in (1, None, "bogus", b"none")]
OTHER_CASES = [
    *[("road_classes", v) for v in ("", "a", "AZ", 1, None, ["A"])],
    *[("mass_range_kg", v) for v in ((90.0, 60.0), (60.0,), "60-90", (60.0, "90"), (60.0, INF), None, (True, 90.0))],
    *[("road_scale", v) for v in ({"Z": 1.0}, {"A": 5.0}, {"A": "1"}, {"A": True}, [1.0], {"AB": 1.0}, {1: 1.0})],
    # not a whole number of 0.02 s control steps (6.01 s was 300 steps and 6.03 s 302: round half to even)
    *[("episode_s", v) for v in (6.01, 6.03, 20.005)],
    *[("plant", v) for v in ("bogus", 1, None)],
]


@pytest.mark.parametrize(("name", "value"), NUMERIC_CASES + BOOL_CASES + CHOICE_CASES + OTHER_CASES)
def test_a_bad_constructor_argument_is_a_value_error_naming_it(name, value):
    with pytest.raises(ValueError, match=rf"^{name}\b") as e:
        NSSSeatEnv(**{name: value})
    assert "\n" not in str(e.value)


def test_an_episode_of_whole_control_steps_is_that_many_steps():
    assert EnvConfig(episode_s=6.02).max_episode_steps == 301
    assert EnvConfig(episode_s=0.1 * 3 * 20).max_episode_steps == 300  # 5.999...9 s: a whole number, to rounding


def test_numpy_scalars_are_accepted_and_stored_as_floats():
    cfg = EnvConfig(speed_jitter=np.float32(0.2), control_hz=np.int64(50), mass_range_kg=[np.float64(55), 80])
    assert type(cfg.speed_jitter) is float and cfg.control_hz == 50.0 and type(cfg.control_hz) is float
    assert cfg.mass_range_kg == (55.0, 80.0)
    assert NSSSeatEnv(guard=np.bool_(False), **SHORT).config.guard is False


def test_the_extreme_valid_weights_still_give_finite_rewards():
    """The largest penalties and the smallest comfort reference the env takes, on a rough road: finite rewards."""
    kw = {"end_stop_penalty": 1000.0, "travel_penalty": 1000.0, "travel_soft_limit_mm": 1.0, "peak_penalty": 1000.0}
    env = NSSSeatEnv(reward_baseline="passive", reward_reference_m_s2=0.03, **kw, **SHORT)
    env.reset(seed=0, options={"road_class": "D", "bump": True})
    rewards = [env.step(np.array([1.0], np.float32))[1] for _ in range(300)]
    assert all(math.isfinite(r) for r in rewards) and min(rewards) < 0


@pytest.mark.parametrize(
    "override",
    [
        "env_kwargs:{end_stop_penalty: .inf}",
        "env_kwargs:{reward_reference_m_s2: 0}",
        "env_kwargs:{sensor_noise: 'yes'}",
        "env_kwargs:{episode_s: null}",
    ],
)
def test_the_checks_hold_through_train_py(override, tmp_path, capsys):
    assert train.main(["--algo", "ppo", "--out", str(tmp_path / "x"), "--no-progress", "--hyperparams", override]) == 2
    err = capsys.readouterr().err
    assert err.startswith("train.py: error: env_kwargs:") and err.count("\n") == 1


def test_the_checks_hold_through_a_hyperparams_file(tmp_path, capsys):
    f = tmp_path / "hp.yml"
    f.write_text("NSSSeat-v0:\n  env_kwargs: {guard_shock_m_s2: -2.0}\n")  # rl-zoo3's format
    assert train.main(["--algo", "ppo", "--hyperparams-file", str(f), "--out", str(tmp_path / "x")]) == 2
    assert "guard_shock_m_s2 must be within" in capsys.readouterr().err


# -- 9. reset options ----------------------------------------------------------------------------------------------

BAD_OPTIONS = [
    *[{"road_class": v} for v in ("", "AB", "a", "Z", 1, None, "A ")],
    *[{"speed_kmh": v} for v in ("50", None, True, NAN, INF, 0.5, 250.0, 50 + 0j)],
    *[{"mass_kg": v} for v in ("75", True, None, NAN, 20.0, 200.0)],
    *[{"road_seed": v} for v in (-1, 1.5, "3", True, [], [-1], [1.5], (1, "a"))],
    *[{"bump": v} for v in ("yes", 1, None)],
    *[{"flat_road": v} for v in ("no", 0)],
    *[{"bump_at_s": v} for v in ("1", -1.0, 100.0, NAN, True)],
    *[{"valve_time_constant_s": v} for v in ("0.05", 0.0, -1.0, True, 10.0)],
    {"plant_index": 0},  # the nominal plant has no members
    {"bump": False, "bump_at_s": 3.0},
    {"flat_road": True, "road_seed": 3},
    {"road_class": "H", "speed_kmh": 200.0},  # 12: beyond what the plant survives (benchmarks/option_limits.py)
    {"road_class": "E", "speed_kmh": 120.0},
]


def test_the_speed_cap_follows_the_road_classes_an_episode_can_draw():
    """With no road_class given, the speed must suit every class the env may draw; at the caps the env runs."""
    with pytest.raises(ValueError, match=r"speed_kmh must be within \[1, 40\] km/h on road class H"):
        NSSSeatEnv(road_classes="ABH", **SHORT).reset(seed=0, options={"speed_kmh": 150.0})
    env = NSSSeatEnv(road_classes="ABH", **SHORT)
    env.reset(seed=0, options={"speed_kmh": 40.0, "mass_kg": 150.0})
    env.reset(seed=0, options={"road_class": "A", "speed_kmh": 200.0})


@pytest.mark.parametrize("options", BAD_OPTIONS, ids=repr)
def test_a_bad_reset_option_is_a_value_error_and_the_env_then_needs_a_reset(options):
    env = NSSSeatEnv(**SHORT)
    env.reset(seed=0)
    env.step(np.zeros(1, np.float32))
    with pytest.raises(ValueError, match=rf"^({'|'.join(options)})\b") as e:
        env.reset(seed=1, options=options)
    assert "\n" not in str(e.value)
    with pytest.raises(RuntimeError, match="reset"):
        env.step(np.zeros(1, np.float32))


@pytest.mark.parametrize("index", [-1, 1.0, True, "0", 10**6])
def test_a_bad_plant_index_is_refused(index):
    with pytest.raises(ValueError, match="plant_index must be an integer"):
        NSSSeatEnv(plant="ensemble", **SHORT).reset(seed=0, options={"plant_index": index})


def test_numpy_scalars_are_accepted_as_options():
    env = NSSSeatEnv(plant="ensemble", **SHORT)
    opts = {"speed_kmh": np.float32(80), "mass_kg": np.int64(70), "road_seed": np.int64(5), "plant_index": np.int64(2)}
    _, info = env.reset(seed=0, options={**opts, "road_class": "B", "bump": np.bool_(True), "bump_at_s": np.float32(2)})
    sc = info["scenario"]
    assert (sc["speed_kmh"], sc["mass_kg"], sc["plant_index"], sc["bump"]) == (80.0, 70.0, 2, True)


@pytest.mark.parametrize("seed", [-1, 1.5, "0", True])
def test_a_bad_seed_is_a_value_error(seed):
    with pytest.raises(ValueError, match="seed must be"):
        NSSSeatEnv(**SHORT).reset(seed=seed)
    with pytest.raises(ValueError, match="seed must be"):
        NSSSeatVectorEnv(2, **SHORT).reset(seed=seed)


@pytest.mark.parametrize("seed", [[0], [0, -1], [0, "a"], [0, None, 1], (0, 1.5)])
def test_a_bad_vector_seed_list_is_a_value_error_and_needs_a_reset(seed):
    venv = NSSSeatVectorEnv(2, **SHORT)
    venv.reset(seed=0)
    with pytest.raises(ValueError, match=r"seed(\[\d\])? must be"):
        venv.reset(seed=seed)
    with pytest.raises(RuntimeError, match="reset"):
        venv.step(np.zeros((2, 1), np.float32))


def test_the_sb3_env_refuses_a_bad_seed_at_reset():
    venv = NSSSeatSB3VecEnv(2, **SHORT)
    venv.seed(-5)
    with pytest.raises(ValueError, match="seed of sub-env 0 must be"):
        venv.reset()


# -- 10. vector and SB3 envs ---------------------------------------------------------------------------------------

BAD_BATCHES = [np.zeros(2), np.zeros((2, 2)), np.zeros((1, 1)), np.zeros((2, 1, 1)), 0.0, [[0.0], [0.0], [0.0]]]
NOT_REAL = [np.array([["a"], ["b"]]), np.array([[True], [False]]), np.zeros((2, 1), complex), [[None], [None]]]


@pytest.mark.parametrize("actions", BAD_BATCHES + NOT_REAL, ids=lambda a: f"{np.asarray(a).dtype}{np.shape(a)}")
def test_vector_envs_refuse_action_batches_of_another_shape_or_kind(actions):
    venv, sb3 = NSSSeatVectorEnv(2, **SHORT), NSSSeatSB3VecEnv(2, **SHORT)
    venv.reset(seed=0)
    sb3.reset()
    with pytest.raises(ValueError, match=r"actions must be .*\(2, 1\)"):
        venv.step(actions)
    with pytest.raises(ValueError, match=r"actions must be .*\(2, 1\)"):
        sb3.step(actions)


@pytest.mark.parametrize("action", ["0.5", True, np.array([True]), 0.5 + 0j, np.array([1 + 0j]), None, object()])
def test_the_single_env_refuses_a_non_numeric_action_and_says_what_it_got(action):
    env = NSSSeatEnv(**SHORT)
    env.reset(seed=0)
    with pytest.raises(ValueError, match=r"action must be real numbers.*got") as e:
        env.step(action)
    assert type(action).__name__ in str(e.value)


def test_step_before_reset_and_after_close_raise():
    for make in (
        lambda: NSSSeatEnv(**SHORT),
        lambda: NSSSeatVectorEnv(2, **SHORT),
        lambda: NSSSeatSB3VecEnv(2, **SHORT),
    ):
        env = make()
        a = np.zeros(1, np.float32) if isinstance(env, NSSSeatEnv) else np.zeros((2, 1), np.float32)
        with pytest.raises(RuntimeError, match="reset"):
            env.step(a)
        env.reset()
        env.step(a)
        env.close()
        with pytest.raises(RuntimeError, match="reset"):
            env.step(a)


def test_sb3_env_method_and_set_attr_honour_indices():
    venv = NSSSeatSB3VecEnv(3, **SHORT)
    assert len(venv.get_attr("render_mode", indices=[0, 2])) == 2
    assert len(venv.env_method("seed", 3)) == 3
    with pytest.raises(ValueError, match="share one batched core"):
        venv.set_attr("render_mode", "rgb_array", indices=[1])
    assert venv.render_mode is None  # nothing was set for the others
    with pytest.raises(ValueError, match="share one batched core"):
        venv.env_method("seed", 3, indices=[0])
    for bad in ([3], [-1], ["0"], [True], 1.5):
        with pytest.raises(ValueError, match=r"indices must be sub-env indices within \[0, 2\]"):
            venv.get_attr("render_mode", indices=bad)
    venv.set_attr("render_mode", None, indices=[0, 1, 2])
    venv.set_attr("render_mode", None, indices=np.arange(3))


@pytest.mark.parametrize("n", [0, -1, 2.0, "2", True, None, 10**6])
def test_num_envs_must_be_a_positive_integer(n):
    for cls in (NSSSeatVectorEnv, NSSSeatSB3VecEnv):
        with pytest.raises(ValueError, match="num_envs must be an integer"):
            cls(n, **SHORT)


def test_numpy_integers_are_accepted_as_num_envs():
    assert NSSSeatVectorEnv(np.int64(2), **SHORT).num_envs == 2
    assert NSSSeatSB3VecEnv(np.int32(3), **SHORT).num_envs == 3


# -- 11. memory ----------------------------------------------------------------------------------------------------


def test_the_memory_a_batch_needs_is_checked_before_it_is_allocated(monkeypatch):
    """The road is generated as the plants drive, so a plant's memory does not grow with episode_s; a batch the
    machine cannot hold is refused up front, naming num_envs, instead of meeting the OOM killer."""
    from nss_gym.envs import checks, core

    short = checks.check_memory(1024, core.ROAD_WINDOW, twin=True)
    held = NSSSeatVectorEnv(64, episode_s=600.0).core.roads.nbytes
    assert held == 64 * core.ROAD_WINDOW * 4 * 8  # 600 s episodes hold windows, not 600,001 samples each
    assert NSSSeatVectorEnv(2, **SHORT).core.road_len == 6001  # small batches hold whole roads (the budget)
    assert short < 100 * 2**20  # 1024 plants' windows and state: under 100 MB
    monkeypatch.setattr(checks, "available_memory_bytes", lambda: 64 * 2**20)
    with pytest.raises(ValueError, match=r"num_envs=4096 needs about \d+ MB, more than the 64 MB"):
        NSSSeatVectorEnv(4096, **SHORT)
    with pytest.raises(ValueError, match="num_envs=4096 needs"):
        NSSSeatSB3VecEnv(4096, **SHORT)
    NSSSeatVectorEnv(64, **SHORT)  # what fits is made


# -- the benchmarks' own arguments -----------------------------------------------------------------------------

BENCH_CASES = [
    ("ablation.py", ["--seeds", "0"], "--seeds 1-20"),
    ("bench.py", ["--x"], "unrecognized arguments: --x"),
    ("cluster.py", ["--timesteps", "1"], "--timesteps must be >= 2"),
    ("mpc_settings.py", ["horizon_s=abc"], "'abc' is not a number, string or other literal"),
    ("mpc_settings.py", ["horizon=1.0"], "PreviewMPC takes no ['horizon']"),
    ("mpc_settings.py", ["horizon_s=99"], "horizon_s must be within [0.04, 5] s"),
    ("mpc_settings.py", ["--cells", "Z99"], "a cell is a class A-D"),
    ("option_limits.py", ["--episode-s", "-1"], "--episode-s: episode_s must be within [6, 600] s"),
    ("option_limits.py", ["--factor", "nan"], "--factor must be >= 1"),
    ("profile_env.py", ["--vector", "-5"], "--vector must be within [0, 4096]"),
    ("profile_env.py", ["--steps", "-1"], "--steps must be >= 0"),
    ("agent_behaviour.py", ["/nonexistent/m.zip"], "/nonexistent/m.zip"),
    ("zero_stiffness.py", ["--x"], "unrecognized arguments: --x"),
    ("guard_threshold.py", ["--x"], "unrecognized arguments: --x"),
    ("step_timings.py", ["--x"], "unrecognized arguments: --x"),
    ("targets.py", ["/nonexistent/results.json"], "No such file or directory"),
    ("validate.py", ["--seeds", "0"], "--seeds must be within [1, 100]"),
    ("mutations.py", ["nosuch"], "unknown mutation 'nosuch'"),
]


@pytest.mark.parametrize(("script", "argv", "needle"), BENCH_CASES, ids=lambda x: str(x))
def test_a_benchmarks_bad_argument_is_a_usage_error_before_any_work(script, argv, needle, capsys, tmp_path,
                                                                    monkeypatch):  # fmt: skip
    """Each benchmark's bad argument ends in argparse's usage error (exit 2, the error on the last line), before it
    simulates or writes anything: never a traceback, nor a whole benchmark run with the argument ignored."""
    import importlib.util
    from pathlib import Path

    monkeypatch.chdir(tmp_path)
    root = Path(__file__).resolve().parents[1]
    spec = importlib.util.spec_from_file_location(f"bench_{script[:-3]}", root / "benchmarks" / script)
    module = importlib.util.module_from_spec(spec)
    monkeypatch.setitem(sys.modules, spec.name, module)  # a dataclass looks its module up while it is made
    spec.loader.exec_module(module)
    monkeypatch.setattr("sys.argv", [str(root / "benchmarks" / script)])  # argparse's prog, as from the shell
    with pytest.raises(SystemExit) as e:
        module.main(argv)
    err = capsys.readouterr().err.strip().splitlines()
    assert e.value.code == 2 and err and err[-1].startswith(f"{script}: error:") and needle in err[-1], err
    assert not any(tmp_path.iterdir())  # nothing written
