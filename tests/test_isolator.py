"""Eqs 10-15: stiffness, levelling, the optimum, and the paper's §3 numbers."""

import dataclasses
import itertools
import math
from dataclasses import replace

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

import nss_gym
from nss_gym import isolator as iso
from nss_gym import pneumatics as pn
from nss_gym.params import BAR

Z40 = np.linspace(-0.040, 0.040, 16001)  # 5 um grid over the paper's +-40 mm


# --- the paper's §3 numbers --------------------------------------------------------
def test_75kg_levelling_pressure_is_3_77_bar():
    assert nss_gym.static_pressure_bar(75.0) == pytest.approx(3.77, abs=0.01)


def test_75kg_optimum_is_5_93_bar_at_5_39_mm():
    r = nss_gym.optimum_pressure(75.0)
    assert r.p0_bar == pytest.approx(5.93, abs=0.02)
    assert r.zs_mm == pytest.approx(5.39, abs=0.05)
    assert r.ps0_bar == pytest.approx(3.77, abs=0.01)
    assert r.iterations >= 1


def test_defaults_are_the_calibration_of_the_paper_optimum(params):
    """The air-spring defaults must be what calibrate_air_spring() finds from §3's numbers."""
    fitted = iso.calibrate_air_spring(params)
    for f in dataclasses.fields(fitted):
        assert getattr(fitted, f.name) == pytest.approx(getattr(params.air_spring, f.name), rel=1e-9), f.name


def test_calibration_follows_other_targets(params):
    """Calibrating to another optimum must reproduce that optimum (the fit is not hard-wired)."""
    spring = iso.calibrate_air_spring(params, p0_bar=6.1, zs_mm=4.0)
    r = nss_gym.optimum_pressure(75.0, dataclasses.replace(params, air_spring=spring))
    assert r.p0_bar == pytest.approx(6.1, abs=1e-6)
    assert r.zs_mm == pytest.approx(4.0, abs=1e-6)


def test_air_spring_natural_frequency_contradiction(params):
    """Stability at z_s = 0 forces k_s(0) >= 2 A (P0 - Pa) / L0, so f_n >= 1.86 Hz, not the paper's 1.7 Hz."""
    r = nss_gym.optimum_pressure(75.0)
    k_nss0 = 2 * params.pla.piston_area_m2 * (r.p0_pa - params.ambient_pressure_pa) / params.geometry.joint_distance_m
    bound_hz = math.sqrt(k_nss0 / 75.0) / (2 * math.pi)
    assert bound_hz == pytest.approx(1.86, abs=0.01)
    assert r.natural_frequency_hz >= bound_hz


# --- stiffness: analytic (jets) against finite differences and against Eq 13 ---------
@pytest.mark.parametrize("mass", [60.0, 75.0, 90.0])
@pytest.mark.parametrize("p0_bar", [1.01325, 4.0, 5.93, 7.0])
def test_stiffness_equals_finite_difference_of_the_force(params, mass, p0_bar):
    ps0 = iso.levelling_pressure_pa(mass, params)
    z = np.linspace(-0.039, 0.039, 27)
    h = 1e-5

    def force(zz):  # plain floats, no jets: the force the simulator uses, at rest
        return iso.restoring_force(zz, 0.0, p0_bar * BAR, ps0, mass, params)

    fd = (force(z + h) - force(z - h)) / (2 * h)
    k = nss_gym.restoring_stiffness(z, p0_bar, mass)
    np.testing.assert_allclose(k, fd, rtol=1e-6, atol=1e-3)
    # and the slope dk_r/dz_s against a difference of k_r
    _, dk = iso.stiffness_derivatives(z, p0_bar * BAR, ps0, params, order=1)
    kk = lambda zz: iso.stiffness_derivatives(zz, p0_bar * BAR, ps0, params, order=0)[0]  # noqa: E731
    np.testing.assert_allclose(dk, (kk(z + h) - kk(z - h)) / (2 * h), rtol=1e-5, atol=1.0)


