"""Parameters of the seat isolator, as frozen dataclasses in SI units.

Every default cites the paper (Palomares et al., Actuators 2020, 9(4), 126;
"§3" is its Section 3) or says "chosen:" and why. Pressures are absolute, in Pa.

The air-spring curve
--------------------
The paper models a Firestone W02-358-7010 air spring with measured effective
area and volume curves (its ref. [28]) that it does not publish. We use::

    A_s(z) = A_s0 (1 + a1 z + a2 z^2),      V_s(z) = V_s0 + integral_0^z A_s dz,

a smooth form that is exact for a rigid piston of slowly varying area.
The free constants are pinned by the paper's own numbers (§3):

* ``A_s0`` by the levelling pressure: 75 kg rides at P_s0 = 3.77 bar abs
  with the PLAs horizontal, so A_s0 = m g / (P_s0 - P_a);
* ``V_s0`` and ``a1`` by the optimum: at 75 kg the tangency of Eq 14 must
  fall at P0 = 5.93 bar abs and z_s = 5.39 mm
  (:func:`nss_gym.isolator.calibrate_air_spring` solves the two equations);
* ``a2`` and ``n_s`` are chosen (below): the optimum alone cannot fix them.

What the calibration implies, and where it contradicts the paper: at z_s = 0
the NSS stiffness is 2 A (P0 - P_a) / L0 = 10.29 kN/m at P0 = 5.93 bar, so a
stable optimum needs k_s(0) >= 10.29 kN/m, i.e. an air-spring natural
frequency sqrt(k_s(0)/m)/(2 pi) >= 1.86 Hz at 75 kg -- not the "about 1.7 Hz"
the paper quotes for this spring. We keep the pressures (they are the paper's
numbers that the rest of it is built on) and accept the higher frequency:
the calibrated spring has k_s(0) = 10.785 kN/m, f_n = 1.909 Hz at 75 kg
(``python -m nss_gym.optimum`` prints it per mass).

No sprung seat-top mass (upper frame, cushion) is modelled, on either seat: Eq 10 has one sprung mass, the
passenger's, and the paper's levelling pressure (3.77 bar at 75 kg) is for it. A seat top m_t on the same
spring would lower f_n to sqrt(k_s(0) / (m + m_t)) / (2 pi): the paper's 1.7 Hz at 75 kg needs m_t = 19.5 kg
(and a larger levelling pressure than the paper's), so it would not remove the contradiction without breaking
the pressures the rest of the paper rests on.

Note on the PLA area: the paper gives a 50 mm piston "(A = 1800 mm^2)", but
pi (25 mm)^2 = 1963 mm^2. We keep A = 1800 mm^2, the effective area that the
paper's optimum is computed with (with 1963 mm^2 the Eq 15 seed and the
optimum pressure would fall by 8%).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, fields

BAR = 1.0e5  # Pa per bar


def _require(cond: bool, msg: str) -> None:
    if not cond:
        raise ValueError(msg)


def _check_finite_positive(obj) -> None:
    """Every field annotated ``float`` holds a finite real number (a ValueError naming it otherwise)."""
    for f in fields(obj):
        v = getattr(obj, f.name)
        if f.type in ("float", float):
            if isinstance(v, bool) or not isinstance(v, float | int):
                raise ValueError(f"{type(obj).__name__}.{f.name} must be a number, got {v!r}")
        if isinstance(v, float | int) and not isinstance(v, bool):
            _require(math.isfinite(v), f"{type(obj).__name__}.{f.name} must be finite, got {v}")


@dataclass(frozen=True)
class AirSpringParams:
    """Air spring of Eq 2 (Firestone W02-358-7010 in the paper)."""

    #: A_s0 [m^2], effective area at z_s = 0. Calibrated: 75 kg -> P_s0 = 3.77 bar abs (§3).
    area_m2: float = 2.667992200961277e-3
    #: a1 [1/m] in A_s = A_s0 (1 + a1 z + a2 z^2). Calibrated with V_s0 so that the
    #: 75 kg optimum is P0 = 5.93 bar abs at z_s = 5.39 mm (§3, Fig 4a).
    area_slope_per_m: float = 1.5487373794080332
    #: a2 [1/m^2]. Chosen: 0 (a linear area curve), the simplest form the two
    #: optimum conditions can pin; a later dynamic calibration may refit it.
    area_curvature_per_m2: float = 0.0
    #: V_s0 [m^3], volume at z_s = 0 (bellows plus any fittings). Calibrated with a1.
    volume_m3: float = 3.1507480819609407e-4
    #: n_s [-], polytropic index. Chosen: 1.4 (adiabatic air): at the 1-3 Hz of seat
    #: motion the bellows has no time to exchange heat.
    polytropic_index: float = 1.4
    #: eps_s [N/m], structural damping constant of Eq 2 (force eps_s/(2 pi f) z_s_dot). Not given in the paper.
    #: FITTED (``python -m nss_gym.calibrate``, a residual of Tables 2-3 on the calibration roads): c_s =
    #: eps_s / (2 pi f) = 623 N s/m at f = 1.7 Hz, within the fit's bounds of 100-1500 N s/m. As a loss factor
    #: eps_s / k_s(0) it is 0.62, far above a bare bellows' ~0.1, so it stands for all the viscous damping of the
    #: NSS seat (a seat damper beside the bellows, of the order of the conventional seat's C = 1 kN s/m).
    #: Table 3's gains rest on it: with c_s = C the bump gains fall to about -4 to -6 % (``calibrate`` prints
    #: this ablation).
    structural_damping_n_per_m: float = 6640.08

    def __post_init__(self) -> None:
        _check_finite_positive(self)
        _require(self.area_m2 > 0, f"area_m2 must be > 0, got {self.area_m2}")
        _require(self.volume_m3 > 0, f"volume_m3 must be > 0, got {self.volume_m3}")
        _require(
            1.0 <= self.polytropic_index <= 1.4,
            f"polytropic_index must be within [1.0, 1.4] (isothermal..adiabatic air), got {self.polytropic_index}",
        )
        _require(
            self.structural_damping_n_per_m >= 0,
            f"structural_damping_n_per_m must be >= 0, got {self.structural_damping_n_per_m}",
        )


@dataclass(frozen=True)
class PLAParams:
    """Pneumatic linear actuator of Eq 4 (Norgren RA/192050/MX/40, ISO 15552, §3)."""

    #: A [m^2], effective piston area of the rear chamber: 1800 mm^2 (§3).
    piston_area_m2: float = 1.8e-3
    #: Rod diameter [m]: 20 mm (§3). Descriptive: the pressurised rear (cap-side)
    #: chamber acts on the full piston area A, so the rod does not enter Eq 4.
    rod_diameter_m: float = 0.020
    #: Stroke [m]: 40 mm (§3). The piston position d_0 + d must stay within it.
    stroke_m: float = 0.040
    #: d_0 [m], initial displacement from the fully contracted position: 10 mm (§3).
    initial_displacement_m: float = 0.010
    #: n [-], polytropic index of the rear chamber. Chosen: 1.4 (adiabatic), as n_s.
    polytropic_index: float = 1.4
    #: eps_1 [N/m], structural damping of Eq 4 (force eps_1/(2 pi f) d_dot). Not given
    #: in the paper. Chosen: 500 N/m (~50 N s/m viscous at 1.7 Hz, a seal-drag order).
    structural_damping_n_per_m: float = 500.0
    #: eps_2 [m^2], Coulomb friction parameter of Eq 4 (force eps_2 (P0 - P_a)). Not given in the paper.
    #: FITTED within [0, 10% of A] (the seal friction of a pneumatic cylinder is a few % to ~10% of its
    #: theoretical force at working pressure): the fit goes to the bound, 1.8e-4 m^2 = 10% of A, i.e. 88 N
    #: along the rod at the 75 kg optimum, projected vertically by Eq 3 as 88 N x 2 |z_s| / sqrt(L0^2 + z_s^2)
    #: (10 N at 10 mm of travel). Its sign is the rod's, sgn(z_s) sgn(z_s_dot) by Eq 5, regularised as the
    #: guide's (:attr:`IsolatorParams.friction_velocity_m_s`).
    friction_area_m2: float = 0.000179994

    def __post_init__(self) -> None:
        _check_finite_positive(self)
        for name in ("piston_area_m2", "stroke_m", "initial_displacement_m"):
            _require(getattr(self, name) > 0, f"{name} must be > 0, got {getattr(self, name)}")
        _require(
            self.initial_displacement_m < self.stroke_m,
            f"initial_displacement_m must be within (0, stroke_m={self.stroke_m}), got {self.initial_displacement_m}",
        )
        _require(
            1.0 <= self.polytropic_index <= 1.4,
            f"polytropic_index must be within [1.0, 1.4], got {self.polytropic_index}",
        )
        for name in ("structural_damping_n_per_m", "friction_area_m2"):
            _require(getattr(self, name) >= 0, f"{name} must be >= 0, got {getattr(self, name)}")


@dataclass(frozen=True)
class NSSGeometry:
    """Placement of the two opposed PLAs (Fig 2)."""

    #: L0 [m], distance between each PLA's ball joints when horizontal: 172 mm (§3),
    #: which includes d_0.
    joint_distance_m: float = 0.172

    def __post_init__(self) -> None:
        _check_finite_positive(self)
        _require(self.joint_distance_m > 0, f"joint_distance_m must be > 0, got {self.joint_distance_m}")


@dataclass(frozen=True)
class EndStopParams:
    """Seat travel limits, modelled as a stiff, damped, push-only contact.

    The paper gives no travel limit. Its Figs 4-5 span z_s = +-40 mm and Fig 5's
    unstable case settles "at z_s = 40 mm", so that is the limit. Note that the
    PLA stroke (40 mm) is *not* what limits it: at z_s = 40 mm the piston has moved
    only d = 4.6 mm (Eq 5).
    """

    #: Travel limit [m], symmetric: +-40 mm (chosen: the range of the paper's Figs 4-5).
    travel_limit_m: float = 0.040
    #: Contact stiffness [N/m]. Chosen: 200 kN/m, a rubber bump stop (~20x the seat's
    #: air spring) whose contact is still resolved by a 1 kHz step.
    stiffness_n_per_m: float = 2.0e5
    #: Contact damping [N s/m]. Chosen: 1 kN s/m, a damping ratio ~0.1 of the
    #: contact at 75 kg.
    damping_n_s_per_m: float = 1.0e3
    #: Penetration over which the contact damping ramps in [m]. Chosen: 1 mm, so the
    #: contact force is continuous at touch-down (as in Hunt-Crossley contact) and a
    #: fixed-step integrator does not meet a force jump.
    damping_ramp_m: float = 1.0e-3

    def __post_init__(self) -> None:
        _check_finite_positive(self)
        for f in fields(self):
            _require(getattr(self, f.name) > 0, f"{f.name} must be > 0, got {getattr(self, f.name)}")


@dataclass(frozen=True)
class IsolatorParams:
    """The whole seat isolator: air spring, two PLAs, geometry, end stops, environment."""

    air_spring: AirSpringParams = field(default_factory=AirSpringParams)
    pla: PLAParams = field(default_factory=PLAParams)
    geometry: NSSGeometry = field(default_factory=NSSGeometry)
    end_stop: EndStopParams = field(default_factory=EndStopParams)
    #: P_a [Pa], ambient pressure. Chosen: the standard atmosphere, 1.01325 bar.
    ambient_pressure_pa: float = 101_325.0
    #: g [m/s^2]. Chosen: standard gravity.
    gravity_m_s2: float = 9.80665
    #: f [Hz] of the structural-damping terms eps/(2 pi f) of Eqs 2 and 4. The paper
    #: calls it "the excitation frequency"; a time-domain model needs one value.
    #: Chosen: 1.7 Hz, the natural frequency the paper quotes for this air spring (§3),
    #: where the seat's response -- and so the damping that matters -- lies.
    damping_frequency_hz: float = 1.7
    #: Passenger masses [kg] the model supports: (min, max). Chosen: 40-150 kg, an
    #: adult population; over it the levelling pressure stays <= 6.6 bar abs and the
    #: optimum PLA pressure within ``max_pla_pressure_pa``.
    mass_range_kg: tuple[float, float] = (40.0, 150.0)
    #: Highest PLA pressure [Pa abs] the model accepts. Chosen: 11 bar abs (10 bar
    #: gauge), the rated pressure of ISO 15552 cylinders.
    max_pla_pressure_pa: float = 11.0e5
    #: Coulomb friction of the seat's guide [N] (its linear bearings or scissor pivots), opposing z_s_dot.
    #: OUTSIDE THE PAPER: Eqs 2-5 have no such term, but every real suspension seat has one, and it belongs to
    #: the seat's *structure*: it acts on both seats alike, the NSS seat and the conventional K, C seat
    #: (:func:`nss_gym.sim.seat_force`), as the end stops do. Friction is an identified, dominant parameter of
    #: measured suspension seats (Stein et al., Int. J. Ind. Ergon. 38, 2008; Qiu, J. Ergonomics 7(6), 2017,
    #: whose seat's transmissibility depends on the excitation magnitude). FITTED (a residual) within [0, 25] N:
    #: 7.7 N, 1.3% of a 60 kg passenger's weight.
    guide_friction_n: float = 7.65395
    #: Regularisation velocity v_f [m/s] of every Coulomb term (the guide's, and the PLA seals' of Eq 4):
    #: sgn(v) is taken as tanh(v / v_f). Chosen: 1 mm/s, against rms seat rates of 9-77 mm/s on the paper's
    #: roads (A-D, measured by ``python -m nss_gym.calibrate``). On road A 21% of the samples lie below v_f:
    #: those are the stuck phases of a seat held by its friction, where the regularised law creeps instead
    #: of sticking. What that costs was measured: at v_f = 0.25 mm/s the % changes move by 1.0-1.1 points on
    #: road A, 0.7 on B and < 0.1 on C, D and the bump (towards smaller gains), so the regularised law is
    #: within ~1 point of Coulomb's. A narrower v_f would need a shorter step: below v_f the laws are a damper
    #: of slope F / v_f, whose rate must stay within RK4's stability bound at the lightest passenger
    #: (:func:`nss_gym.sim.friction_step_ratio`; PlantParams refuses a v_f that breaks it).
    friction_velocity_m_s: float = 1.0e-3

    def __post_init__(self) -> None:
        _check_finite_positive(self)
        _require(self.ambient_pressure_pa > 0, f"ambient_pressure_pa must be > 0, got {self.ambient_pressure_pa}")
        _require(self.gravity_m_s2 > 0, f"gravity_m_s2 must be > 0, got {self.gravity_m_s2}")
        _require(self.damping_frequency_hz > 0, f"damping_frequency_hz must be > 0, got {self.damping_frequency_hz}")
        _require(self.guide_friction_n >= 0, f"guide_friction_n must be >= 0, got {self.guide_friction_n}")
        _require(self.friction_velocity_m_s > 0, f"friction_velocity_m_s must be > 0, got {self.friction_velocity_m_s}")
        lo, hi = self.mass_range_kg
        _require(0 < lo < hi and math.isfinite(hi), f"mass_range_kg must be 0 < min < max, got {self.mass_range_kg}")
        _require(
            self.max_pla_pressure_pa > self.ambient_pressure_pa,
            f"max_pla_pressure_pa must exceed ambient_pressure_pa, got {self.max_pla_pressure_pa}",
        )
        # The piston must stay inside its stroke over the whole seat travel (Eq 5).
        lim = self.end_stop.travel_limit_m
        l0 = self.geometry.joint_distance_m
        d_max = math.hypot(l0, lim) - l0
        _require(
            self.pla.initial_displacement_m + d_max <= self.pla.stroke_m,
            f"end_stop.travel_limit_m = {lim:g} m takes the PLA out of its stroke: d_0 + d(travel limit) = "
            f"{(self.pla.initial_displacement_m + d_max) * 1e3:.1f} mm > stroke {self.pla.stroke_m * 1e3:.1f} mm",
        )


def with_seat(iso: IsolatorParams, damping_n_per_m: float, guide_friction_n: float, friction_area_m2: float):
    """``iso`` with the three seat parameters the calibration fits (and an ensemble member sets): the air
    spring's eps_s [N/m], the guide's friction [N] and the PLA seals' eps_2 [m^2]."""
    from dataclasses import replace

    return replace(
        iso,
        air_spring=replace(iso.air_spring, structural_damping_n_per_m=float(damping_n_per_m)),
        pla=replace(iso.pla, friction_area_m2=float(friction_area_m2)),
        guide_friction_n=float(guide_friction_n),
    )


