"""The core's state copy (SeatCore.clone_from) and the preview-MPC baseline built on it."""

import numpy as np
import pytest

from nss_gym.envs.core import EnvConfig, SeatCore
from nss_gym.kernel import HAVE_NUMBA

BACKENDS = ["numpy"] + (["numba"] if HAVE_NUMBA else [])
#: every part of the state a step reads: ensemble seats, per-plant valves, noisy sensors, the guard and a twin
CLONE_CFG = dict(
    plant="ensemble",
    valve_jitter=0.5,
    sensor_noise=True,
    weighted_obs=True,
    action_mode="residual",
    guard=True,
    reward_baseline="passive",
    peak_penalty=5.0,
    travel_penalty=3.0,
    bump_probability=0.5,
)


def _core(n, backend, seed0=0, **kw):
    core = SeatCore(n, EnvConfig(backend=backend, **{**CLONE_CFG, **kw}))
    for i in range(n):
        core.rngs[i] = np.random.default_rng(seed0 + i)
    core.reset_plants(np.arange(n))
    return core


@pytest.mark.parametrize("backend", BACKENDS)
def test_a_cloned_row_steps_bit_identically_to_its_source(backend):
    src = _core(3, backend)
    rng = np.random.default_rng(7)
    for _ in range(37):
        src.step(rng.uniform(-1, 1, 3))
    dst = _core(4, backend, seed0=100)  # other scenarios, roads, members and valves in every row
    dst.clone_from(src, 1, [0, 2])
    np.testing.assert_array_equal(dst.observe()[[0, 2]], src.observe()[[1, 1]])
    for k in range(60):
        a = rng.uniform(-1, 1, 3)
        obs, rew, term, _, info = src.step(a)
        d_obs, d_rew, d_term, _, d_info = dst.step(np.array([a[1], 0.3, a[1], -0.2]))
        for r in (0, 2):
            assert np.array_equal(d_obs[r], obs[1]), f"step {k}, row {r}: the observation differs"
            assert d_rew[r] == rew[1] and d_term[r] == term[1]
            for key, v in info.items():
                assert d_info[key][r] == v[1], f"step {k}, row {r}: info {key} differs"
    assert dst.scenario[0] == src.scenario[1]
    assert not np.array_equal(dst.observe()[1], obs[1])  # the rows left out kept their own episode


def test_clone_copies_only_the_road_asked_for_and_holds_the_last_sample_past_the_end():
    src = _core(1, "numpy", bump_probability=1.0)
    dst = _core(2, "numpy", seed0=5)
    before = dst.roads[0].copy()
    m = src.cfg.samples_per_step
    dst.clone_from(src, 0, [0], steps_ahead=10)
    np.testing.assert_array_equal(dst.roads[0, : 10 * m + 1], src.roads[0, : 10 * m + 1])
    np.testing.assert_array_equal(dst.roads[0, 10 * m + 1 :], before[10 * m + 1 :])  # left as it was
    src.steps[0] = src.cfg.max_episode_steps - 5  # 5 steps from the end of src's road
    dst.clone_from(src, 0, [1])
    tail = src.roads[0, -(5 * m + 1) :]
    np.testing.assert_array_equal(dst.roads[1, : tail.shape[0]], tail)
    assert np.all(dst.roads[1, tail.shape[0] :] == tail[-1])
    assert dst.steps[1] == 0


@pytest.mark.parametrize(
    "call, message",
    [
        (lambda d, s: d.clone_from(s, 3, [0]), "src_row must be an integer within"),
        (lambda d, s: d.clone_from(s, 0, [2]), "rows must lie within"),
        (lambda d, s: d.clone_from(s, 0, []), "rows must be a non-empty"),
        (lambda d, s: d.clone_from(s, 0, [True]), "rows must be a non-empty"),
        (lambda d, s: d.clone_from(s, 0, [0], steps_ahead=0), "steps_ahead must be an integer"),
        (lambda d, s: d.clone_from("core", 0, [0]), "src must be a SeatCore"),
        (lambda d, s: d.clone_from(SeatCore(1, EnvConfig(control_hz=100.0)), 0, [0]), "same plant parameters"),
    ],
)
def test_clone_refuses_bad_input(call, message):
    src = _core(1, "numpy")
    dst = _core(2, "numpy")
    with pytest.raises(ValueError, match=message):
        call(dst, src)
