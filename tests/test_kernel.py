"""The compiled kernel (nss_gym.kernel) and the readable numpy core are the same plant, step for step."""

import numpy as np
import pytest

from nss_gym import kernel
from nss_gym.envs.core import EnvConfig, SeatCore

pytestmark = pytest.mark.skipif(not kernel.HAVE_NUMBA, reason="numba not installed")


def twin_cores(n, **kw):
    cores = []
    for backend in ("numpy", "numba"):
        core = SeatCore(n, EnvConfig(backend=backend, episode_s=6.0, **kw))
        for i in range(n):
            core.rngs[i] = np.random.default_rng(100 + i)
        core.reset_plants(np.arange(n), {"road_class": "D"} if n > 1 else None)
        cores.append(core)
    return cores


def assert_same_step(out_r, out_f, on, core=None):
    """Two backends' step results agree (to rounding: rtol 1e-9) on the plants ``on``. With a passive twin
    (``core`` given), the comfort term is a difference of two nearly equal a_w^2 sums: it is held to rounding
    of those sums, not of their difference."""
    np.testing.assert_allclose(out_f[0], out_r[0], rtol=1e-6, atol=1e-6)  # float32 observations
    cancel = 0.0
    if core is not None and core.twin is not None:
        cancel = 2e-9 * np.max(out_r[4]["aw_sq_sum"][on] / core.cfg.samples_per_step / core.a_ref[on] ** 2)
    np.testing.assert_allclose(out_f[1][on], out_r[1][on], rtol=1e-9, atol=max(1e-12, cancel))
    for flag in (2, 3):
        np.testing.assert_array_equal(out_f[flag][on], out_r[flag][on])
    assert set(out_f[4]) == set(out_r[4])
    for key in out_r[4]:
        atol = max(1e-12, cancel) if key == "comfort_cost" else 1e-12
        np.testing.assert_allclose(out_f[4][key][on], out_r[4][key][on], rtol=1e-9, atol=atol, err_msg=key)


def test_the_threaded_kernel_steps_a_small_batch_bit_for_bit_as_the_serial_one():
    """SeatCore(threaded=True), which the MPC's planners use below PARALLEL_FROM plants, changes speed only."""
    cores = []
    for threaded in (False, True, None):
        core = SeatCore(5, EnvConfig(backend="numba", episode_s=6.0), threaded=threaded)
        for i in range(5):
            core.rngs[i] = np.random.default_rng(100 + i)
        core.reset_plants(np.arange(5), {"road_class": "D"})
        cores.append(core)
    assert cores[1]._kernel_call[0] is not cores[0]._kernel_call[0] is cores[2]._kernel_call[0]
    rng = np.random.default_rng(1)
    for _ in range(40):
        a = rng.uniform(-1, 1, (5, 1))
        outs = [c.step(a) for c in cores]
        for out in outs[1:]:
            assert np.array_equal(out[0], outs[0][0]) and np.array_equal(out[1], outs[0][1])
            assert all(np.array_equal(out[4][k], v) for k, v in outs[0][4].items())
    with pytest.raises(ValueError, match="threaded must be a bool"):
        SeatCore(2, EnvConfig(), threaded="yes")


def test_a_plant_alone_steps_bit_for_bit_as_in_a_block():
    """A block of one plant (the single env: the map summed eight rows at a time, the stages at index 0) and the
    same plant in a block of five (the loops across plants) or of nine (widened to 16 lanes by copies of its last
    plant: kernel._padded) take the same sums in the same order, and a copy changes nothing of its plant's."""
    for n, i in ((5, 2), (9, 8)):
        alone = SeatCore(1, EnvConfig(backend="numba", episode_s=6.0, sensor_noise=True))
        block = SeatCore(n, EnvConfig(backend="numba", episode_s=6.0, sensor_noise=True))
        alone.rngs[0] = np.random.default_rng(100 + i)
        for j in range(n):
            block.rngs[j] = np.random.default_rng(100 + j)
        alone.reset_plants(np.arange(1), {"road_class": "D"})
        block.reset_plants(np.arange(n), {"road_class": "D"})
        rng = np.random.default_rng(1)
        for _ in range(40):
            a = rng.uniform(-1, 1, (n, 1))
            one, many = alone.step(a[i : i + 1]), block.step(a)
            assert np.array_equal(one[0][0], many[0][i]) and one[1][0] == many[1][i]
            assert all(one[4][k][0] == v[i] for k, v in many[4].items())
        assert np.array_equal(alone.x[0], block.x[i]) and alone.steps[0] == block.steps[i] == 40