def seat_values(iso: IsolatorParams) -> tuple[float, float, float]:
    """The three parameters of :func:`with_seat` as they stand in ``iso``."""
    return (iso.air_spring.structural_damping_n_per_m, iso.guide_friction_n, iso.pla.friction_area_m2)


# --- the car (Table 1) and the seat's place in it -----------------------------------
@dataclass(frozen=True)
class CarParams:
    """The 7-DOF full car of Eqs 6-8, Table 1 of the paper."""

    #: Sprung mass m [kg] (Table 1, "M").
    body_mass_kg: float = 1472.0
    #: Unsprung mass m_t at each corner [kg] (Table 1).
    wheel_mass_kg: float = 40.0
    #: Roll inertia I_phi [kg m^2] (Table 1).
    roll_inertia_kg_m2: float = 453.0
    #: Pitch inertia I_theta [kg m^2] (Table 1).
    pitch_inertia_kg_m2: float = 2568.0
    #: Suspension stiffness K per corner [N/m] (Table 1).
    suspension_stiffness_n_per_m: float = 35_000.0
    #: Suspension damping C per corner [N s/m] (Table 1).
    suspension_damping_n_s_per_m: float = 2000.0
    #: Tyre stiffness K_t [N/m] (Table 1: 200 kN/m).
    tyre_stiffness_n_per_m: float = 200_000.0
    #: Tyre damping C_t [N s/m] (Table 1).
    tyre_damping_n_s_per_m: float = 180.0
    #: Front sway-bar torsional stiffness K_Rf [N m/rad] (Table 1).
    front_sway_bar_n_m_per_rad: float = 10_000.0
    #: Rear sway-bar torsional stiffness K_Rr [N m/rad] (Table 1).
    rear_sway_bar_n_m_per_rad: float = 12_000.0
    #: Track width T [m] (Table 1).
    track_m: float = 1.5
    #: Centre of mass to front axle W_f [m] (Table 1).
    front_axle_m: float = 1.087
    #: Centre of mass to rear axle W_r [m] (Table 1; W = W_f + W_r = 2.559 m).
    rear_axle_m: float = 1.472

    @property
    def wheelbase_m(self) -> float:
        return self.front_axle_m + self.rear_axle_m

    def __post_init__(self) -> None:
        _check_finite_positive(self)
        for f in fields(self):
            _require(getattr(self, f.name) > 0, f"{f.name} must be > 0, got {getattr(self, f.name)}")