def test_stiffness_matches_the_papers_eq13(params):
    """Eq 13 transcribed: k_r = k_s - 2A(P0 g - Pa) L0^2/a2^3 + 2 A P0 n g z^2 / ((a1 + a2) a2^2)."""
    mass, p0 = 75.0, 5.93 * BAR
    ps0 = iso.levelling_pressure_pa(mass, params)
    A, n, d0 = params.pla.piston_area_m2, params.pla.polytropic_index, params.pla.initial_displacement_m
    L0, pa = params.geometry.joint_distance_m, params.ambient_pressure_pa
    z = np.linspace(-0.04, 0.04, 41)
    a1, a2 = d0 - L0, np.sqrt(L0**2 + z**2)
    g = (d0 / (a1 + a2)) ** n
    eq13 = (
        iso.air_spring_stiffness(z, ps0, params)
        - 2 * A * (p0 * g - pa) * L0**2 / a2**3
        + 2 * A * p0 * n * g * z**2 / ((a1 + a2) * a2**2)
    )
    np.testing.assert_allclose(nss_gym.restoring_stiffness(z, 5.93, mass), eq13, rtol=1e-12, atol=1e-8)


def test_air_spring_stiffness_matches_eq12_with_the_restoring_sign(params):
    """Eq 12's first two terms are +dF_s/dz; the restoring stiffness is their negative."""
    a, pa = params.air_spring, params.ambient_pressure_pa
    ps0 = iso.levelling_pressure_pa(75.0, params)
    z = np.linspace(-0.04, 0.04, 41)
    area, vol = pn.air_spring_area(z, a), pn.air_spring_volume(z, a)
    p = ps0 * (a.volume_m3 / vol) ** a.polytropic_index
    d_area = a.area_m2 * (a.area_slope_per_m + 2 * a.area_curvature_per_m2 * z)
    eq12_spring_terms = (p - pa) * d_area - a.polytropic_index * p * area * area / vol  # dV/dz = A_s
    np.testing.assert_allclose(iso.air_spring_stiffness(z, ps0, params), -eq12_spring_terms, rtol=1e-12)


def test_damping_terms_vanish_at_rest(params):
    ps0 = iso.levelling_pressure_pa(75.0, params)
    z = np.linspace(-0.04, 0.04, 33)
    np.testing.assert_array_equal(
        iso.restoring_force(z, 0.0, 5.93e5, ps0, 75.0, params),
        iso.elastic_restoring_force(z, 5.93e5, ps0, 75.0, params),
    )


def test_eq15_seed_zeroes_the_stiffness_at_the_centre(params):
    ps0 = iso.levelling_pressure_pa(75.0, params)
    seed = iso.seed_pressure_pa(ps0, params)
    k0 = nss_gym.restoring_stiffness(0.0, seed / BAR, 75.0)
    assert abs(k0) < 1e-8 * float(iso.air_spring_stiffness(0.0, ps0, params))


# --- the optimum is the stability limit ---------------------------------------------
@pytest.mark.parametrize("mass", [60.0, 75.0, 90.0])
def test_at_the_optimum_the_minimum_stiffness_is_zero(params, mass):
    r = nss_gym.optimum_pressure(mass)
    k = nss_gym.restoring_stiffness(Z40, r.p0_bar, mass)
    k_scale = float(iso.air_spring_stiffness(0.0, r.ps0_bar * BAR, params))
    assert k.min() >= -1e-9 * k_scale  # not negative beyond round-off
    assert k.min() <= 1e-4 * k_scale  # and zero (up to the 5 um grid) near the tangency
    assert abs(Z40[np.argmin(k)] * 1e3 - r.zs_mm) < 0.01


@pytest.mark.parametrize("mass", [60.0, 75.0, 90.0])
def test_above_the_optimum_stiffness_goes_negative_below_it_stays_positive(mass):
    r = nss_gym.optimum_pressure(mass)
    assert nss_gym.restoring_stiffness(Z40, r.p0_bar + 0.01, mass).min() < 0
    assert nss_gym.restoring_stiffness(Z40, r.p0_bar - 0.01, mass).min() > 0


@given(mass=st.floats(min_value=40.0, max_value=150.0))
def test_newton_converges_from_the_seed_over_the_supported_range(mass):
    r = nss_gym.optimum_pressure(mass)
    assert r.iterations <= 10
    assert abs(r.residual_n_per_m) < 1e-6
    assert abs(r.residual_slope_n_per_m2) < 1e-3
    assert 1.01325 < r.p0_bar < r.seed_p0_bar  # the tangency sits below the Eq 15 seed
    k = nss_gym.restoring_stiffness(Z40, r.p0_bar, mass)
    assert k.min() >= -1e-9 * 1e4  # a global minimum over the travel, not just a local one