# the serial kernel (13: a block widened to 16 lanes, kernel._padded), and the threaded one from PARALLEL_FROM plants
@pytest.mark.parametrize("n", [3, 13, 64])
def test_kernel_equals_numpy_reference_at_every_step(n):
    ref, fast = twin_cores(n, mass_range_kg=(40.0, 150.0), bump_probability=0.5)
    assert not ref.use_kernel and fast.use_kernel
    rng = np.random.default_rng(0)
    for k in range(300 if n < 10 else 40):
        a = rng.uniform(-1.2, 1.2, (n, 1))
        active = None if k % 7 else rng.random(n) < 0.8
        out_r, out_f = ref.step(a, active), fast.step(a, active)
        assert_same_step(out_r, out_f, np.ones(n, dtype=bool))  # the plants left out too: an idle row
        if active is not None and not active.all():
            idle = ~active
            assert not out_f[1][idle].any() and not out_f[2][idle].any() and not out_f[3][idle].any()
            assert not out_f[4]["aw_sq_sum"][idle].any()
            np.testing.assert_array_equal(out_f[4]["pla_command_bar"][idle], out_f[4]["pla_pressure_bar"][idle])
        np.testing.assert_allclose(fast.x, ref.x, rtol=1e-9, atol=1e-12)
        np.testing.assert_allclose(fast.filter.state, ref.filter.state, rtol=1e-9, atol=1e-12)
        np.testing.assert_array_equal(fast.steps, ref.steps)
    np.testing.assert_allclose(fast.trace, ref.trace, rtol=1e-9, atol=1e-12)


#: the passive twin and every penalty, each reached (see IN_THE_STOPS)
PENALTIES = dict(
    action_mode="residual",
    reward_baseline="passive",
    end_stop_penalty=3.0,
    travel_penalty=5.0,
    travel_soft_limit_mm=5.0,
    peak_penalty=2.0,
)
#: option sets, and the info flag each must be seen raising (so its branch is exercised)
OPTION_SETS = {
    "residual and guard": (
        dict(action_mode="residual", guard=True, guard_travel_mm=8.0, guard_shock_m_s2=1.0),
        "guard_active",
    ),
    "guard, travel rule alone": (
        dict(action_mode="residual", guard=True, guard_travel_mm=8.0, guard_shock_m_s2=1.0, guard_shock=False),
        "guard_active",
    ),
    # the plants start in their end stops (see IN_THE_STOPS), so that the contact term is reached, not only the
    # soft travel penalty (both land in end_stop_cost)
    "passive twin, penalties, per-road scale, end stops": ({**PENALTIES, "reward_per_road": True}, "end_stop"),
    "noise and weighted observation": (dict(sensor_noise=True, weighted_obs=True), "noise"),
    # the same penalties charged against the twin's (its travel the plants' own: it starts in the stops too)
    "penalties against the twin's": ({**PENALTIES, "penalty_baseline": "passive"}, "end_stop"),
}
#: seat travel [m] each plant starts at, beyond the +-40 mm end stops (the third plant as reset), per option set
IN_THE_STOPS = {
    "passive twin, penalties, per-road scale, end stops": (0.045, -0.042, 0.0),
    "penalties against the twin's": (0.045, -0.042, 0.0),
}


