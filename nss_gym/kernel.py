"""A compiled (numba) twin of the env core's control step: the same plant, one fused loop per plant.

The readable reference is :mod:`nss_gym.sim` (RK4 of Eq 7 with the seat force of :mod:`nss_gym.isolator`)
plus the valve and Wk filter of :mod:`nss_gym.envs.core`. This kernel transcribes that step into scalar code
so numba can compile it; ``tests/test_kernel.py`` runs both side by side and holds them equal at every step
of a rollout. Pure numpy stays the fallback when numba is not installed.
"""

from __future__ import annotations

import math

import numpy as np

try:
    import numba

    HAVE_NUMBA = True
except ImportError:  # pragma: no cover - exercised only without numba
    HAVE_NUMBA = False


def pack(plant) -> tuple[np.ndarray, ...]:
    """The kernel's constants for a :class:`nss_gym.sim.Plant`: car matrices and seat scalars (SI)."""
    p = plant.params
    iso, a, pla, es, conv = p.isolator, p.isolator.air_spring, p.isolator.pla, p.isolator.end_stop, p.conventional
    two_pi_f = 2.0 * math.pi * iso.damping_frequency_hz
    car = plant.car
    seat = np.array(
        [
            a.area_m2, a.area_slope_per_m, a.area_curvature_per_m2, a.volume_m3, a.polytropic_index,
            a.structural_damping_n_per_m / two_pi_f, iso.ambient_pressure_pa, iso.gravity_m_s2,
            pla.piston_area_m2, pla.initial_displacement_m, pla.polytropic_index,
            pla.structural_damping_n_per_m / two_pi_f, pla.friction_area_m2, pla.friction_smoothing_m_s,
            iso.geometry.joint_distance_m, iso.guide_friction_n, iso.guide_friction_smoothing_m_s,
            es.travel_limit_m, es.stiffness_n_per_m, es.damping_n_s_per_m, es.damping_ramp_m,
            conv.stiffness_n_per_m, conv.damping_n_s_per_m,
        ]
    )  # fmt: skip
    return (
        np.ascontiguousarray(car.a[7:]),  # (7, 14) accelerations from [q, q']
        np.ascontiguousarray(car.b_disp[7:]),
        np.ascontiguousarray(car.b_vel[7:]),
        np.ascontiguousarray(car.b_seat[7:]),
        np.ascontiguousarray(car.seat_row),
        seat,
    )


def _seat_force(zs, zsd, p0, ps0, m, nss, c):
    """Force of the seat suspension on the seat [N] (sim.seat_force for one plant)."""
    if nss:
        a0, a1, a2, v0, ns, cs, pa, g = c[0], c[1], c[2], c[3], c[4], c[5], c[6], c[7]
        ap, d0, n, c1, e2, vs, l0, fg, vg = c[8], c[9], c[10], c[11], c[12], c[13], c[14], c[15], c[16]
        area = a0 * (1.0 + a1 * zs + a2 * zs * zs)
        vol = v0 + a0 * (zs + a1 * zs * zs / 2.0 + a2 * zs * zs * zs / 3.0)
        f_s = (ps0 * (v0 / vol) ** ns - pa) * area - cs * zsd  # Eq 2
        s = math.sqrt(l0 * l0 + zs * zs)
        d = s - l0  # Eq 5
        dd = zs * zsd / s
        f_pla = ap * (p0 * (d0 / (d0 + d)) ** n - pa) - c1 * dd - math.tanh(dd / vs) * e2 * (p0 - pa)  # Eq 4
        f_nss = 2.0 * f_pla * zs / s  # Eq 3
        f_r = m * g - f_s - f_nss  # Eq 11
        if fg != 0.0:
            f_r += fg * math.tanh(zsd / vg)
        f = -f_r
    else:
        f = -(c[21] * zs + c[22] * zsd)
    over = abs(zs) - c[17]
    if over > 0.0:
        side = 1.0 if zs > 0 else -1.0
        ramp = min(over / c[20], 1.0)
        push = c[18] * over + c[19] * ramp * side * zsd
        if push > 0.0:
            f -= side * push
    return f


def _deriv(x, z0, z0d, p0, ps0, m, nss, acc7, bd, bv, bs, jb, c, out):
    zb = 0.0
    zbd = 0.0
    for k in range(7):
        zb += jb[k] * x[k]
        zbd += jb[k] * x[8 + k]
    zs = x[7] - zb
    zsd = x[15] - zbd
    f = _seat_force(zs, zsd, p0, ps0, m, nss, c)
    for k in range(7):
        out[k] = x[8 + k]
        acc = bs[k] * f
        for j in range(7):
            acc += acc7[k, j] * x[j] + acc7[k, 7 + j] * x[8 + j]
        for w in range(4):
            acc += bd[k, w] * z0[w] + bv[k, w] * z0d[w]
        out[8 + k] = acc
    out[7] = x[15]
    out[15] = f / m


