"""The batched core: equilibrium, independence of plants, step convergence, agreement with solve_ivp."""

from dataclasses import replace

import numpy as np
import pytest

from nss_gym import comfort, optimum_pressure, road, sim
from nss_gym.isolator import elastic_restoring_force
from nss_gym.params import BAR


def d_class_road(duration_s, seed=0, fs=1000.0):
    return road.random_road("D", 70.0, duration_s, fs, 2.559, np.random.default_rng(seed))


def wk_rms(acc, fs=1000.0, discard_s=1.0):
    aw = comfort.weight(acc, fs)
    return np.sqrt(np.mean(aw[:, round(discard_s * fs) :] ** 2, axis=1))


P0_75 = optimum_pressure(75.0).p0_pa


def test_static_equilibrium_on_a_flat_road_stays_put():
    plant = sim.make_plant([60.0, 90.0, 60.0, 90.0], [True, True, False, False])
    p0 = [optimum_pressure(60.0).p0_pa, optimum_pressure(90.0).p0_pa, 1e5 * 1.01325, 1e5 * 1.01325]
    out = sim.simulate(np.zeros((2001, 4)), p0, plant)
    assert np.max(np.abs(out["x_final"])) < 1e-12
    assert np.max(np.abs(out["seat_acc_m_s2"])) < 1e-9


def test_a_disturbed_seat_settles_back():
    plant = sim.make_plant([75.0, 75.0], [True, False])
    x0 = sim.initial_state(2)
    x0[:, sim.SEAT] = 0.01  # seat 10 mm up
    out = sim.simulate(np.zeros((10001, 4)), P0_75, plant, x0=x0)
    # conventional seat: back within the guide friction's dead band F_g / K, and still creeping towards 0
    iso, conv = plant.params.isolator, plant.params.conventional
    band = iso.guide_friction_n / conv.stiffness_n_per_m
    assert 0 < out["zs_m"][1, -1] < band and out["zs_m"][1, -1] < out["zs_m"][1, -1001]
    frictionless = sim.make_plant([75.0], [False], sim.PlantParams(isolator=replace(iso, guide_friction_n=0.0)))
    out0 = sim.simulate(np.zeros((10001, 4)), P0_75, frictionless, x0=x0[:1])
    assert abs(out0["zs_m"][0, -1]) < 1e-6  # without friction: back in place
    # NSS seat at the optimum: k_r ~ 0 near the tangency, so it creeps back (no other equilibrium), held up by
    # friction: where it is after 10 s, its elastic restoring force is within the Coulomb forces' reach
    nss = out["zs_m"][0]
    assert np.all(np.diff(nss[500:]) <= 1e-12) and 0 < nss[-1] < 0.01
    z = nss[-1]
    ps0 = plant.batch.ps0_pa[0]
    f_r = float(elastic_restoring_force(z, P0_75, ps0, 75.0, iso))
    pla_coulomb = 2 * iso.pla.friction_area_m2 * (P0_75 - iso.ambient_pressure_pa) * z / np.hypot(0.172, z)
    assert 0 < f_r <= iso.guide_friction_n + pla_coulomb


def test_plants_do_not_interact():
    r = d_class_road(2.0)
    alone = sim.simulate(r, P0_75, sim.make_plant([75.0], [True]))
    crowd = sim.simulate(r, [1.5e5, P0_75, 1.5e5], sim.make_plant([60.0, 75.0, 90.0], [False, True, True]))
    # the same to round-off (BLAS may sum a larger batch in another order)
    np.testing.assert_allclose(alone["seat_acc_m_s2"][0], crowd["seat_acc_m_s2"][1], rtol=1e-9, atol=1e-9)


def test_halving_the_step_changes_wk_rms_and_travel_by_rk4s_error_only():  # bench.py section 5 runs 20 s
    """The numpy reference's RK4 at 1 kHz against itself at 2 kHz, on 5 s of class D road. Measured here: Wk rms
    8.4e-6 apart at most (NSS seat, 90 kg), travel 2.2e-6 m. A second-order (midpoint) step in its place gives
    2.1e-5..4.8e-5 and 1.2e-5 m, so the tolerances (2e-5, 5e-6 m) sit between the two: 2.4x and 2.3x the
    measured error. (The compiled kernel is held to this reference by tests/test_kernel.py.)"""
    r = d_class_road(5.0, seed=1)
    m, kinds = [60.0, 90.0, 60.0, 90.0], [True, True, False, False]
    p0 = [optimum_pressure(60.0).p0_pa, optimum_pressure(90.0).p0_pa, 1.5e5, 1.5e5]
    coarse = sim.simulate(r, p0, sim.make_plant(m, kinds), backend="numpy")
    fine = sim.simulate(r, p0, sim.make_plant(m, kinds, sim.PlantParams(substeps=2)), backend="numpy")
    rel = np.abs(wk_rms(fine["seat_acc_m_s2"]) / wk_rms(coarse["seat_acc_m_s2"]) - 1)
    assert np.all(rel < 2e-5), rel
    assert np.abs(fine["zs_m"] - coarse["zs_m"]).max() < 5e-6