@pytest.mark.parametrize("options", list(OPTION_SETS))
def test_kernel_equals_numpy_reference_with_every_option(options):
    """Each branch of the compiled step (command modes, guard, twin, penalties, noise, weighted obs) against the
    readable reference, step for step, with the branch seen acting."""
    kwargs, flag = OPTION_SETS[options]
    ref, fast = twin_cores(3, bump_probability=1.0, **kwargs)
    for core in (ref, fast):
        core.x[:, 7] += IN_THE_STOPS.get(options, 0.0)  # z_p: the passenger's height over its static place
    rng = np.random.default_rng(1)
    seen = False
    for k in range(299):
        a = rng.uniform(-1.2, 1.2, (3, 1))
        active = None if k % 5 else np.array([True, False, True])
        on = np.ones(3, dtype=bool) if active is None else active
        out_r, out_f = ref.step(a, active), fast.step(a, active)
        assert_same_step(out_r, out_f, on, ref)
        if flag == "noise":  # the observed PLA pressure is off the true one by the transducer's noise
            seen |= bool(np.abs(out_r[0][on, 4] - out_r[4]["pla_pressure_bar"][on]).max() > 1e-4)
        else:
            seen |= bool((out_r[4][flag][on] > 0).any())
    np.testing.assert_allclose(fast.x, ref.x, rtol=1e-9, atol=1e-12)
    assert seen, f"{flag} never raised: the branch was not exercised"


@pytest.mark.parametrize("bad", ["nan", "far"])
def test_kernel_reports_a_failed_plant_as_the_reference_does(bad):
    """A plant whose state is no longer finite, or whose travel leaves the observation bounds, ends its episode
    as terminated with the failure reward and an in-bounds observation, in both backends; the others go on."""
    from nss_gym.envs.core import FAILURE_REWARD

    ref, fast = twin_cores(2)
    for core in (ref, fast):
        core.x[1, 7] = np.nan if bad == "nan" else 0.5  # z_p: 500 mm of travel, beyond the +-200 mm bound
    out_r, out_f = ref.step(np.zeros((2, 1))), fast.step(np.zeros((2, 1)))
    assert_same_step(out_r, out_f, np.array([True, False]))
    for obs, reward, terminated, _, _ in (out_r, out_f):
        np.testing.assert_array_equal(terminated, [False, True])
        assert reward[1] == FAILURE_REWARD and reward[0] != FAILURE_REWARD
        lo, hi = fast.cfg.obs_bounds()
        assert np.all(np.isfinite(obs)) and np.all((obs >= lo) & (obs <= hi))


def test_kernel_refuses_to_step_past_the_episode():
    _, fast = twin_cores(1)
    fast.steps[:] = fast.cfg.max_episode_steps
    with pytest.raises(RuntimeError, match="reset it first"):
        fast.step(np.zeros((1, 1)))


def test_compiled_constant_pressure_simulation_equals_the_numpy_loop():
    """sim.simulate at a constant pressure (the study's conventional and passive seats): the compiled loop and the
    readable one give the same observables at every sample, for both seats, on two roads (the compiled loop
    sorts the plants by seat: on two threads, a block of the two conventional seats and one of the NSS seats)."""
    from nss_gym import road
    from nss_gym.isolator import optimum_pressure
    from nss_gym.sim import RECORD, PlantParams, make_plant, simulate

    p = PlantParams()
    rng = np.random.default_rng(1)
    roads = np.stack(
        [road.random_road(c, 70.0, 3.0, p.fs_hz, p.car.wheelbase_m, rng) for c in ("C", "E")]
    )  # E: rough enough to reach the end stops
    plant = make_plant([60.0, 75.0, 90.0, 75.0], [True, False, False, True], p)
    p0 = [optimum_pressure(m).p0_pa for m in (60.0, 75.0, 90.0, 75.0)]
    idx = np.array([0, 1, 0, 1])
    fast = simulate(roads, p0, plant, road_index=idx)
    ref = simulate(roads, p0, plant, road_index=idx, backend="numpy")
    for key in RECORD:
        if key == "end_stop":
            np.testing.assert_array_equal(fast[key], ref[key])
        else:
            np.testing.assert_allclose(fast[key], ref[key], rtol=1e-9, atol=1e-12 * np.abs(ref[key]).max())
    np.testing.assert_allclose(fast["x_final"], ref["x_final"], rtol=1e-9, atol=1e-15)
    assert ref["end_stop"].any()  # the end-stop branch was exercised