def _plant_step(i, x, roads, k0, n_sub, fs, pressure, cmd, alpha, sos, fst, mass, ps0, nss,
                acc7, bd, bv, bs, jb, c, sq, peak, contact, rec_acc, rec_aw, record, obs4):  # fmt: skip
    h = 1.0 / fs
    xi = x[i].copy()
    k1 = np.empty(16)
    k2 = np.empty(16)
    k3 = np.empty(16)
    k4 = np.empty(16)
    tmp = np.empty(16)
    za = np.empty(4)
    zm = np.empty(4)
    zb = np.empty(4)
    zd = np.empty(4)
    p = pressure[i]
    lim = c[17]
    s_sq = 0.0
    s_peak = 0.0
    s_contact = 0.0
    for j in range(n_sub):
        p += alpha * (cmd[i] - p)
        for w in range(4):
            a = roads[i, k0 + j, w]
            b = roads[i, k0 + j + 1, w]
            za[w] = a
            zm[w] = 0.5 * (a + b)
            zb[w] = b
            zd[w] = (b - a) * fs
        _deriv(xi, za, zd, p, ps0[i], mass[i], nss[i], acc7, bd, bv, bs, jb, c, k1)
        for q in range(16):
            tmp[q] = xi[q] + 0.5 * h * k1[q]
        _deriv(tmp, zm, zd, p, ps0[i], mass[i], nss[i], acc7, bd, bv, bs, jb, c, k2)
        for q in range(16):
            tmp[q] = xi[q] + 0.5 * h * k2[q]
        _deriv(tmp, zm, zd, p, ps0[i], mass[i], nss[i], acc7, bd, bv, bs, jb, c, k3)
        for q in range(16):
            tmp[q] = xi[q] + h * k3[q]
        _deriv(tmp, zb, zd, p, ps0[i], mass[i], nss[i], acc7, bd, bv, bs, jb, c, k4)
        for q in range(16):
            xi[q] = xi[q] + (h / 6.0) * (k1[q] + 2.0 * k2[q] + 2.0 * k3[q] + k4[q])
        # streaming Wk (transposed direct form II), input: the seat acceleration at the sample's start
        y = k1[15]
        acc_in = y
        for s in range(sos.shape[0]):
            out = sos[s, 0] * y + fst[s, 0, i]
            fst[s, 0, i] = sos[s, 1] * y - sos[s, 4] * out + fst[s, 1, i]
            fst[s, 1, i] = sos[s, 2] * y - sos[s, 5] * out
            y = out
        s_sq += y * y
        if abs(acc_in) > s_peak:
            s_peak = abs(acc_in)
        zbn = 0.0
        for k in range(7):
            zbn += jb[k] * xi[k]
        if abs(xi[7] - zbn) > lim:
            s_contact += 1.0
        if record:
            rec_acc[i, j] = acc_in
            rec_aw[i, j] = y
    for q in range(16):
        x[i, q] = xi[q]
    pressure[i] = p
    # what the sensors read at the new state (SeatCore.observe): derivative with the next road sample
    kn = k0 + n_sub
    for w in range(4):
        za[w] = roads[i, kn, w]
        zd[w] = (roads[i, kn, w] - roads[i, kn - 1, w]) * fs
    _deriv(xi, za, zd, p, ps0[i], mass[i], nss[i], acc7, bd, bv, bs, jb, c, k1)
    zbn = 0.0
    zbdn = 0.0
    floor = 0.0
    for k in range(7):
        zbn += jb[k] * xi[k]
        zbdn += jb[k] * xi[8 + k]
        floor += jb[k] * k1[8 + k]
    obs4[i, 0] = xi[7] - zbn
    obs4[i, 1] = xi[15] - zbdn
    obs4[i, 2] = k1[15]
    obs4[i, 3] = floor
    sq[i] = s_sq
    peak[i] = s_peak
    contact[i] = s_contact
    return y


def _control_step_serial(x, roads, k0, n_sub, fs, pressure, cmd, alpha, sos, fst, mass, ps0, nss,
                         acc7, bd, bv, bs, jb, c, sq, peak, contact, aw, rec_acc, rec_aw, record, active,
                         obs4):  # fmt: skip
    for i in range(x.shape[0]):
        if active[i]:
            aw[i] = _plant_step(i, x, roads, k0[i], n_sub, fs, pressure, cmd, alpha, sos, fst, mass, ps0, nss,
                                acc7, bd, bv, bs, jb, c, sq, peak, contact, rec_acc, rec_aw, record, obs4)  # fmt: skip


