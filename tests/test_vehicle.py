"""Eq 7 transcribed term by term must equal the assembled matrices."""

import numpy as np
import pytest

from nss_gym.params import CarParams, SeatMount
from nss_gym.vehicle import build_car


def eq7_literal(q, qd, z0, z0d, f_seat, c: CarParams, mount: SeatMount):
    """Eqs 6-9 exactly as printed; returns the accelerations [z, phi, theta, z_t fl, fr, rl, rr]."""
    z, phi, th, tfl, tfr, trl, trr = q
    zd, phid, thd, tfld, tfrd, trld, trrd = qd
    K, C, Kt, Ct = (
        c.suspension_stiffness_n_per_m,
        c.suspension_damping_n_s_per_m,
        c.tyre_stiffness_n_per_m,
        c.tyre_damping_n_s_per_m,
    )
    T, Wf, Wr, KRf, KRr = (
        c.track_m,
        c.front_axle_m,
        c.rear_axle_m,
        c.front_sway_bar_n_m_per_rad,
        c.rear_sway_bar_n_m_per_rad,
    )
    zfl, zfr = z - Wf * th + T / 2 * phi - tfl, z - Wf * th - T / 2 * phi - tfr  # Eq 8
    zrl, zrr = z + Wr * th + T / 2 * phi - trl, z + Wr * th - T / 2 * phi - trr
    zfld, zfrd = zd - Wf * thd + T / 2 * phid - tfld, zd - Wf * thd - T / 2 * phid - tfrd
    zrld, zrrd = zd + Wr * thd + T / 2 * phid - trld, zd + Wr * thd - T / 2 * phid - trrd
    phif, phir = (tfl - tfr) / T, (trl - trr) / T  # Eq 6
    s = f_seat  # = -F^_s + F_NSS
    acc = [
        (-K * zfl - C * zfld - K * zfr - C * zfrd - K * zrl - C * zrld - K * zrr - C * zrrd - s) / c.body_mass_kg,
        (
            (K * zfr + C * zfrd + K * zrr + C * zrrd - K * zfl - C * zfld - K * zrl - C * zrld) * T / 2
            - KRf * (phi - phif)
            - KRr * (phi - phir)
            - s * mount.y_m
        )
        / c.roll_inertia_kg_m2,
        (
            (K * zfl + C * zfld + K * zfr + C * zfrd) * Wf
            - (K * zrl + C * zrld + K * zrr + C * zrrd) * Wr
            + s * mount.x_m
        )
        / c.pitch_inertia_kg_m2,
        (K * zfl + C * zfld - Kt * (tfl - z0[0]) - Ct * (tfld - z0d[0]) + KRf * (phi - phif) / T) / c.wheel_mass_kg,
        (K * zfr + C * zfrd - Kt * (tfr - z0[1]) - Ct * (tfrd - z0d[1]) - KRf * (phi - phif) / T) / c.wheel_mass_kg,
        (K * zrl + C * zrld - Kt * (trl - z0[2]) - Ct * (trld - z0d[2]) + KRr * (phi - phir) / T) / c.wheel_mass_kg,
        (K * zrr + C * zrrd - Kt * (trr - z0[3]) - Ct * (trrd - z0d[3]) - KRr * (phi - phir) / T) / c.wheel_mass_kg,
    ]
    return np.array(acc)


@pytest.mark.parametrize("seed", range(5))
def test_eq7_literal_equals_state_space(seed):
    rng = np.random.default_rng(seed)
    car, mount = CarParams(), SeatMount(x_m=rng.uniform(-1, 1), y_m=rng.uniform(-0.7, 0.7))
    m = build_car(car, mount)
    q, qd = rng.normal(0, 0.02, 7), rng.normal(0, 0.2, 7)
    z0, z0d, f = rng.normal(0, 0.02, 4), rng.normal(0, 0.5, 4), rng.normal(0, 300.0)
    x = np.concatenate([q, qd])
    xdot = m.a @ x + m.b_disp @ z0 + m.b_vel @ z0d + m.b_seat * f
    np.testing.assert_allclose(xdot[:7], qd)
    np.testing.assert_allclose(xdot[7:], eq7_literal(q, qd, z0, z0d, f, car, mount), rtol=1e-10, atol=1e-10)


def test_matrices_are_symmetric_and_the_car_is_stable():
    m = build_car(CarParams(), SeatMount())
    for mat in (m.mass, m.stiffness, m.damping):
        np.testing.assert_allclose(mat, mat.T, rtol=0, atol=1e-12 * np.abs(mat).max())
    assert np.all(np.linalg.eigvalsh(m.stiffness) > 0)
    eig = np.linalg.eigvals(m.a)
    assert np.all(eig.real < 0)
    f_n = np.sort(np.abs(eig.imag[eig.imag > 0])) / (2 * np.pi)
    # body modes near 1-1.6 Hz and wheel hop near 11-12 Hz for Table 1's car
    assert 0.8 < f_n[0] < 1.8 and 9.0 < f_n[-1] < 14.0