def test_optimum_rises_with_mass():
    p = [nss_gym.optimum_pressure(m).p0_bar for m in (60.0, 75.0, 90.0)]
    assert p[0] < p[1] < p[2]


def test_newton_failure_reports_residuals(params):
    ps0 = iso.levelling_pressure_pa(75.0, params)
    with pytest.raises(iso.OptimumNotConverged, match="residuals"):
        iso.solve_optimum_pa(ps0, params, max_iter=1)


# --- Fig 5: free vibration from 25 mm -------------------------------------------------
def _coulomb_reach_n(z, p0_pa, p) -> float:
    """The most the guide's and the PLA seals' Coulomb forces can hold against, at travel z [N]."""
    l0 = p.geometry.joint_distance_m
    return p.guide_friction_n + 2 * p.pla.friction_area_m2 * (p0_pa - p.ambient_pressure_pa) * abs(z) / np.hypot(l0, z)


def test_free_vibration_below_the_optimum_returns_to_centre():
    r = nss_gym.optimum_pressure(75.0)
    p = iso.DEFAULT_PARAMS
    frictionless = replace(p, guide_friction_n=0.0, pla=replace(p.pla, friction_area_m2=0.0))
    ps0 = iso.levelling_pressure_pa(75.0, p)
    undershoot = []
    for p0 in (1.01325, 4.0, 5.0, r.p0_bar):
        fv = iso.free_vibration(p0, 75.0, duration_s=6.0)
        assert not fv.end_stop_contact
        if p0 < r.p0_bar:
            # it stops where the elastic restoring force falls within the Coulomb forces' reach ...
            z = fv.zs_m[-1]
            f_r = float(iso.elastic_restoring_force(z, p0 * BAR, ps0, 75.0, p))
            assert abs(f_r) <= _coulomb_reach_n(z, p0 * BAR, p)
            assert abs(z) < 0.01
            # ... and without friction it returns to within 0.5 mm of the centre
            assert abs(iso.free_vibration(p0, 75.0, duration_s=6.0, params=frictionless).zs_m[-1]) < 0.5e-3
        undershoot.append(max(0.0, -fv.zs_m.min()))
    # §3: "for P0 < P0_bar, the higher the pressure, the lower the displacement"
    assert all(a >= b for a, b in itertools.pairwise(undershoot))
    assert undershoot[0] > 1e-3  # with the PLAs vented the seat does swing through the centre


def test_free_vibration_at_the_optimum_creeps_back_without_a_new_equilibrium():
    """At the tangency k_r ~ 0: friction nearly balances the restoring force, but no equilibrium but z_s = 0."""
    r = nss_gym.optimum_pressure(75.0)
    fv = iso.free_vibration(r.p0_bar, 75.0, duration_s=6.0)
    late = fv.zs_m[fv.t_s > 0.5]
    assert np.all(np.diff(late) <= 1e-12) and 0 < late[-1] < 0.025  # monotone, still on its way back
    assert fv.zs_dot_m_s[-1] < 0
    assert [z for z, _ in iso.equilibria(r.p0_bar, 75.0)] == [0.0]


def test_free_vibration_above_the_optimum_settles_off_centre():
    r = nss_gym.optimum_pressure(75.0)
    p0 = r.p0_bar + 0.5
    eq = iso.equilibria(p0, 75.0)
    stable_off = [z for z, s in eq if s and abs(z) > 0.005]
    assert any(abs(z) < 1e-9 and not s for z, s in eq)  # the centre has become unstable
    fv = iso.free_vibration(p0, 75.0, duration_s=6.0)
    # it settles near the stable equilibrium, where the net elastic force is within the Coulomb forces' reach
    z = fv.zs_m[-1]
    p = iso.DEFAULT_PARAMS
    ps0 = iso.levelling_pressure_pa(75.0, p)
    assert min(abs(z - ze) for ze in stable_off) < 0.25 * min(abs(ze) for ze in stable_off)
    net = -float(iso.elastic_restoring_force(z, p0 * BAR, ps0, 75.0, p)) + float(iso.end_stop_force(z, 0.0, p.end_stop))
    assert abs(net) <= _coulomb_reach_n(z, p0 * BAR, p)


