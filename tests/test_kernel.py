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


@pytest.mark.parametrize("n", [3, 64])  # the serial kernel, and the threaded one from PARALLEL_FROM plants
def test_kernel_equals_numpy_reference_at_every_step(n):
    ref, fast = twin_cores(n, mass_range_kg=(40.0, 150.0), bump_probability=0.5)
    assert not ref.use_kernel and fast.use_kernel
    rng = np.random.default_rng(0)
    for k in range(300 if n < 10 else 40):
        a = rng.uniform(-1.2, 1.2, (n, 1))
        active = None if k % 7 else rng.random(n) < 0.8
        out_r, out_f = ref.step(a, active), fast.step(a, active)
        on = np.ones(n, dtype=bool) if active is None else active  # others: reward and info are the caller's
        np.testing.assert_allclose(out_f[0], out_r[0], rtol=1e-6, atol=1e-6)  # float32 observations
        np.testing.assert_allclose(out_f[1][on], out_r[1][on], rtol=1e-9, atol=1e-12)
        np.testing.assert_allclose(fast.x, ref.x, rtol=1e-9, atol=1e-12)
        np.testing.assert_allclose(fast.filter.state, ref.filter.state, rtol=1e-9, atol=1e-12)
        for key in ("aw_rms_step_m_s2", "seat_acc_peak_m_s2", "end_stop", "pla_pressure_bar"):
            np.testing.assert_allclose(out_f[4][key][on], out_r[4][key][on], rtol=1e-9, atol=1e-12)


def test_kernel_refuses_to_step_past_the_episode():
    _, fast = twin_cores(1)
    fast.steps[:] = fast.cfg.max_episode_steps
    with pytest.raises(RuntimeError, match="reset it first"):
        fast.step(np.zeros((1, 1)))


def test_compiled_constant_pressure_simulation_equals_the_numpy_loop():
    """sim.simulate at a constant pressure (the study's conventional and passive seats): the compiled loop and the
    readable one give the same observables at every sample, for both seats, on two roads."""
    from nss_gym import road
    from nss_gym.isolator import optimum_pressure
    from nss_gym.sim import RECORD, PlantParams, make_plant, simulate

    p = PlantParams()
    rng = np.random.default_rng(1)
    roads = np.stack(
        [road.random_road(c, 70.0, 3.0, p.fs_hz, p.car.wheelbase_m, rng) for c in ("C", "E")]
    )  # E: rough enough to reach the end stops
    plant = make_plant([60.0, 75.0, 90.0, 75.0], [True, True, False, True], p)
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