def test_a_simulated_plant_is_the_same_in_a_widened_block_as_alone():
    """sim.simulate's compiled loop steps 13 plants in two blocks of 7 and 6, each widened to 16 lanes by copies of
    its last plant (kernel._padded): each plant's observables and final state are those of the plant alone."""
    from nss_gym import road
    from nss_gym.isolator import optimum_pressure
    from nss_gym.sim import RECORD, PlantParams, make_plant, simulate

    p = PlantParams()
    z = road.random_road("D", 70.0, 2.0, p.fs_hz, p.car.wheelbase_m, np.random.default_rng(3))
    masses = np.linspace(55.0, 100.0, 13)
    nss = np.arange(13) % 5 != 0
    p0 = [optimum_pressure(m).p0_pa for m in masses]
    many = simulate(z, p0, make_plant(masses, nss, p))
    for i in range(13):
        one = simulate(z, p0[i], make_plant(masses[i : i + 1], nss[i : i + 1], p))
        for key in (*RECORD, "x_final"):
            np.testing.assert_array_equal(many[key][i], one[key][0], err_msg=key)


def test_kernel_equals_numpy_reference_with_ensemble_members():
    """Plants on different members of the plant ensemble: each steps with its own seat parameters, alike in both."""
    ref, fast = twin_cores(6, plant="ensemble")
    members = {sc["plant_index"] for sc in ref.scenario}
    assert len(members) >= 2  # the test would not see per-plant parameters otherwise
    assert [sc["plant_index"] for sc in fast.scenario] == [sc["plant_index"] for sc in ref.scenario]
    assert len({tuple(col) for col in ref.seat.T}) == len(members)
    rng = np.random.default_rng(1)
    for _ in range(100):
        a = rng.uniform(-1, 1, (6, 1))
        assert_same_step(ref.step(a), fast.step(a), np.ones(6, dtype=bool))
        np.testing.assert_allclose(fast.x, ref.x, rtol=1e-9, atol=1e-12)


def test_kernel_equals_numpy_reference_with_per_plant_valves():
    """Plants with their own valve lag (valve_jitter): the pressures part, alike in both backends."""
    ref, fast = twin_cores(4, action_mode="residual", valve_jitter=0.5)
    taus = [sc["valve_time_constant_s"] for sc in ref.scenario]
    assert taus == [sc["valve_time_constant_s"] for sc in fast.scenario]
    assert len(set(taus)) == 4
    for _ in range(5):  # a step up from vented: the faster valve fills the PLAs sooner
        out_r, out_f = ref.step(np.zeros((4, 1))), fast.step(np.zeros((4, 1)))
        assert_same_step(out_r, out_f, np.ones(4, dtype=bool))
    filled = (out_r[4]["pla_pressure_bar"] * 1e5 - ref.pa) / (ref.p_opt - ref.pa)  # of each plant's own optimum
    assert np.all(np.diff(filled[np.argsort(taus)]) < 0)  # ordered by the valve's lag: slower valve, less filled


@pytest.mark.parametrize("backend", ["numpy", "numba"])
def test_road_windows_step_as_whole_roads(backend):
    """Plants whose road is generated as they drive, a window at a time (256 samples: a move every 11 steps over the 100
    steps, 2000 samples, run here), step bit for bit as plants holding the whole road, a passive twin riding on the
    same windows."""
    kw = {"backend": backend, "episode_s": 6.0, "reward_baseline": "passive", "bump_probability": 0.5}
    cores = []
    for window in (None, 256):
        core = SeatCore(3, EnvConfig(**kw, road_classes="AD"), road_window=window)
        for i in range(3):
            core.rngs[i] = np.random.default_rng(40 + i)
        core.reset_plants(np.arange(3))
        cores.append(core)
    whole, windowed = cores
    assert whole.roads.shape[1] == whole.n_samples and windowed.roads.shape[1] == 256
    rng = np.random.default_rng(3)
    for _ in range(100):
        a = rng.uniform(-1, 1, (3, 1))
        out_w, out_s = whole.step(a), windowed.step(a)
        for x, y in zip(out_w[:4], out_s[:4], strict=True):
            np.testing.assert_array_equal(x, y)
        for key in out_w[4]:
            np.testing.assert_array_equal(out_w[4][key], out_s[4][key], err_msg=key)
    assert windowed.road_base.min() > 1500 and np.array_equal(windowed.twin.road_base, windowed.road_base)