def test_end_stop_pushes_back_only(params):
    es = params.end_stop
    assert iso.end_stop_force(0.039, 1.0, es) == 0.0
    assert iso.end_stop_force(0.041, 0.0, es) == pytest.approx(-es.stiffness_n_per_m * 0.001)
    assert iso.end_stop_force(-0.041, 0.0, es) == pytest.approx(es.stiffness_n_per_m * 0.001)
    assert iso.end_stop_force(0.0401, -10.0, es) == 0.0  # leaving fast: no pull
    # continuous at touch-down: the damping ramps in with penetration
    assert abs(iso.end_stop_force(0.040 + 1e-9, 1.0, es)) < 1e-2
    deep = iso.end_stop_force(0.045, 0.1, es)
    assert deep == pytest.approx(-(es.stiffness_n_per_m * 0.005 + es.damping_n_s_per_m * 0.1))


# --- bad input ------------------------------------------------------------------------------
@pytest.mark.parametrize("mass", [0.0, -75.0, float("nan"), float("inf"), 39.9, 150.1, "heavy", None])
def test_bad_masses_raise_with_the_range(mass):
    for call in (
        lambda: nss_gym.optimum_pressure(mass),
        lambda: nss_gym.static_pressure_bar(mass),
        lambda: nss_gym.restoring_stiffness(0.0, 5.0, mass),
    ):
        with pytest.raises(ValueError, match=r"\[40, 150\] kg"):
            call()


@pytest.mark.parametrize("p0_bar", [0.5, 1.0, float("nan"), 12.0])
def test_pressures_outside_ambient_to_rated_raise(p0_bar):
    with pytest.raises(ValueError, match=r"PLA pressure must be within \[1.0132, 11\] bar abs"):
        nss_gym.restoring_stiffness(0.0, p0_bar, 75.0)
    with pytest.raises(ValueError, match=r"PLA pressure must be within \[1.0132, 11\] bar abs"):
        iso.free_vibration(p0_bar, 75.0)


def test_bad_travel_raises():
    with pytest.raises(ValueError, match="zs_m must be finite"):
        nss_gym.restoring_stiffness(np.array([0.0, np.nan]), 5.0, 75.0)
    with pytest.raises(ValueError, match=r"zs_m must be within \[-0.1, 0.1\] m"):
        nss_gym.restoring_stiffness(0.5, 5.0, 75.0)


def test_wrong_params_type_raises():
    with pytest.raises(TypeError):
        nss_gym.optimum_pressure(75.0, params={"mass": 1})


def test_batched_optimum_is_each_single_solve_bit_for_bit(params):
    """An env's resets solve Eq 14 for all their passengers at once (solve_optima_pa): each element stops on its
    own convergence, so it is exactly the single solve (iterations included), whatever the batch around it."""
    masses = np.linspace(40.0, 150.0, 12)
    ps0 = np.array([iso.levelling_pressure_pa(m, params) for m in masses])
    for tols in ({}, {"tol_p_pa": 0.1, "tol_z_m": 1e-6}):  # the second: they stop apart, after 4 or 5 steps
        p0, z, it = iso.solve_optima_pa(ps0, params, **tols)
        single = [iso.solve_optimum_pa(v, params, **tols) for v in ps0]
        assert p0.tolist() == [s[0] for s in single] and z.tolist() == [s[1] for s in single]
        assert it.tolist() == [s[2] for s in single]
    assert sorted(set(it.tolist())) == [4, 5]
    p0 = iso.solve_optima_pa(ps0, params)[0]
    assert iso.optimum_pressures_pa(masses[::-1], params).tolist() == p0[::-1].tolist()
    assert iso.optimum_pressures_pa([75.0], params)[0] == iso.optimum_pressure_pa(75.0, params)
    with pytest.raises(ValueError, match=r"mass_kg must be within \[40, 150\] kg"):
        iso.optimum_pressures_pa([75.0, 151.0], params)
    with pytest.raises(iso.OptimumNotConverged, match=f"P_s0 = {ps0[3] / 1e5:.4f} bar abs"):
        iso.solve_optima_pa(ps0[3:5], params, max_iter=1)
