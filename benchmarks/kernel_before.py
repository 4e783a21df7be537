"""The env core's compiled step as it was before its structure-of-arrays rewrite (nss_gym/kernel.py at 0dcc8fb),
kept only so that ``benchmarks/bench.py`` can time the two in one run (issue: a core that steps many plants at
once). Not used by the package; it reads the same ``env_constants`` layout (the trailing thread count unread).

The original module doc follows.

A compiled (numba) twin of the plant's RK4 step and of the env core's control step.

The readable reference is :mod:`nss_gym.sim` (RK4 of Eq 7 with the seat force of :mod:`nss_gym.isolator`)
plus the valve, Wk filter, observation and reward of :mod:`nss_gym.envs.core`. ``tests/test_kernel.py`` runs
both side by side and holds them equal at every step of a rollout. Pure numpy stays the fallback when numba
is not installed.

**RK4 as linear maps.** The car (Eqs 6-9) is linear; the seat force f(z_s, z_s') is the plant's only
nonlinearity, and it reads the state only through the seat travel and its rate (Eq 9). So one RK4 step of
:func:`nss_gym.sim.step` -- the same four stages, the same arithmetic in exact arithmetic -- is

    y_i     = Y_i w + sum_{j<i} y_ij f_j,   f_i = f(y_i),    i = 1..4  (the stage's z_s, z_s'; y_1 = C x)
    x_{k+1} = M w + sum_i m_i f_i

with ``w = [x_k (16), z0_k (4), z0_k+1 (4)]`` the state and the road samples at both ends of the step (the
road is linear in between). :func:`rk4_maps` builds Y, M, y_ij and m_i once by running the stages of
``sim.step`` symbolically, on unit inputs; the compiled loop then does one 24 x 24 matrix product and four
seat-force evaluations per plant sample, instead of four 16-state derivative evaluations. The maps carry
the passenger mass only through the seat row of Eq 7 (z_p'' = f / m), so the f-coefficients are stored as
``car part + (1/m) * seat part`` and combined per plant.

**Compiled on first use.** Importing this module imports no numba: the layouts and the pure-Python bodies
below are all it defines. :func:`compiled` jits them the first time a compiled backend steps (so
``backend="numpy"`` never touches numba), caching the machine code on disk when numba can. Where it cannot
-- a read-only install with no writable cache folder -- it compiles without caching, with a one-line warning;
a corrupt cache is emptied and recompiled (:func:`call`). ``NUMBA_DISABLE_JIT=1`` leaves nothing to compile:
:func:`jit_enabled` is False and ``backend="auto"`` takes the numpy reference.
"""

from __future__ import annotations

import importlib.util
import math
import os
import pickle
import sys
import warnings
from types import SimpleNamespace

import numpy as np

#: numba is installed (found without importing it)
HAVE_NUMBA = importlib.util.find_spec("numba") is not None
#: ``numba.prange`` once :func:`compiled` has run (numba reads this global when it compiles the loops below)
prange = range

N_W = 24  #: inputs of the maps: x (16), z0 at the step's start (4) and end (4)
#: Rows of the map: x_{k+1} (0-15), stage travel and rate y_2, y_3, y_4 (16-21), floor acceleration (22), unused.
ROW_Y, ROW_FLOOR = 16, 22
#: Layout of ``env_step``'s per-plant output row (float64; flags as 0/1). A plant left out of the step has
#: zeros but for its travel, pressure (also as the command) and a_w as they stand.
OUT_FIELDS = (
    "reward", "terminated", "truncated", "aw_rms_step_m_s2", "seat_acc_peak_m_s2", "comfort_cost", "aw_sq_sum",
    "end_stop_cost", "end_stop", "zs_m", "pla_pressure_bar", "pla_command_bar", "guard_active", "aw_m_s2",
)  # fmt: skip
OUT_PEAK, OUT_SQ, OUT_ZS, OUT_PRESSURE, OUT_COMMAND, OUT_AW = (
    OUT_FIELDS.index(k)
    for k in ("seat_acc_peak_m_s2", "aw_sq_sum", "zs_m", "pla_pressure_bar", "pla_command_bar", "aw_m_s2")
)
#: ``env_step``'s configuration vector (float64), in this order; see :meth:`nss_gym.envs.core.SeatCore`.
CFG_FIELDS = (
    "residual", "pa", "pmax", "residual_range_pa", "guard", "guard_travel_mm", "guard_horizon_s",
    "guard_stiffen_pa", "guard_shock_m_s2", "end_stop_penalty", "travel_penalty", "soft_limit_m", "limit_m",
    "peak_penalty", "twin", "max_steps", "failure_reward",
)  # fmt: skip
(C_RESIDUAL, C_PA, C_PMAX, C_RANGE, C_GUARD, C_GUARD_TRAVEL, C_GUARD_HORIZON, C_GUARD_STIFFEN, C_GUARD_SHOCK,
 C_STOP_PENALTY, C_TRAVEL_PENALTY, C_SOFT, C_LIMIT, C_PEAK_PENALTY, C_TWIN, C_MAX_STEPS,
 C_FAILURE) = range(len(CFG_FIELDS))  # fmt: skip


