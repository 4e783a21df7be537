"""The calibration's steps recover what they should (short runs; the full fit is `python -m nss_gym.calibrate`)."""

from dataclasses import replace

import numpy as np
import pytest

from agents import controller_factory, get_policy
from nss_gym import calibrate, study
from nss_gym.sim import PlantParams


def test_road_scale_step_recovers_a_known_amplitude():
    """The conventional seat is linear: a target made at scale s must give back s."""
    params = PlantParams()
    cfg = study.StudyConfig(duration_s=12.0, discard_s=2.0)
    known = {"A": 0.7, "B": 1.3, "C": 0.55, "D": 1.8}
    r = study.run_road_study(
        controller_factory(get_policy("no-nss")), replace(cfg, road_scale=known), params, seats=("conventional",)
    )
    target = {(c, int(m)): (v,) for c, m, v in zip(r["class"], r["mass_kg"], r["rms"], strict=True)}
    fitted = calibrate.fit_road_scales(params, cfg, target=target)
    for c, s in known.items():
        assert fitted[c] == pytest.approx(s, rel=1e-6)


def test_nss_parameters_land_where_the_fit_says():
    iso = calibrate.with_nss(PlantParams().isolator, [5000.0, 7.0, 1e-4])
    assert iso.air_spring.structural_damping_n_per_m == 5000.0
    assert iso.guide_friction_n == 7.0
    assert iso.pla.friction_area_m2 == 1e-4
    # the air-spring curve, and so the 75 kg optimum, is untouched
    assert iso.air_spring.volume_m3 == PlantParams().isolator.air_spring.volume_m3


def test_fit_bounds_are_physical():
    bounds = dict((n, b) for n, b, _ in calibrate.NSS_FIT)
    assert bounds["pla.friction_area_m2"][1] <= 0.1 * 1.8e-3  # Coulomb friction <= 10% of the PLA's force
    assert bounds["guide_friction_n"][0] == 0.0
    lo, hi = calibrate.SEAT_X_RANGE_M
    assert np.isclose(hi - lo, 0.5)  # a driver 1.0-1.5 m behind the front axle
