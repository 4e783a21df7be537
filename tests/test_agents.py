import numpy as np
import pytest

import nss_gym
from agents import controller_factory, get_policy
from nss_gym import sim
from nss_gym.isolator import levelling_pressure_pa


def test_passive_optimum_reads_the_mass_off_the_air_spring_pressure():
    masses = [60.0, 75.0, 90.0]
    obs = np.zeros((3, len(sim.OBS_FIELDS)))
    obs[:, -1] = [levelling_pressure_pa(m) / 1e5 for m in masses]  # bar abs
    p = get_policy("passive-optimum").act(obs)
    np.testing.assert_allclose(p, [nss_gym.optimum_pressure(m).p0_pa for m in masses], rtol=1e-9)


def test_no_nss_vents_to_ambient():
    p = get_policy("no-nss").act(np.zeros((2, len(sim.OBS_FIELDS))))
    np.testing.assert_array_equal(p, 101_325.0)


def test_unknown_policy_lists_the_valid_ones():
    with pytest.raises(ValueError, match="valid: no-nss, passive-optimum, preview-mpc, zero-stiffness"):
        get_policy("best")


def test_controller_rejects_non_finite_commands():
    class Bad:
        name, dynamic, control_hz = "bad", True, 50.0

        def reset(self):
            pass

        def act(self, obs):
            return np.full(obs.shape[0], np.nan)

    ctrl = controller_factory(Bad())(sim.make_plant([75.0], [True]))
    with pytest.raises(ValueError, match="non-finite"):
        ctrl.initial_pressure_pa()


def test_zero_stiffness_holds_the_margin_at_the_current_travel():
    pol = get_policy("zero-stiffness")
    zs_mm = np.array([-20.0, 0.0, 5.39, 15.0])
    obs = np.zeros((4, len(sim.OBS_FIELDS)))
    obs[:, 0] = zs_mm
    obs[:, -1] = levelling_pressure_pa(75.0) / 1e5
    p = pol.act(obs)  # at rest, so the look-ahead travel is the current one
    k = [float(nss_gym.restoring_stiffness(z * 1e-3, pb / 1e5, 75.0)) for z, pb in zip(zs_mm, p, strict=True)]
    for z, kk, pb in zip(zs_mm, k, p, strict=True):
        if 1.01325e5 < pb < 8e5:  # not clipped
            assert kk == pytest.approx(pol.margin, rel=1e-6), z
    # near the tangency the margin needs less than the optimum pressure, far from it more
    opt = nss_gym.optimum_pressure(75.0).p0_pa
    assert p[2] < opt < p[0]


def test_zero_stiffness_looks_ahead_by_the_valve_lag():
    pol = get_policy("zero-stiffness")
    obs = np.zeros((2, len(sim.OBS_FIELDS)))
    obs[:, -1] = levelling_pressure_pa(75.0) / 1e5
    obs[:, 0] = -20.0
    obs[1, 1] = 0.4  # moving up at 0.4 m/s: in 50 ms it is at 0 mm, where less pressure is safe
    p = pol.act(obs)
    assert p[1] < p[0]