@dataclass(frozen=True)
class SeatMount:
    """Position r_b of the seat base on the cabin floor relative to the car's centre of mass (Eq 9).

    Axes: x forward, y to the left, z up. With Eqs 8-9 as printed, positive pitch
    theta lowers the front (z_front = z - W_f theta) and positive roll phi raises
    the left side (z_left = z + (T/2) phi), so z_b = z - r_bx theta + r_by phi.
    The paper gives no position. r_bx is calibrated (``python -m nss_gym.calibrate``,
    step 1) within a driver's range, 1.0-1.5 m behind the front axle, to Table 3's
    conventional-seat peaks: -0.05 m (1.14 m behind the front axle; the peaks then
    fit within 6%, against 23% at r_bx = +0.2 m). r_by is chosen: a left-hand-drive
    driver 0.37 m left of the centreline; r_bz does not enter the vertical model.
    """

    #: r_bx [m], forward of the centre of mass (negative: behind it).
    x_m: float = -0.0562
    #: r_by [m], to the left of the centre of mass.
    y_m: float = 0.37
    #: r_bz [m], above the centre of mass (not used by Eqs 7-9).
    z_m: float = 0.0

    def __post_init__(self) -> None:
        _check_finite_positive(self)


@dataclass(frozen=True)
class ConventionalSeatParams:
    """The optimised passive seat the paper compares against (§4): linear K, C."""

    #: K [N/m] (§4: "in the vicinity of K = 5 kN/m").
    stiffness_n_per_m: float = 5000.0
    #: C [N s/m] (§4: "C = 1 kNs/m").
    damping_n_s_per_m: float = 1000.0

    def __post_init__(self) -> None:
        _check_finite_positive(self)
        for f in fields(self):
            _require(getattr(self, f.name) > 0, f"{f.name} must be > 0, got {getattr(self, f.name)}")
