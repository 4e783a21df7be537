import dataclasses

import pytest

from nss_gym.params import AirSpringParams, EndStopParams, IsolatorParams, NSSGeometry, PLAParams


def test_paper_values_are_the_defaults():
    p = IsolatorParams()
    assert p.pla.piston_area_m2 == pytest.approx(1800e-6)  # §3: A = 1800 mm^2
    assert p.pla.rod_diameter_m == pytest.approx(0.020)  # §3
    assert p.pla.stroke_m == pytest.approx(0.040)  # §3
    assert p.pla.initial_displacement_m == pytest.approx(0.010)  # §3: d0
    assert p.geometry.joint_distance_m == pytest.approx(0.172)  # §3: L0


def test_params_are_frozen():
    p = IsolatorParams()
    with pytest.raises(dataclasses.FrozenInstanceError):
        p.ambient_pressure_pa = 1.0


@pytest.mark.parametrize(
    ("make", "name"),
    [
        (lambda: AirSpringParams(volume_m3=0.0), "volume_m3 must be > 0"),
        (lambda: AirSpringParams(area_m2=-1e-3), "area_m2 must be > 0"),
        (lambda: AirSpringParams(polytropic_index=1.6), r"polytropic_index must be within \[1.0, 1.4\]"),
        (lambda: AirSpringParams(structural_damping_n_per_m=float("nan")), "structural_damping_n_per_m must be finite"),
        (lambda: PLAParams(initial_displacement_m=0.05), r"initial_displacement_m must be within \(0, stroke_m"),
        (lambda: IsolatorParams(friction_velocity_m_s=0.0), "friction_velocity_m_s must be > 0"),
        (lambda: NSSGeometry(joint_distance_m=0.0), "joint_distance_m must be > 0"),
        (lambda: EndStopParams(travel_limit_m=-0.01), "travel_limit_m must be > 0"),
        (lambda: IsolatorParams(mass_range_kg=(90.0, 60.0)), "mass_range_kg must be 0 < min < max"),
        (lambda: IsolatorParams(damping_frequency_hz=0.0), "damping_frequency_hz must be > 0"),
        # a 150 mm travel would pull the piston out of its 40 mm stroke (Eq 5)
        (lambda: IsolatorParams(end_stop=EndStopParams(travel_limit_m=0.15)), "end_stop.travel_limit_m = 0.15 m"),
        # non-numeric values are refused by name, not by a TypeError deep in a comparison
        (lambda: IsolatorParams(guide_friction_n="7"), "IsolatorParams.guide_friction_n must be a number"),
        (lambda: PLAParams(friction_area_m2=None), "PLAParams.friction_area_m2 must be a number"),
        (lambda: AirSpringParams(structural_damping_n_per_m=True), "structural_damping_n_per_m must be a number"),
    ],
)
def test_unphysical_params_raise_naming_the_argument(make, name):
    with pytest.raises(ValueError, match=name):
        make()


def test_a_non_numeric_parameter_names_itself():
    with pytest.raises(ValueError, match=r"IsolatorParams.guide_friction_n must be a number, got 'x'"):
        IsolatorParams(guide_friction_n="x")