@pytest.fixture(scope="module")
def solve_ivp_d5():
    """5 s of class D road, the NSS and conventional seats at 75 kg, integrated by DOP853 at rtol 1e-9 (once for
    both backends' checks: it takes ~10 s)."""
    r = d_class_road(5.0, seed=2)
    plant = sim.make_plant([75.0, 75.0], [True, False])
    return r, plant, sim.simulate_reference(r, P0_75, plant, rtol=1e-9, atol=1e-12)


@pytest.mark.parametrize("backend", ["auto", "numpy"])
def test_agrees_with_solve_ivp_on_a_5s_class_d_run(backend, solve_ivp_d5):  # benchmarks/bench.py section 5 runs 20 s
    """RK4 at 1 kHz (the compiled loop, and the numpy reference) against DOP853 at rtol 1e-9 on 5 s of class D
    road, 75 kg. Measured here: Wk rms 2.6e-5 apart (NSS seat; 1.2e-6 conventional), travel 4.5e-6 m. A
    midpoint step gives 1.4e-4 and 2.6e-5 m: the tolerances (5e-5, 1e-5 m) are 1.9x and 2.2x the measured
    error, below what a second-order integrator reaches."""
    r, plant, ref = solve_ivp_d5
    rk4 = sim.simulate(r, P0_75, plant, backend=backend)
    rel = np.abs(wk_rms(rk4["seat_acc_m_s2"]) / wk_rms(ref["seat_acc_m_s2"]) - 1)
    assert np.all(rel < 5e-5), rel
    np.testing.assert_allclose(rk4["zs_m"], ref["zs_m"], atol=1e-5)  # 10 um of seat travel


def test_controller_is_called_at_the_control_rate_and_its_pressure_used():
    calls = []

    def ctrl(out):
        calls.append(out["zs_m"].copy())
        return np.full(1, 5.0 * BAR)

    out = sim.simulate(np.zeros((1001, 4)), 1.01325 * BAR, sim.make_plant([75.0], [True]), controller=ctrl)
    assert len(calls) == 50  # 1 s at 50 Hz
    assert out["pla_pressure_pa"][0, 0] == pytest.approx(1.01325 * BAR)
    assert out["pla_pressure_pa"][0, -1] == pytest.approx(5.0 * BAR)


def test_bad_input_raises():
    plant = sim.make_plant([75.0, 75.0], [True, False])
    with pytest.raises(ValueError, match="road must be"):
        sim.simulate(np.zeros((10, 3)), P0_75, plant)
    with pytest.raises(ValueError, match=r"\[40, 150\] kg"):
        sim.make_plant([20.0], [True])
    with pytest.raises(ValueError, match="substeps"):
        sim.PlantParams(substeps=0)


def test_static_state_on_an_uneven_road_stays_put():
    plant = sim.make_plant([75.0, 75.0], [True, False])
    z0 = np.array([[0.01, -0.02, 0.005, 0.0]] * 2)
    x0 = sim.static_state(z0, plant.car)
    out = sim.simulate(np.repeat(z0[:1], 501, axis=0), P0_75, plant, x0=x0)
    assert np.max(np.abs(out["x_final"] - x0)) < 1e-12
    assert np.max(np.abs(out["zs_m"])) < 1e-12


def test_per_plant_seat_parameters_run_on_the_reference_and_refuse_the_compiled_loop():
    """Two plants with different seat parameters each see their own; backend='numba' says it cannot do that."""
    from nss_gym.params import seat_values

    plant = sim.make_plant([75.0, 75.0], [True, True])
    base = np.array(seat_values(plant.params.isolator))
    seat = np.stack([base, base * [2.0, 1.0, 1.0]], axis=1)  # the second plant twice as damped
    mixed = sim.Plant(plant.params, replace(plant.batch, seat=seat), plant.car)
    r = d_class_road(2.0)
    out = sim.simulate(r, P0_75, mixed)
    same = sim.simulate(r, P0_75, plant)
    np.testing.assert_allclose(out["seat_acc_m_s2"][0], same["seat_acc_m_s2"][0], rtol=1e-9, atol=1e-9)
    assert wk_rms(out["seat_acc_m_s2"][1:]) != pytest.approx(wk_rms(out["seat_acc_m_s2"][:1]), rel=1e-3)
    with pytest.raises(ValueError, match="per-plant seat parameters"):
        sim.simulate(r, P0_75, mixed, backend="numba")


@pytest.mark.parametrize("n", [2, 3, 7, 21, 33, 64])
def test_a_plants_derivative_does_not_depend_on_where_it_lies_in_the_batch(n):
    """sim.derivatives of n copies of one plant's state: every row is the first, bit for bit. The MPC's branching
    rollout and the study's split parts rest on this; a BLAS matrix product can round a row by its place in a
    small batch."""
    rng = np.random.default_rng(n)
    plant = sim.make_plant([75.0] * n, [True] * n)
    x = np.tile(rng.normal(0.0, 1e-2, (1, 16)), (n, 1))
    z0, z0_dot = np.tile(rng.normal(0.0, 1e-2, (1, 4)), (n, 1)), np.tile(rng.normal(0.0, 0.1, (1, 4)), (n, 1))
    xdot, f = sim.derivatives(x, z0, z0_dot, np.full(n, 5.93 * BAR), plant)
    assert np.array_equal(xdot, np.tile(xdot[:1], (n, 1))) and np.array_equal(f, np.full(n, f[0]))