def rk4_maps(car, dt_s: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """One RK4 step of Eq 7 (:func:`nss_gym.sim.step`, one substep of ``dt_s``) as linear maps (see the module doc).

    Returns ``(GT, Gf, Gs)``: GT (24 x 24) the map of w, transposed (column r of the rows above is GT[:, r]);
    Gf and Gs (4 x 24) the coefficients of the stage forces f_1..f_4: the car's part (the seat's reaction on
    the car, Eq 7) and the part per 1/m (the seat row), so a plant of mass m uses ``Gf + Gs / m``.
    """
    n_dof = car.seat_row.shape[0]
    n = 2 * (n_dof + 1)  # [q, z_p, q', z_p']
    a = np.zeros((n, n))
    a[: n // 2, n // 2 :] = np.eye(n // 2)
    a[n // 2 : n - 1, :n_dof] = car.a[n_dof:, :n_dof]
    a[n // 2 : n - 1, n // 2 : n - 1] = car.a[n_dof:, n_dof:]
    b_disp = np.zeros((n, 4))
    b_vel = np.zeros((n, 4))
    b_disp[n // 2 : n - 1] = car.b_disp[n_dof:]
    b_vel[n // 2 : n - 1] = car.b_vel[n_dof:]
    travel = np.zeros((2, n))  # Eq 9: z_s = z_p - J_b q and its rate
    travel[0, :n_dof], travel[0, n_dof] = -car.seat_row, 1.0
    travel[1, n // 2 : n - 1], travel[1, n - 1] = -car.seat_row, 1.0
    h, fs = dt_s, 1.0 / dt_s
    n_in = N_W + 4

    def unit(lo: int, k: int) -> np.ndarray:
        u = np.zeros((k, n_in))
        u[:, lo : lo + k] = np.eye(k)
        return u

    x0, za, zb = unit(0, n), unit(n, 4), unit(n + 4, 4)
    f = [unit(N_W + i, 1) for i in range(4)]
    zd = (zb - za) * fs  # the road's rate over the step (sim.step)
    zm = za + (zb - za) * 0.5

    def maps(e: np.ndarray) -> np.ndarray:
        def deriv(x, z0, fi):  # sim.derivatives with the seat force as an input
            return a @ x + b_disp @ z0 + b_vel @ zd + e[:, None] @ fi

        k1 = deriv(x0, za, f[0])
        x2 = x0 + 0.5 * h * k1
        k2 = deriv(x2, zm, f[1])
        x3 = x0 + 0.5 * h * k2
        k3 = deriv(x3, zm, f[2])
        x4 = x0 + h * k3
        k4 = deriv(x4, zb, f[3])
        rows = np.zeros((N_W, n_in))
        rows[:n] = x0 + (h / 6.0) * (k1 + 2.0 * k2 + 2.0 * k3 + k4)
        rows[ROW_Y : ROW_Y + 6] = np.concatenate([travel @ x2, travel @ x3, travel @ x4])
        rows[ROW_FLOOR] = car.seat_row @ k1[n // 2 : n - 1]  # the cabin floor under the seat, at the step's start
        return rows

    e_car = np.zeros(n)
    e_car[n // 2 : n - 1] = car.b_seat[n_dof:]
    e_seat = np.zeros(n)
    e_seat[n - 1] = 1.0
    car_part, seat_part = maps(e_car), maps(e_seat)
    return (
        np.ascontiguousarray(car_part[:, :N_W].T),
        np.ascontiguousarray(car_part[:, N_W:].T),
        np.ascontiguousarray(seat_part[:, N_W:].T),
    )


def pack(plant) -> tuple[np.ndarray, ...]:
    """The kernel's constants for a :class:`nss_gym.sim.Plant`: the RK4 maps, J_b and the seat scalars (SI)."""
    p = plant.params
    if p.substeps != 1:
        raise ValueError(f"the kernel integrates one RK4 step per plant sample: substeps must be 1, got {p.substeps}")
    iso, a, pla, es, conv = p.isolator, p.isolator.air_spring, p.isolator.pla, p.isolator.end_stop, p.conventional
    two_pi_f = 2.0 * math.pi * iso.damping_frequency_hz
    seat = np.array(
        [
            a.area_m2, a.area_slope_per_m, a.area_curvature_per_m2, a.volume_m3, a.polytropic_index,
            a.structural_damping_n_per_m / two_pi_f, iso.ambient_pressure_pa, iso.gravity_m_s2,
            pla.piston_area_m2, pla.initial_displacement_m, pla.polytropic_index,
            pla.structural_damping_n_per_m / two_pi_f, pla.friction_area_m2, 1.0 / two_pi_f,
            iso.geometry.joint_distance_m, iso.guide_friction_n, iso.friction_velocity_m_s,
            es.travel_limit_m, es.stiffness_n_per_m, es.damping_n_s_per_m, es.damping_ramp_m,
            conv.stiffness_n_per_m, conv.damping_n_s_per_m,
            # reciprocals, so the seat force multiplies where the reference divides (a division's latency is
            # ~3 multiplications', and the four stage forces are a chain): -4 % per env step, measured
            1.0 / 3.0, 1.0 / a.volume_m3, 1.0 / pla.initial_displacement_m, 1.0 / iso.friction_velocity_m_s,
        ]
    )  # fmt: skip
    gt, gf, gs = rk4_maps(plant.car, p.dt_s)
    return gt, gf, gs, np.ascontiguousarray(plant.car.seat_row, dtype=float), seat


N_SEAT = 27  #: seat scalars in :func:`pack`'s last array
#: Per-plant values of ``env_step`` (rows of its ``plant`` array); rows 7-9 are the plant's seat parameters
#: (:func:`nss_gym.params.with_seat`: an ensemble member's), which override the seat scalars' (c[5], c[15], c[12]);
#: then the valve's first-order lag per plant sample, 1 - exp(-dt / tau) (the episode's valve); the last two are the
#: episode's peak |z_p''| so far and its excess over the passive twin's, max(peak - twin's peak, 0) [m/s^2]; then
#: the road sample (of the episode) that row 0 of the plant's road window holds (a whole number, as a float).
PLANT_ROWS = ("mass_kg", "ps0_pa", "p_opt_pa", "a_ref_m_s2", "pla_pressure_pa", "aw_m_s2", "nss",
              "seat_damping_n_per_m", "guide_friction_n", "pla_friction_area_m2", "valve_alpha", "episode_peak_m_s2",
              "peak_excess_m_s2", "road_base")  # fmt: skip
(P_MASS, P_PS0, P_OPT, P_AREF, P_PRESSURE, P_AW, P_NSS, P_EPS_S, P_GUIDE, P_EPS_2, P_ALPHA, P_PEAK,
 P_EXCESS, P_BASE) = range(len(PLANT_ROWS))  # fmt: skip
SEAT_ROWS = slice(P_EPS_S, P_EPS_2 + 1)  #: the plant rows of the seat parameters (as sim.Batch.seat)


def env_constants(packed, cfg_vector, sos, obs_lo, obs_hi) -> np.ndarray:
    """Everything ``env_step`` reads and never writes, in one flat float64 array (one argument, not nine):
    [GT (24 x 24), Gf, Gs (4 x 24 each), J_b (7), seat scalars, CFG_FIELDS, Wk sections (n x 6), obs low, high]."""
    gt, gf, gs, jb, seat = packed
    if jb.shape != (7,) or seat.shape != (N_SEAT,) or cfg_vector.shape != (len(CFG_FIELDS),):
        raise ValueError("env_constants: unexpected shapes")
    parts = (gt, gf, gs, jb, seat, cfg_vector, sos, obs_lo, obs_hi)
    return np.concatenate([np.asarray(v, dtype=np.float64).ravel() for v in parts])


def _unpack_constants(k, n_sections, d):
    """Views of :func:`env_constants`' parts (the obs bounds as float32, the observation's own type)."""
    o = 0
    gt = k[o : o + N_W * N_W].reshape((N_W, N_W))
    o += N_W * N_W
    gf = k[o : o + 4 * N_W].reshape((4, N_W))
    o += 4 * N_W
    gs = k[o : o + 4 * N_W].reshape((4, N_W))
    o += 4 * N_W
    jb = k[o : o + 7]
    o += 7
    c = k[o : o + N_SEAT]
    o += N_SEAT
    cfg = k[o : o + len(CFG_FIELDS)]
    o += len(CFG_FIELDS)
    sos = k[o : o + 6 * n_sections].reshape((n_sections, 6))
    o += 6 * n_sections
    lo = k[o : o + d].astype(np.float32)
    hi = k[o + d : o + 2 * d].astype(np.float32)
    return gt, gf, gs, jb, c, cfg, sos, lo, hi


def _seat_force(zs, zsd, p0, ps0, m, nss, c):
    """Force on the seat [N] (sim.seat_force for one plant): the suspension, the guide's friction, the end stops.

    The same expressions as :mod:`nss_gym.pneumatics`, rearranged for speed where exact arithmetic agrees:
    (V0/V)^n as exp(-n log1p((V - V0)/V0)), divisions by constants as products with their reciprocals (c[23:]),
    and the one regularised sign tanh(z_s' / v_f) shared by the guide's and the PLA seals' Coulomb terms.
    """
    sgn_v = math.tanh(zsd * c[26])  # c[26] = 1 / v_f
    if nss:
        a0, a1, a2, ns, cs, pa, g = c[0], c[1], c[2], c[4], c[5], c[6], c[7]
        ap, n, c1, e2, l0 = c[8], c[10], c[11], c[12], c[14]
        third, inv_v0, inv_d0 = c[23], c[24], c[25]  # 1/3, 1/V0, 1/d0
        area = a0 * (1.0 + a1 * zs + a2 * zs * zs)
        dv = a0 * (zs + a1 * zs * zs * 0.5 + a2 * zs * zs * zs * third)  # V - V0
        f_s = (ps0 * math.exp(-ns * math.log1p(dv * inv_v0)) - pa) * area - cs * zsd  # Eq 2: (V0 / V)^n
        s = math.sqrt(l0 * l0 + zs * zs)
        inv_s = 1.0 / s
        d = s - l0  # Eq 5
        dd = zs * zsd * inv_s
        f_pla = ap * (p0 * math.exp(-n * math.log1p(d * inv_d0)) - pa) - c1 * dd  # Eq 4: P0 (d0 / (d0 + d))^n
        if zs != 0.0:  # Eq 4's Coulomb term, sgn(d_dot) = sgn(z_s) sgn(z_s_dot) (pneumatics.rod_velocity_sign)
            f_pla -= (sgn_v if zs > 0.0 else -sgn_v) * e2 * (p0 - pa)
        f_nss = 2.0 * f_pla * zs * inv_s  # Eq 3
        f = f_s + f_nss - m * g  # -F_r, Eq 11
    else:
        f = -(c[21] * zs + c[22] * zsd)
    f -= c[15] * sgn_v  # the guide's friction (both seats)
    over = abs(zs) - c[17]
    if over > 0.0:
        side = 1.0 if zs > 0 else -1.0
        ramp = min(over / c[20], 1.0)
        push = c[18] * over + c[19] * ramp * side * zsd
        if push > 0.0:
            f -= side * push
    return f


def _travel(x, jb):
    """Eq 9: the seat travel z_s = z_p - J_b q and its rate, from a state laid out as sim's (x[:16])."""
    zs = x[7]
    zsd = x[15]
    for q in range(7):
        zs -= jb[q] * x[q]
        zsd -= jb[q] * x[8 + q]
    return zs, zsd


def _force_coefficients(gf, gs, m):
    """The stage-force coefficients of a plant of mass ``m`` [kg]: Gf + Gs / m (4 x 24)."""
    inv_m = 1.0 / m
    out = np.empty((4, N_W))
    for q in range(4):
        for r in range(N_W):
            out[q, r] = gf[q, r] + inv_m * gs[q, r]
    return out


def _rk4_sample(w, o, gt, fc, p, ps0, m, nss, jb, c):
    """One RK4 step of one plant by the maps: ``w`` = [x, z0_k, z0_k+1] in, x_{k+1} written to w[:16].

    Returns f_1, the seat force at the step's start; o[ROW_FLOOR] + fc[0, ROW_FLOOR] f_1 is then the floor
    acceleration there.
    """
    for r in range(N_W):
        o[r] = 0.0
    for q in range(N_W):
        wq = w[q]
        for r in range(N_W):
            o[r] += gt[q, r] * wq
    zs, zsd = _travel(w, jb)
    f1 = _seat_force(zs, zsd, p, ps0, m, nss, c)
    f2 = _seat_force(o[16] + fc[0, 16] * f1, o[17] + fc[0, 17] * f1, p, ps0, m, nss, c)
    f3 = _seat_force(
        o[18] + fc[0, 18] * f1 + fc[1, 18] * f2, o[19] + fc[0, 19] * f1 + fc[1, 19] * f2, p, ps0, m, nss, c
    )
    f4 = _seat_force(
        o[20] + fc[0, 20] * f1 + fc[1, 20] * f2 + fc[2, 20] * f3,
        o[21] + fc[0, 21] * f1 + fc[1, 21] * f2 + fc[2, 21] * f3,
        p, ps0, m, nss, c,
    )  # fmt: skip
    for r in range(16):
        w[r] = o[r] + fc[0, r] * f1 + fc[1, r] * f2 + fc[2, r] * f3 + fc[3, r] * f4
    return f1


def _readings(w, o, gt, fc, z_now, z_prev, p, ps0, m, nss, jb, c, out4):
    """What the sensors read at state w[:16] on road sample ``z_now`` (rate from ``z_prev``): z_s, z_s', z_p'',
    floor acceleration (SeatCore's observation; sim.outputs). Overwrites w[16:] and o."""
    for q in range(4):
        w[16 + q] = z_now[q]
        w[20 + q] = 2.0 * z_now[q] - z_prev[q]  # so the map's road rate is (z_now - z_prev) * fs
    acc_floor = 0.0
    for q in range(N_W):
        acc_floor += gt[q, ROW_FLOOR] * w[q]
    zs, zsd = _travel(w, jb)
    f = _seat_force(zs, zsd, p, ps0, m, nss, c)
    out4[0] = zs
    out4[1] = zsd
    out4[2] = f / m
    out4[3] = acc_floor + fc[0, ROW_FLOOR] * f


def _env_plant(i, x, roads, k0, n_sub, pressure, cmd, sos, fst, m, ps0, nss, gt, gf, gs, jb, c, alpha, rec, record,
               out4):  # fmt: skip
    """Plant i over one control step (the valve, RK4 and Wk per sample). Returns (sum a_w^2, peak |z_p''|,
    samples on an end stop, a_w); the sensors' readings at the new state go to out4."""
    fc = _force_coefficients(gf, gs, m)
    w = np.empty(N_W)
    o = np.empty(N_W)
    for q in range(16):
        w[q] = x[i, q]
    p = pressure[i]
    lim = c[17]
    s_sq = 0.0
    s_peak = 0.0
    s_contact = 0.0
    y = 0.0
    for j in range(n_sub):
        p += alpha * (cmd - p)
        for q in range(4):
            w[16 + q] = roads[i, k0 + j, q]
            w[20 + q] = roads[i, k0 + j + 1, q]
        acc_in = _rk4_sample(w, o, gt, fc, p, ps0, m, nss, jb, c) / m  # z_p'' at the sample's start
        # streaming Wk (transposed direct form II, comfort.StreamingFilter)
        y = acc_in
        for s in range(sos.shape[0]):
            out = sos[s, 0] * y + fst[s, 0, i]
            fst[s, 0, i] = sos[s, 1] * y - sos[s, 4] * out + fst[s, 1, i]
            fst[s, 1, i] = sos[s, 2] * y - sos[s, 5] * out
            y = out
        s_sq += y * y
        if abs(acc_in) > s_peak:
            s_peak = abs(acc_in)
        if abs(_travel(w, jb)[0]) > lim:
            s_contact += 1.0
        if record:
            rec[0, i, j] = acc_in
            rec[1, i, j] = y
    for q in range(16):
        x[i, q] = w[q]
    pressure[i] = p
    kn = k0 + n_sub
    _readings(w, o, gt, fc, roads[i, kn], roads[i, kn - 1], p, ps0, m, nss, jb, c, out4)
    return s_sq, s_peak, s_contact, y


def _command(i, action, plant, sensors, cfg):
    """Plant i's PLA pressure command [Pa] from its action (SeatCore's action mapping and guard), and 1.0 if the
    guard took it, else 0.0."""
    pa, pmax, p_opt = cfg[C_PA], cfg[C_PMAX], plant[P_OPT, i]
    a = min(max(action[i], -1.0), 1.0)
    guard_active = 0.0
    if cfg[C_RESIDUAL] != 0.0:  # residual: the passive optimum + a * residual range
        p = p_opt + a * cfg[C_RANGE]
        if cfg[C_GUARD] != 0.0:  # the guard, on the sensors' last readings (float32, as SeatCore.guarded)
            zs_mm, zs_dot, floor = sensors[i, 0], sensors[i, 1], sensors[i, 3]
            ahead = zs_mm + np.float32(1e3) * zs_dot * np.float32(cfg[C_GUARD_HORIZON])
            outward = abs(ahead) > np.float32(cfg[C_GUARD_TRAVEL]) and zs_mm * zs_dot > 0
            if outward:
                p = min(p, p_opt - cfg[C_GUARD_STIFFEN])
            shock = abs(floor) > np.float32(cfg[C_GUARD_SHOCK])
            if shock:
                p = p_opt
            guard_active = 1.0 if (outward or shock) else 0.0
        p = min(max(p, pa), pmax)
    else:
        p = pa + 0.5 * (a + 1.0) * (pmax - pa)
    return p, guard_active


def _observe(i, x, out4, y, pressure_pa, ps0, noise, obs, sensors, lo, hi):
    """Plant i's observation (sim.OBS_FIELDS units) with its sensor noise, float32, into obs[i] and sensors[i];
    True if the plant failed (a state not finite or a reading out of bounds: SeatCore.step), the observation
    then made finite and in bounds."""
    d = obs.shape[1]
    vals = np.empty(d)
    vals[0] = out4[0] * 1e3
    vals[1] = out4[1]
    vals[2] = out4[2]
    vals[3] = out4[3]
    vals[4] = pressure_pa / 1e5
    vals[5] = ps0 / 1e5
    if d > 6:
        vals[6] = y
    failed = False
    for q in range(16):
        if not math.isfinite(x[i, q]):
            failed = True
    for q in range(d):
        v = np.float32(vals[q] + noise[i, q])
        if not (v >= lo[q] and v <= hi[q]):
            failed = True
        obs[i, q] = v
    if failed:  # report it with a finite, in-bounds observation
        for q in range(d):
            v = obs[i, q]
            if math.isnan(v):
                v = np.float32(0.0)
            obs[i, q] = min(max(v, lo[q]), hi[q])
    for q in range(d):
        sensors[i, q] = obs[i, q]
    return failed


def _reward(i, sq, peak, contact, zs, twin, plant, cfg, n_sub, a_ref):
    """Plant i's reward terms (comfort, penalties) of the step: sq the Wk-weighted squares' sum over its n_sub
    samples, peak its peak, contact its end-stop samples, zs the travel [m]; the episode peak and its excess over
    the twin's kept in plant (SeatCore.step's reward)."""
    comfort = (sq - twin[0, i] if cfg[C_TWIN] != 0.0 else sq) / n_sub / a_ref**2
    stop = cfg[C_STOP_PENALTY] * contact / n_sub
    if cfg[C_TRAVEL_PENALTY] > 0:
        excess = max(abs(zs) - cfg[C_SOFT], 0.0) / (cfg[C_LIMIT] - cfg[C_SOFT])
        stop = stop + cfg[C_TRAVEL_PENALTY] * excess**2
    episode_peak = max(plant[P_PEAK, i], peak)
    plant[P_PEAK, i] = episode_peak
    if cfg[C_PEAK_PENALTY] > 0:  # the change of the episode peak's excess over the twin's (twin[1]: its episode peak)
        excess = max(episode_peak - twin[1, i], 0.0)
        stop = stop + cfg[C_PEAK_PENALTY] * (excess - plant[P_EXCESS, i]) / a_ref
        plant[P_EXCESS, i] = excess
    return comfort, stop


def _env_row(i, action, active, noise, twin, trace_pos, record, obs, out, x, roads, steps, fst, plant, sensors, trace,
             rec, gt, gf, gs, jb, c, cfg, sos, lo, hi):  # fmt: skip
    """SeatCore.step for plant i: command, plant step, observation, reward and info row (OUT_FIELDS)."""
    d = obs.shape[1]
    n_sub = rec.shape[2]
    m, ps0, a_ref = plant[P_MASS, i], plant[P_PS0, i], plant[P_AREF, i]
    if not active[i]:  # not stepped (just reset): the observation of its reset, an idle info row
        for q in range(d):
            obs[i, q] = sensors[i, q]
        for k in range(out.shape[1]):
            out[i, k] = 0.0
        out[i, OUT_ZS] = _travel(x[i], jb)[0]
        out[i, OUT_PRESSURE] = plant[P_PRESSURE, i] / 1e5
        out[i, OUT_COMMAND] = plant[P_PRESSURE, i] / 1e5
        out[i, OUT_AW] = plant[P_AW, i]
        return
    p, guard_active = _command(i, action, plant, sensors, cfg)
    out4 = np.empty(4)
    nss = plant[P_NSS, i] != 0.0
    ci = c.copy()  # this plant's seat parameters (pack's layout: c[5] = eps_s / (2 pi f), c[13] = 1 / (2 pi f))
    ci[5] = plant[P_EPS_S, i] * c[13]
    ci[12] = plant[P_EPS_2, i]
    ci[15] = plant[P_GUIDE, i]
    k0 = steps[i] * n_sub - int(plant[P_BASE, i])  # the step's first road sample, in the plant's road window
    sq, peak, contact, y = _env_plant(i, x, roads, k0, n_sub, plant[P_PRESSURE], p, sos, fst, m, ps0, nss,
                                      gt, gf, gs, jb, ci, plant[P_ALPHA, i], rec, record, out4)  # fmt: skip
    plant[P_AW, i] = y
    steps[i] += 1
    trace[i, trace_pos] = y
    failed = _observe(i, x, out4, y, plant[P_PRESSURE, i], ps0, noise, obs, sensors, lo, hi)
    comfort, stop = _reward(i, sq, peak, contact, out4[0], twin, plant, cfg, n_sub, a_ref)
    reward = cfg[C_FAILURE] if failed else -(comfort + stop)
    vals_out = (reward, 1.0 if failed else 0.0, 1.0 if steps[i] >= cfg[C_MAX_STEPS] else 0.0, math.sqrt(sq / n_sub),
                peak, comfort, sq, stop, 1.0 if contact > 0 else 0.0, out4[0], plant[P_PRESSURE, i] / 1e5, p / 1e5,
                guard_active, y)  # fmt: skip
    for k in range(len(vals_out)):
        out[i, k] = vals_out[k]


def _env_check(action, active, steps, max_steps):
    """0 if every active plant can step; 1 if an action is not finite; 2 if a plant is past its episode's end."""
    for i in range(action.shape[0]):
        if active[i]:
            if not math.isfinite(action[i]):
                return 1
            if steps[i] >= max_steps:
                return 2
    return 0


def _env_step_serial(action, active, noise, twin, trace_pos, record, obs, out, x, roads, steps, fst, plant, sensors,
                     trace, rec, consts):  # fmt: skip
    """SeatCore.step of every plant (see _env_row); returns _env_check's status, and steps nothing unless 0."""
    gt, gf, gs, jb, c, cfg, sos, lo, hi = _unpack_constants(consts, fst.shape[0], obs.shape[1])
    status = _env_check(action, active, steps, cfg[C_MAX_STEPS])
    if status:
        return status
    for i in range(action.shape[0]):
        _env_row(i, action, active, noise, twin, trace_pos, record, obs, out, x, roads, steps, fst, plant, sensors,
                 trace, rec, gt, gf, gs, jb, c, cfg, sos, lo, hi)  # fmt: skip
    return 0


def _simulate_plant(i, x0, roads, road_index, p0, fs, ps0, mass, nss, gt, gf, gs, jb, c,
                    zs_rec, zsd_rec, acc_rec, floor_rec, stop_rec):  # fmt: skip
    """sim.simulate for one plant at a constant pressure: RK4 over the whole road, observables per sample."""
    r = road_index[i]
    n_t = roads.shape[1]
    fc = _force_coefficients(gf, gs, mass[i])
    w = np.empty(N_W)
    o = np.empty(N_W)
    out4 = np.empty(4)
    m = mass[i]
    lim = c[17]
    for q in range(16):
        w[q] = x0[i, q]
    for k in range(n_t):
        if k + 1 >= n_t:  # the last sample: its readings only (the road's rate from the sample before)
            _readings(w, o, gt, fc, roads[r, k], roads[r, k - 1], p0[i], ps0[i], m, nss[i], jb, c, out4)
            zs_rec[i, k], zsd_rec[i, k], acc_rec[i, k], floor_rec[i, k] = out4[0], out4[1], out4[2], out4[3]
            stop_rec[i, k] = abs(out4[0]) > lim
            break
        for q in range(4):
            w[16 + q] = roads[r, k, q]
            w[20 + q] = roads[r, k + 1, q]
        zs, zsd = _travel(w, jb)
        zs_rec[i, k] = zs
        zsd_rec[i, k] = zsd
        stop_rec[i, k] = abs(zs) > lim
        f1 = _rk4_sample(w, o, gt, fc, p0[i], ps0[i], m, nss[i], jb, c)
        acc_rec[i, k] = f1 / m
        floor_rec[i, k] = o[ROW_FLOOR] + fc[0, ROW_FLOOR] * f1
    for q in range(16):
        x0[i, q] = w[q]


def _simulate_serial(x0, roads, road_index, p0, fs, ps0, mass, nss, gt, gf, gs, jb, c,
                     zs_rec, zsd_rec, acc_rec, floor_rec, stop_rec):  # fmt: skip
    for i in range(x0.shape[0]):
        _simulate_plant(i, x0, roads, road_index, p0, fs, ps0, mass, nss, gt, gf, gs, jb, c,
                        zs_rec, zsd_rec, acc_rec, floor_rec, stop_rec)  # fmt: skip


def _env_step_parallel(action, active, noise, twin, trace_pos, record, obs, out, x, roads, steps, fst, plant,
                       sensors, trace, rec, consts):  # fmt: skip
    """:func:`_env_step_serial` with the plants spread over threads (``prange``)."""
    gt, gf, gs, jb, c, cfg, sos, lo, hi = _unpack_constants(consts, fst.shape[0], obs.shape[1])
    status = _env_check(action, active, steps, cfg[C_MAX_STEPS])
    if status:
        return status
    for i in prange(action.shape[0]):
        _env_row(i, action, active, noise, twin, trace_pos, record, obs, out, x, roads, steps, fst, plant, sensors,
                 trace, rec, gt, gf, gs, jb, c, cfg, sos, lo, hi)  # fmt: skip
    return 0


def _simulate_parallel(x0, roads, road_index, p0, fs, ps0, mass, nss, gt, gf, gs, jb, c,
                       zs_rec, zsd_rec, acc_rec, floor_rec, stop_rec):  # fmt: skip
    for i in prange(x0.shape[0]):
        _simulate_plant(i, x0, roads, road_index, p0, fs, ps0, mass, nss, gt, gf, gs, jb, c,
                        zs_rec, zsd_rec, acc_rec, floor_rec, stop_rec)  # fmt: skip


def jit_enabled() -> bool:
    """numba is installed and not switched off (``NUMBA_DISABLE_JIT``, read as numba reads it, without importing it)."""
    if not HAVE_NUMBA:
        return False
    try:
        return int(os.environ.get("NUMBA_DISABLE_JIT", "0") or 0) == 0
    except ValueError:
        return True


#: what :func:`compiled` jits: helpers inlined, inner functions, and the entry points (name: (body, parallel))
_HELPERS = ("_seat_force", "_travel", "_command", "_observe", "_reward")
_INNER = ("_force_coefficients", "_rk4_sample", "_readings", "_env_plant", "_env_row", "_env_check",
          "_unpack_constants", "_simulate_plant")  # fmt: skip
_ENTRY = {
    "env_step_serial": ("_env_step_serial", False),
    "env_step_parallel": ("_env_step_parallel", True),
    "simulate_serial": ("_simulate_serial", False),
    "simulate_parallel": ("_simulate_parallel", True),
}
_COMPILED: SimpleNamespace | None = None
#: why the kernel compiles without a disk cache, if it does (None: it caches)
CACHE_PROBLEM: str | None = None


def _jit_all(cache: bool) -> SimpleNamespace:
    import numba

    g = globals()
    python = g.setdefault("_PYTHON", {n: g[n] for n in (*_HELPERS, *_INNER, *(v[0] for v in _ENTRY.values()))})
    g["prange"] = numba.prange
    for name in _HELPERS:  # inlined: ~2 % faster env step, measured
        g[name] = numba.njit(cache=cache, inline="always")(python[name])
    for name in _INNER:
        g[name] = numba.njit(cache=cache)(python[name])
    return SimpleNamespace(
        **{k: numba.njit(cache=cache, parallel=par)(python[src]) for k, (src, par) in _ENTRY.items()}
    )


def compiled() -> SimpleNamespace:
    """The compiled entry points (``env_step_serial``, ``env_step_parallel``, ``simulate_serial``,
    ``simulate_parallel``), jitted on the first call: with numba's disk cache if it can write one, else
    without (a read-only install: one warning, and every new process compiles again, ~20 s)."""
    global _COMPILED, CACHE_PROBLEM
    if _COMPILED is None:
        if not HAVE_NUMBA:
            raise RuntimeError("the compiled kernel needs numba installed (pip install numba)")
        try:
            _COMPILED = _jit_all(cache=True)
        except RuntimeError as e:  # numba: "cannot cache function ...: no locator available" (nowhere to write)
            CACHE_PROBLEM = str(e).splitlines()[0]
            warnings.warn(
                f"nss_gym: numba cannot write its cache here ({CACHE_PROBLEM}); compiling without it (set "
                "NUMBA_CACHE_DIR to a writable folder to keep the compiled code)",
                RuntimeWarning,
                stacklevel=2,
            )
            _COMPILED = _jit_all(cache=False)
    return _COMPILED


def _dispatchers():
    g = globals()
    yield from (g[n] for n in (*_HELPERS, *_INNER) if hasattr(g[n], "_cache"))
    if _COMPILED is not None:
        yield from vars(_COMPILED).values()


#: what :func:`announce_compile` prints, at most once per process, before a call that compiles
COMPILE_NOTICE = "nss_gym: compiling the simulator for this machine (once: about 20 s on 2 cores; cached after)"
_SEEN: set = set()
_ANNOUNCED = [False]  # the notice was printed in this process (a second entry point compiling says nothing more)


def announce_compile(fn) -> bool:
    """Before the first call of entry point ``fn`` in this process: if it has no compiled code and no usable disk
    cache, say on stderr, in one line and once per process, that the simulator compiles (so that a run sitting at
    0 % for ~20 s is not taken for a hang). Returns whether this call compiles."""
    if fn in _SEEN:
        return False
    _SEEN.add(fn)
    try:
        cache = getattr(fn, "_cache", None)
        ready = bool(fn.signatures) or (
            CACHE_PROBLEM is None and cache is not None and bool(cache._cache_file._load_index())
        )
    except Exception:  # numba's internals moved, or an unreadable index (call() recompiles it): say it compiles
        ready = False
    if not ready and not _ANNOUNCED[0]:
        _ANNOUNCED[0] = True
        print(COMPILE_NOTICE, file=sys.stderr, flush=True)
    return not ready


def _flush_caches(fn, why: str) -> None:
    for d in {fn, *_dispatchers()}:
        if hasattr(d, "_cache"):
            d._cache.flush()  # an empty index: numba compiles anew and writes a sound one
    warnings.warn(f"nss_gym: numba's cache was unreadable ({why}); recompiled", RuntimeWarning, stacklevel=3)


def _unsound_index(fn) -> str | None:
    """Why the disk-cache index of ``fn`` or of a function it calls is not what numba reads (a pickle of the
    wrong structure: it would fail inside numba's dispatcher with a TypeError), or None if every one is sound
    or absent. Unpickling errors are left to :func:`call`, which catches them where numba raises them."""
    for d in {fn, *_dispatchers()}:
        cache_file = getattr(getattr(d, "_cache", None), "_cache_file", None)
        if cache_file is None:
            continue
        try:
            index = cache_file._load_index()
        except (pickle.UnpicklingError, EOFError):
            continue
        except Exception as e:  # the index unpickled, to something that is not (stamp, {key: file})
            return f"index of the wrong structure: {type(e).__name__}"
        if not isinstance(index, dict):
            return f"index of the wrong structure: {type(index).__name__}"
    return None


def call(fn, *args):
    """``fn(*args)`` for a compiled entry point; if numba's disk cache turns out corrupt (a half-written or
    foreign index: an unpickling error when numba loads it, or a pickle of another structure), the caches are
    emptied and ``fn`` recompiled. The first call that compiles says so (:func:`announce_compile`)."""
    if fn not in _SEEN:
        if CACHE_PROBLEM is None and (why := _unsound_index(fn)) is not None:
            _flush_caches(fn, why)
        announce_compile(fn)
    try:
        return fn(*args)
    except (pickle.UnpicklingError, EOFError) as e:
        _flush_caches(fn, type(e).__name__)
        return fn(*args)


def __getattr__(name):  # kernel.env_step_serial and the others: compiled when first asked for
    if name in _ENTRY:
        return getattr(compiled(), name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


#: Batches at least this large use the multi-threaded kernel (below it, threading costs more than it gives).
PARALLEL_FROM = 64