def test_a_plant_reset_after_the_compiled_draws_began_rides_its_new_road():
    """A windowed core's plants draw their blocks of noise by the kernel (kernel.draw_rings), from the generators
    of their streams, held in a typed List made at the first draw; a plant reset after that draws its new
    episode's road from its new stream's generator: the same rewards and states as a plant on whole roads, bit for
    bit, across both episodes."""
    cores = []
    for window in (None, 256):
        core = SeatCore(2, EnvConfig(backend="numba", episode_s=12.0, road_classes="D"), road_window=window)
        for i in range(2):
            core.rngs[i] = np.random.default_rng(60 + i)
        core.reset_plants(np.arange(2))
        cores.append(core)
    whole, windowed = cores
    _ride_alike(whole, windowed, 5, steps=200)  # 4000 samples: each plant draws its second block
    assert windowed._gens is not None and (windowed._ring_blocks >= 2).all()
    for c in cores:
        c.reset_plants(np.arange(1))
    _ride_alike(whole, windowed, 6, steps=220)  # plant 0's new episode, past its second block
    assert windowed._ring_blocks[0] >= 2 and windowed.steps[0] == 220


def _ride_alike(whole, windowed, seed: int, steps: int = 150) -> None:
    """Two cores of the same plants, one on whole roads and one on windows, driven by the same random actions:
    the same rewards and states at every step, bit for bit."""
    rng = np.random.default_rng(seed)
    for _ in range(steps):
        a = rng.uniform(-1, 1, (whole.n, 1))
        out_w, out_s = whole.step(a), windowed.step(a)
        np.testing.assert_array_equal(out_w[0], out_s[0])
        np.testing.assert_array_equal(whole.x, windowed.x)


def test_a_plant_too_slow_for_its_ring_moves_its_window_alone_and_steps_as_its_whole_road():
    """A core's plants keep their road tracks in rings sized for the slowest speed its config draws, and move their
    windows together (kernel.fill_windows); a plant reset slower than that (3 km/h: its front wheels read ~3,000
    track samples ahead of the rear) has no ring and moves its window by its own stream. Both ride their whole
    roads bit for bit."""
    cores = []
    for window in (None, 256):
        core = SeatCore(3, EnvConfig(episode_s=6.0, road_classes="AD", bump_probability=0.5), road_window=window)
        for i in range(3):
            core.rngs[i] = np.random.default_rng(60 + i)
        core.reset_plants(np.arange(1, 3))
        core.reset_plants(np.array([0]), {"speed_kmh": 3.0})
        cores.append(core)
    whole, windowed = cores
    assert windowed._in_ring.tolist() == [False, True, True] and whole._rings is None
    _ride_alike(whole, windowed, seed=4)
    assert windowed.road_base.min() > 2500


def test_table3_episodes_keep_their_ring_and_ride_their_whole_road():
    """flat_bump_probability's episodes (a flat road and the bump at 30-50 km/h, slower than any class's speed):
    the rings are sized for them, so they move their windows together with the others, and ride their whole
    roads bit for bit, the bump included."""
    cores = []
    for window in (None, 256):
        cfg = EnvConfig(episode_s=6.0, road_classes="A", flat_bump_probability=1.0)
        core = SeatCore(3, cfg, road_window=window)
        for i in range(3):
            core.rngs[i] = np.random.default_rng(70 + i)
        core.reset_plants(np.arange(3))
        cores.append(core)
    whole, windowed = cores
    assert all(sc["flat_road"] and sc["speed_kmh"] < 50.0 for sc in windowed.scenario)
    assert windowed._in_ring.tolist() == [True, True, True]
    _ride_alike(whole, windowed, seed=5)
    assert np.abs(whole.x).max() > 0 and windowed.road_base.min() > 0