def _simulate_plant(i, x0, roads, road_index, p0, fs, ps0, mass, nss, acc7, bd, bv, bs, jb, c,
                    zs_rec, zsd_rec, acc_rec, floor_rec, stop_rec):  # fmt: skip
    """sim.simulate for one plant at a constant pressure: RK4 over the whole road, observables per sample.

    Its RK4 stages and sensor readings repeat _plant_step's on purpose: factored into shared jitted helpers
    (even with inline="always") the env step ran 5-25 % slower in A/B timings. tests/test_kernel.py holds both
    loops to the numpy reference at every step and sample, so the copies cannot drift apart unseen.
    """
    h = 1.0 / fs
    r = road_index[i]
    n_t = roads.shape[1]
    xi = x0[i].copy()
    k1 = np.empty(16)
    k2 = np.empty(16)
    k3 = np.empty(16)
    k4 = np.empty(16)
    tmp = np.empty(16)
    za = np.empty(4)
    zm = np.empty(4)
    zb = np.empty(4)
    zd = np.empty(4)
    lim = c[17]
    for k in range(n_t):
        last = k + 1 >= n_t
        for w in range(4):
            a = roads[r, k, w]
            if last:
                zd[w] = (a - roads[r, k - 1, w]) * fs
                b = a
            else:
                b = roads[r, k + 1, w]
                zd[w] = (b - a) * fs
            za[w] = a
            zm[w] = 0.5 * (a + b)
            zb[w] = b
        _deriv(xi, za, zd, p0[i], ps0[i], mass[i], nss[i], acc7, bd, bv, bs, jb, c, k1)
        zbn = 0.0
        zbdn = 0.0
        floor = 0.0
        for q in range(7):
            zbn += jb[q] * xi[q]
            zbdn += jb[q] * xi[8 + q]
            floor += jb[q] * k1[8 + q]
        zs_rec[i, k] = xi[7] - zbn
        zsd_rec[i, k] = xi[15] - zbdn
        acc_rec[i, k] = k1[15]
        floor_rec[i, k] = floor
        stop_rec[i, k] = abs(xi[7] - zbn) > lim
        if last:
            break
        for q in range(16):
            tmp[q] = xi[q] + 0.5 * h * k1[q]
        _deriv(tmp, zm, zd, p0[i], ps0[i], mass[i], nss[i], acc7, bd, bv, bs, jb, c, k2)
        for q in range(16):
            tmp[q] = xi[q] + 0.5 * h * k2[q]
        _deriv(tmp, zm, zd, p0[i], ps0[i], mass[i], nss[i], acc7, bd, bv, bs, jb, c, k3)
        for q in range(16):
            tmp[q] = xi[q] + h * k3[q]
        _deriv(tmp, zb, zd, p0[i], ps0[i], mass[i], nss[i], acc7, bd, bv, bs, jb, c, k4)
        for q in range(16):
            xi[q] = xi[q] + (h / 6.0) * (k1[q] + 2.0 * k2[q] + 2.0 * k3[q] + k4[q])
    for q in range(16):
        x0[i, q] = xi[q]


def _simulate_serial(x0, roads, road_index, p0, fs, ps0, mass, nss, acc7, bd, bv, bs, jb, c,
                     zs_rec, zsd_rec, acc_rec, floor_rec, stop_rec):  # fmt: skip
    for i in range(x0.shape[0]):
        _simulate_plant(i, x0, roads, road_index, p0, fs, ps0, mass, nss, acc7, bd, bv, bs, jb, c,
                        zs_rec, zsd_rec, acc_rec, floor_rec, stop_rec)  # fmt: skip


if HAVE_NUMBA:
    _jit = numba.njit(cache=True, fastmath=False)
    _seat_force = _jit(_seat_force)
    _deriv = _jit(_deriv)
    _plant_step = _jit(_plant_step)
    control_step_serial = _jit(_control_step_serial)

    @numba.njit(cache=True, parallel=True)
    def control_step_parallel(x, roads, k0, n_sub, fs, pressure, cmd, alpha, sos, fst, mass, ps0, nss,
                              acc7, bd, bv, bs, jb, c, sq, peak, contact, aw, rec_acc, rec_aw, record,
                              active, obs4):  # fmt: skip
        for i in numba.prange(x.shape[0]):
            if active[i]:
                aw[i] = _plant_step(i, x, roads, k0[i], n_sub, fs, pressure, cmd, alpha, sos, fst, mass, ps0, nss,
                                    acc7, bd, bv, bs, jb, c, sq, peak, contact, rec_acc, rec_aw, record,
                                    obs4)  # fmt: skip

    _simulate_plant = _jit(_simulate_plant)
    simulate_serial = _jit(_simulate_serial)

    @numba.njit(cache=True, parallel=True)
    def simulate_parallel(x0, roads, road_index, p0, fs, ps0, mass, nss, acc7, bd, bv, bs, jb, c,
                          zs_rec, zsd_rec, acc_rec, floor_rec, stop_rec):  # fmt: skip
        for i in numba.prange(x0.shape[0]):
            _simulate_plant(i, x0, roads, road_index, p0, fs, ps0, mass, nss, acc7, bd, bv, bs, jb, c,
                            zs_rec, zsd_rec, acc_rec, floor_rec, stop_rec)  # fmt: skip
else:  # pragma: no cover
    control_step_serial = control_step_parallel = simulate_serial = simulate_parallel = None

#: Batches at least this large use the multi-threaded kernel (below it, threading costs more than it gives).
PARALLEL_FROM = 64
