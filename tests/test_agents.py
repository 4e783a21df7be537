import numpy as np
import pytest

import nss_gym
from agents import controller_factory, get_policy
from nss_gym import sim
from nss_gym.isolator import levelling_pressure_pa


def test_passive_optimum_reads_the_mass_off_the_air_spring_pressure():
    masses = [60.0, 75.0, 90.0]
    obs = np.zeros((3, len(sim.OBS_FIELDS)))
    obs[:, -1] = [levelling_pressure_pa(m) for m in masses]
    p = get_policy("passive-optimum").act(obs)
    np.testing.assert_allclose(p, [nss_gym.optimum_pressure(m).p0_pa for m in masses], rtol=1e-9)


def test_no_nss_vents_to_ambient():
    p = get_policy("no-nss").act(np.zeros((2, len(sim.OBS_FIELDS))))
    np.testing.assert_array_equal(p, 101_325.0)


def test_unknown_policy_lists_the_valid_ones():
    with pytest.raises(ValueError, match="valid: no-nss, passive-optimum"):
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