def test_a_windowed_core_pickled_or_deep_copied_moves_its_windows_as_the_original():
    """A clone of a core whose plants keep their road tracks in rings (rows of the core's array, which the compiled
    window move reads) rides on as the original across the moves its windows make after the copy: its streams
    fill its own rings, not copies of them, and keep their draw state in its arrays (which the compiled draw moves
    on), so that the road past the window, which a copy of the stream draws, is the original's too."""
    import copy
    import pickle

    core = SeatCore(2, EnvConfig(episode_s=12.0, road_classes="D"), road_window=256)
    for i in range(2):
        core.rngs[i] = np.random.default_rng(80 + i)
    core.reset_plants(np.arange(2))
    a = np.full((2, 1), 0.2)
    for _ in range(5):
        core.step(a)
    for copier in (lambda c: pickle.loads(pickle.dumps(c)), copy.deepcopy):
        clone = copier(core)
        assert all(clone.streams[i].ring.base is clone._rings for i in range(2))
        assert all(clone.streams[i]._count.base is clone._ring_blocks for i in range(2))
        drawn = clone._ring_blocks.copy()
        for _ in range(210):  # 4200 samples: window moves, and a new block of noise drawn by the kernel
            np.testing.assert_array_equal(clone.step(a)[0], core.step(a)[0])
        np.testing.assert_array_equal(clone.roads, core.roads)
        assert (clone._ring_blocks > drawn).all()
        k0 = int(core.steps[0]) * core.cfg.samples_per_step
        for i in range(2):
            ahead = core.road_ahead(i, k0, 3000)  # past the window: from a copy of the stream, drawn in Python
            np.testing.assert_array_equal(clone.road_ahead(i, k0, 3000), ahead)
            assert ahead.shape == (3000, 4)
        core = clone


# -- the seat force's own arithmetic (kernel._ratio_near, _tanh), and its vectorised loop ----------------------------

#: the largest error of the kernel's pressure ratio and tanh against libm's, in units in the last place of the result
#: (measured on the grids below: 3.0 ulp for the ratio, 4.0 for tanh)
ULP_TOL = 4.0


def _jitted_loops():
    import numba

    kernel.compiled()  # the helpers as the kernel compiles them (error model, inlining)
    ratio_near, tanh = kernel._ratio_near, kernel._tanh

    @numba.njit(error_model="numpy")
    def ratios(t, n):
        out, ok = np.empty_like(t), np.empty(t.shape, dtype=np.bool_)
        for i in range(t.shape[0]):
            out[i], ok[i] = ratio_near(t[i], n)
        return out, ok

    @numba.njit(error_model="numpy")
    def tanhs(y):
        out = np.empty_like(y)
        for i in range(y.shape[0]):
            out[i] = tanh(y[i])
        return out

    return ratios, tanhs


@pytest.mark.parametrize("n", [1.0, 1.4, 2.0])  # isothermal, the paper's adiabatic 1.4, and past it
def test_the_pressure_ratio_is_libms_to_a_few_ulps_where_it_claims_to_hold(n):
    """(1 + t)^-n (Eqs 2 and 4's (V0/V)^n, (d0/(d0 + d))^n) by the kernel's own arithmetic, against numpy's
    exp(-n log1p(t)) across its near range, and its flag: true inside it, false outside (where the kernel takes
    libm's)."""
    ratios, _ = _jitted_loops()
    t = np.linspace(kernel.RATIO_T_LO, kernel.RATIO_T_HI, 200_001)
    got, ok = ratios(t, n)
    want = np.exp(-n * np.log1p(t))
    x = np.abs(n * np.log1p(t))
    np.testing.assert_array_equal(ok, x <= kernel.RATIO_X)
    assert ok.mean() > 0.5
    assert np.max(np.abs(got - want)[ok] / np.spacing(want[ok])) <= ULP_TOL
    _, outside = ratios(np.array([kernel.RATIO_T_LO - 1e-9, kernel.RATIO_T_HI + 1e-9, -0.9, 5.0, np.nan]), n)
    assert not outside.any()


