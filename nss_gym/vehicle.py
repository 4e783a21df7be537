"""The 7-DOF car of Eqs 6-9 (Table 1), with the seat force acting back on the body.

Generalised coordinates ``q = [z, phi, theta, z_t_fl, z_t_fr, z_t_rl, z_t_rr]``
(m, rad, rad, m ...), measured from static equilibrium; z up, phi positive
raising the left side, theta positive lowering the front (the signs of Eqs 8-9
as printed). Eq 7 is linear in q with the road and the seat force as inputs,
so it is assembled once as matrices from the potential and dissipation of its
springs and dampers (virtual work), which reproduces Eq 7 term by term
(``tests/test_vehicle.py`` transcribes Eq 7 literally and compares)::

    M q'' + C q' + K q = K_t P^T z_0 + C_t P^T z_0' - J_b^T f_seat

with P the wheel selector, ``J_b = dz_b/dq`` (Eq 9) and ``f_seat`` the force of
the seat suspension on the seat (upwards; its reaction pushes the body down).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .params import CarParams, SeatMount

N_DOF = 7
WHEELS = ("fl", "fr", "rl", "rr")


def corner_matrix(car: CarParams) -> np.ndarray:
    """Eq 8: suspension travel at each corner, ``z_c = S q`` (4 x 7), order fl, fr, rl, rr."""
    wf, wr, h = car.front_axle_m, car.rear_axle_m, car.track_m / 2.0
    s = np.zeros((4, N_DOF))
    s[:, 0] = 1.0
    s[:, 1] = [h, -h, h, -h]
    s[:, 2] = [-wf, -wf, wr, wr]
    s[np.arange(4), 3 + np.arange(4)] = -1.0
    return s


def axle_roll_rows(car: CarParams) -> np.ndarray:
    """Eq 6: rows r with ``phi - phi_axle = r q`` for the front and rear sway bars (2 x 7)."""
    r = np.zeros((2, N_DOF))
    r[:, 1] = 1.0
    r[0, 3], r[0, 4] = -1.0 / car.track_m, 1.0 / car.track_m  # phi_f = (z_t_fl - z_t_fr) / T
    r[1, 5], r[1, 6] = -1.0 / car.track_m, 1.0 / car.track_m
    return r


def seat_base_row(mount: SeatMount) -> np.ndarray:
    """Eq 9: ``z_b = J_b q = z - r_bx theta + r_by phi`` (length 7)."""
    j = np.zeros(N_DOF)
    j[0], j[1], j[2] = 1.0, mount.y_m, -mount.x_m
    return j


@dataclass(frozen=True)
class CarModel:
    """Assembled matrices of Eq 7 and the first-order form ``x = [q, q']``."""

    mass: np.ndarray  #: M (7 x 7)
    damping: np.ndarray  #: C (7 x 7)
    stiffness: np.ndarray  #: K (7 x 7)
    road_disp: np.ndarray  #: K_t P^T (7 x 4): generalised force per metre of road at each wheel
    road_vel: np.ndarray  #: C_t P^T (7 x 4)
    seat_row: np.ndarray  #: J_b (7,)
    a: np.ndarray  #: state matrix (14 x 14)
    b_disp: np.ndarray  #: (14 x 4)
    b_vel: np.ndarray  #: (14 x 4)
    b_seat: np.ndarray  #: (14,) per newton of f_seat


def build_car(car: CarParams, mount: SeatMount) -> CarModel:
    """Assemble M, C, K and the inputs of Eq 7 for ``car`` with the seat at ``mount``."""
    s = corner_matrix(car)
    r = axle_roll_rows(car)
    p = np.zeros((4, N_DOF))
    p[np.arange(4), 3 + np.arange(4)] = 1.0
    kr = np.diag([car.front_sway_bar_n_m_per_rad, car.rear_sway_bar_n_m_per_rad])
    mass = np.diag(
        [car.body_mass_kg, car.roll_inertia_kg_m2, car.pitch_inertia_kg_m2] + [car.wheel_mass_kg] * 4
    ).astype(float)
    stiffness = car.suspension_stiffness_n_per_m * s.T @ s + car.tyre_stiffness_n_per_m * p.T @ p + r.T @ kr @ r
    damping = car.suspension_damping_n_s_per_m * s.T @ s + car.tyre_damping_n_s_per_m * p.T @ p
    road_disp = car.tyre_stiffness_n_per_m * p.T
    road_vel = car.tyre_damping_n_s_per_m * p.T
    jb = seat_base_row(mount)
    minv = np.linalg.inv(mass)
    a = np.zeros((2 * N_DOF, 2 * N_DOF))
    a[:N_DOF, N_DOF:] = np.eye(N_DOF)
    a[N_DOF:, :N_DOF] = -minv @ stiffness
    a[N_DOF:, N_DOF:] = -minv @ damping
    b_disp = np.vstack([np.zeros((N_DOF, 4)), minv @ road_disp])
    b_vel = np.vstack([np.zeros((N_DOF, 4)), minv @ road_vel])
    b_seat = np.concatenate([np.zeros(N_DOF), -minv @ jb])
    return CarModel(mass, damping, stiffness, road_disp, road_vel, jb, a, b_disp, b_vel, b_seat)