def test_tanh_is_libms_to_a_few_ulps_everywhere():
    """The regularised sign tanh(z_s' / v_f) of every Coulomb term: within ULP_TOL of numpy's tanh from 1e-300 to
    past where it is 1.0, of either sign; odd, exactly 1.0 at large |y|, and NaN for NaN."""
    _, tanhs = _jitted_loops()
    y = np.concatenate([np.linspace(-25.0, 25.0, 200_001), np.geomspace(1e-300, 1.0, 2001), [1e300, np.inf]])
    y = np.concatenate([y, -y])
    got, want = tanhs(y), np.tanh(y)
    assert np.max(np.abs(got - want) / np.spacing(np.abs(want))) <= ULP_TOL
    np.testing.assert_array_equal(got[: y.size // 2], -got[y.size // 2 :])
    assert tanhs(np.array([kernel.TANH_ONE, 40.0]))[0] == 1.0 and np.isnan(tanhs(np.array([np.nan]))[0])


def test_a_block_of_seat_forces_is_the_one_plant_force_bit_for_bit():
    """kernel._block_forces (the tanh loop, the vectorised force loop, the fix-up of plants past the near range)
    gives each plant the force kernel._seat_force gives it alone: NSS and conventional seats, at rest, inside
    and past the end stops, and so far past them that the ratios are libm's; and a block of conventional seats
    alone (its own loop, without the pressure ratios) the same."""
    import numba

    env_core = SeatCore(1, EnvConfig(backend="numba"))
    c = env_core._packed[-1]
    _, tanhs = _jitted_loops()
    block_forces, seat_force = kernel._block_forces, kernel._seat_force

    @numba.njit(error_model="numpy")
    def both(zs, zsd, p, ps0, m, nss, seat, c):
        nb = zs.shape[0]
        f, tmp, one = np.empty((4, nb)), np.empty((2, nb)), np.empty(nb)
        block_forces(f, 2, zs, zsd, p, ps0, m, nss, seat, c, tmp)
        for b in range(nb):
            one[b] = seat_force(zs[b], zsd[b], p[b], ps0[b], m[b], nss[b], seat[0, b], seat[1, b], seat[2, b], c)
        return f[2], one

    rng = np.random.default_rng(7)
    nb = 96
    zs = np.concatenate([rng.normal(0.0, 0.015, nb - 8), [0.0, 0.0, 0.045, -0.045, 0.09, -0.09, 0.3, -0.3]])
    zsd = rng.normal(0.0, 0.05, nb)
    zsd[nb - 7] = 0.0
    p, ps0 = rng.uniform(3e5, 8e5, nb), rng.uniform(2e5, 6e5, nb)
    m, nss = rng.uniform(55.0, 98.0, nb), rng.uniform(size=nb) < 0.8
    nss[-4:] = True  # the seats far past their stops: their ratios leave the near range
    nss[0] = False  # (so that the block reversed, below, ends with a conventional seat)
    seat = np.stack([np.full(nb, c[5]), np.full(nb, c[12]), np.full(nb, c[15])]) * rng.uniform(0.5, 1.5, (3, nb))
    got, alone = both(zs, zsd, p, ps0, m, nss, seat, c)
    np.testing.assert_array_equal(got, alone)
    conventional = np.zeros(nb, dtype=bool)
    np.testing.assert_array_equal(*both(zs, zsd, p, ps0, m, conventional, seat, c))
    rev = [np.ascontiguousarray(a[..., ::-1]) for a in (zs, zsd, p, ps0, m, nss, seat)]
    np.testing.assert_array_equal(both(*rev, c)[0], got[::-1])
    rows = list(zip(zs, zsd, tanhs(zsd * c[26]), p, ps0, m, nss, seat[0], seat[1], seat[2], [c] * nb, strict=True))
    near = [kernel._seat_force_near(*r, False) for r in rows]
    far = np.array([not ok for _, ok in near])
    assert far[-4:].all() and not far[:-4].any()  # the test reaches the fix-up, and only where it should
    with_libm = np.array([kernel._seat_force_near(*r, True)[0] for r in rows])
    np.testing.assert_array_equal(got[far], with_libm[far])  # the fix-up's plants take libm's ratios (NaN where
    # the air spring's volume is gone, z_s = -0.3 m, as before), which some of them need: their near force is off
    assert not np.isclose(np.array([f for f, _ in near])[far], with_libm[far], rtol=1e-6).all()


def test_blocks_share_the_plants_evenly_between_the_threads():
    """kernel._block_size: at most BLOCK plants a block, the same number of blocks for each thread, so that the
    runs of blocks the threads take (prange's static chunks) differ by a block's plants at most."""
    for threads in (1, 2, 3, 4):
        for n in range(1, 2100):
            size = kernel._block_size(n, threads)
            blocks = [min(size, n - b0) for b0 in range(0, n, size)]
            assert 1 <= size <= kernel.BLOCK
            chunks = np.array_split(np.array(blocks), min(threads, len(blocks)))
            loads = [int(c.sum()) for c in chunks]
            assert max(loads) - min(loads) <= size, (n, threads, size, loads)
    assert kernel._block_size(132, 2) == 33 and kernel._block_size(1024, 2) == kernel.BLOCK


def _rollout_pair(n, threaded=None, **kw):
    cores = []
    for _ in range(2):
        core = SeatCore(n, EnvConfig(backend="numba", episode_s=6.0, **kw), threaded=threaded)
        for i in range(n):
            core.rngs[i] = np.random.default_rng(100 + i)
        core.reset_plants(np.arange(n), {"road_class": "D"})
        core.record = True
        cores.append(core)
    return cores


# the compiled H-step call, serial and threaded (5 plants of which one idle; 13: a block widened to 16 lanes), and
# the step-by-step path a core with Python between its steps takes (sensor noise, a passive twin, history)
@pytest.mark.parametrize(
    "n, threaded, kw",
    [(5, False, {}), (5, True, {"guard": True, "action_mode": "residual"}), (13, None, {}),
     (5, None, {"sensor_noise": True, "reward_baseline": "passive", "history_steps": 2})],
)  # fmt: skip
def test_a_rollout_is_its_steps_taken_one_at_a_time(n, threaded, kw):
    """SeatCore.rollout of H steps gives what H calls of step give, to the bit: every step's rows, samples and
    observation, and the state the plants are left in."""
    stepped, rolled = _rollout_pair(n, threaded, **kw)
    assert rolled.rolls_in_one_call == (not kw.get("sensor_noise"))
    rng = np.random.default_rng(3)
    active = np.ones(n, dtype=bool)
    active[1] = False
    for h in (1, 7, 30):
        actions = rng.uniform(-1, 1, (n, h))
        rows, samples = [], []
        for j in range(h):
            obs, out = stepped._advance(actions[:, j], active)
            rows.append(out)
            samples.append(stepped._recorded.copy())
        obs_r, out_r, rec_r = rolled.rollout(actions, active)
        assert np.array_equal(out_r, np.stack(rows)) and np.array_equal(rec_r, np.stack(samples))
        assert np.array_equal(obs_r, obs) and np.array_equal(rolled.observe(), stepped.observe())
        for name in ("x", "steps", "_plant_values", "_sensors", "_trace", "_recorded", "_past"):
            assert np.array_equal(getattr(rolled, name), getattr(stepped, name)), name
        assert np.array_equal(rolled.filter.state, stepped.filter.state) and rolled._trace_pos == stepped._trace_pos
    assert rolled.steps[0] == 38 and rolled.steps[1] == 0


def test_a_rollout_refuses_bad_actions_and_steps_past_the_episode_before_taking_any():
    (core,) = _rollout_pair(3)[:1]
    x = core.x.copy()
    with pytest.raises(ValueError, match="actions must be real numbers, 3 rows"):
        core.rollout(np.zeros((2, 4)))
    with pytest.raises(ValueError, match="actions must be finite"):
        core.rollout(np.array([[0.0, 0.0], [0.0, np.nan], [0.0, 0.0]]))
    with pytest.raises(ValueError, match="active must be 3 booleans"):
        core.rollout(np.zeros((3, 2)), np.ones(2, dtype=bool))
    with pytest.raises(RuntimeError, match="past the end of its episode"):
        core.rollout(np.zeros((3, core.cfg.max_episode_steps + 1)))
    assert np.array_equal(core.x, x) and not core.steps.any()
    core.rollout(np.zeros((3, core.cfg.max_episode_steps)))  # the whole episode, to its last step
    assert (core.steps == core.cfg.max_episode_steps).all()


@pytest.mark.parametrize("mode", ["absolute", "residual"])
def test_a_plan_of_pressures_gives_each_steps_actions(mode):
    """action_from_pressure of an N x H plan (rollout's actions) is its H columns' actions, each clipped alike."""
    core = SeatCore(3, EnvConfig(action_mode=mode, episode_s=6.0))
    core.p_opt[:] = [4e5, 5e5, 6e5]
    plan = np.random.default_rng(0).uniform(0.5e5, 9e5, (3, 5))
    actions = core.action_from_pressure(plan)
    assert actions.shape == (3, 5)
    for j in range(5):
        assert np.array_equal(actions[:, j : j + 1], core.action_from_pressure(plan[:, j]))
