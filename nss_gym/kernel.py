"""A compiled (numba) twin of the plant's RK4 step and of the env core's control step.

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

**Blocks of plants, structure-of-arrays.** The env step (:func:`_env_step_serial`, ``_parallel``) and the
constant-pressure simulation (:func:`_simulate_serial`, ``_parallel``) take the plants a block of up to
:data:`BLOCK` at a time, gathered into arrays whose column b is the block's plant b: the map, the travel, the
stage forces' arguments, the state update and the Wk filter are loops with the plants innermost, which the
compiler turns into SIMD across plants (AVX2: four at a time, AVX-512: eight); so is the seat force, whose
pressure ratios (V0/V)^n and regularised sign tanh are the kernel's own arithmetic (:func:`_ratio_near`,
:func:`_tanh`: polynomials, within 4 ulps of libm's, ``tests/test_kernel.py``) rather than libm's exp, log1p and
tanh, which are scalar calls no loop vectorises; a plant whose ratios leave their near range (far past an end
stop) takes libm's. Every sum is taken in the same order as one plant at a time, so a plant steps bit for bit as
it would alone, in any block (``tests/test_kernel.py``). The kernel before this layout, kept in
``benchmarks/kernel_before.py`` with libm's calls, steps the same plants to rounding (rtol 1e-9). A block of one
plant (the single env) runs at constant index 0 with the map across its rows, eight rows' sums at a time held in
registers, as its loops of one cost more than their bodies.
The threaded entry points spread the blocks over the threads (each at least one block).
:func:`_fill_windows` moves a batch of plants' road windows at once, from the tracks their streams keep in rings;
:func:`_noise_into` draws a ring's block of noise (numpy's normals and scipy's integrators, bit for bit), and
:func:`_draw_rings` the blocks a batch of plants' rings lack, at once.

**Compiled on first use.** Importing this module imports no numba: the layouts and the pure-Python bodies
below are all it defines. :func:`compiled` jits them the first time a compiled backend steps (so
``backend="numpy"`` never touches numba), caching the machine code on disk when numba can. Where it cannot
-- a read-only install with no writable cache folder -- it compiles without caching, with a one-line warning;
a corrupt cache is emptied and recompiled (:func:`call`). ``NUMBA_DISABLE_JIT=1`` leaves nothing to compile:
:func:`jit_enabled` is False and ``backend="auto"`` takes the numpy reference.
"""

from __future__ import annotations

import functools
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
List = list  # numba.typed.List once compiled (_jit_all), as prange is numba's

N_W = 24  #: inputs of the maps: x (16), z0 at the step's start (4) and end (4)
#: Rows of the map: x_{k+1} (0-15), stage travel and rate y_2, y_3, y_4 (16-21), floor acceleration (22), unused.
ROW_Y, ROW_FLOOR = 16, 22
#: Layout of ``env_step``'s per-plant output row (float64; flags as 0/1). A plant left out of the step has
#: zeros but for its travel, pressure (also as the command) and a_w as they stand.
OUT_FIELDS = (
    "reward", "terminated", "truncated", "aw_rms_step_m_s2", "seat_acc_peak_m_s2", "comfort_cost", "aw_sq_sum",
    "end_stop_cost", "end_stop", "zs_m", "pla_pressure_bar", "pla_command_bar", "guard_active", "aw_m_s2",
)  # fmt: skip
OUT_PEAK, OUT_SQ, OUT_STOP, OUT_ZS, OUT_PRESSURE, OUT_COMMAND, OUT_AW = (
    OUT_FIELDS.index(k)
    for k in (
        "seat_acc_peak_m_s2", "aw_sq_sum", "end_stop_cost", "zs_m", "pla_pressure_bar", "pla_command_bar", "aw_m_s2",
    )
)  # fmt: skip
#: ``env_step``'s configuration vector (float64), in this order; see :meth:`nss_gym.envs.core.SeatCore`.
CFG_FIELDS = (
    "residual", "pa", "pmax", "residual_range_pa", "guard", "guard_travel_mm", "guard_horizon_s",
    "guard_stiffen_pa", "guard_shock_m_s2", "end_stop_penalty", "travel_penalty", "soft_limit_m", "limit_m",
    "peak_penalty", "twin", "max_steps", "failure_reward", "penalty_twin",
)  # fmt: skip
(C_RESIDUAL, C_PA, C_PMAX, C_RANGE, C_GUARD, C_GUARD_TRAVEL, C_GUARD_HORIZON, C_GUARD_STIFFEN, C_GUARD_SHOCK,
 C_STOP_PENALTY, C_TRAVEL_PENALTY, C_SOFT, C_LIMIT, C_PEAK_PENALTY, C_TWIN, C_MAX_STEPS,
 C_FAILURE, C_PENALTY_TWIN) = range(len(CFG_FIELDS))  # fmt: skip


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


def env_constants(packed, cfg_vector, sos, obs_lo, obs_hi, threads: int = 1) -> np.ndarray:
    """Everything ``env_step`` reads and never writes, in one flat float64 array (one argument, not nine):
    [GT (24 x 24), Gf, Gs (4 x 24 each), J_b (7), seat scalars, CFG_FIELDS, Wk sections (n x 6), obs low, high,
    threads], ``threads`` the threads the parallel step spreads its blocks over (:func:`threads`)."""
    gt, gf, gs, jb, seat = packed
    if jb.shape != (7,) or seat.shape != (N_SEAT,) or cfg_vector.shape != (len(CFG_FIELDS),):
        raise ValueError("env_constants: unexpected shapes")
    parts = (gt, gf, gs, jb, seat, cfg_vector, sos, obs_lo, obs_hi, [threads])
    return np.concatenate([np.asarray(v, dtype=np.float64).ravel() for v in parts])


def _unpack_constants(k, n_sections, d):
    """Views of :func:`env_constants`' parts (the obs bounds as float32, the observation's own type; the threads
    as an int)."""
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
    return gt, gf, gs, jb, c, cfg, sos, lo, hi, int(k[o + 2 * d])


#: Taylor coefficients 1/k!, k = 2..13, of e^r - 1 = r + r^2/2! + ... (|r| <= ln2 / 2: the 14th term is < 4e-18 r)
_EXP = tuple(1.0 / math.factorial(k) for k in range(2, 14))
#: Series coefficients 1/(2j + 1), j = 1..10, of log1p(t) = 2 atanh(s), s = t / (2 + t): 2 s (1 + s^2/3 + s^4/5 + ...)
#: (|s| <= 0.172 for t in [1/sqrt2 - 1, sqrt2 - 1]: the 12th term is < 1e-17 of the sum)
_LOG = tuple(1.0 / (2 * j + 1) for j in range(1, 11))
_LN2_HI, _LN2_LO = 6.93147180369123816490e-01, 1.90821492927058770002e-10  #: ln 2 = hi + lo, hi with 11 zero bits
_INV_LN2 = 1.4426950408889634
_ROUND = 6755399441055744.0  #: 1.5 2^52: (v + _ROUND) - _ROUND is v rounded to an integer (|v| < 2^51), in floats
#: The range where :func:`_ratio_near` holds: t = (V - V0)/V0 or d/d0 in [RATIO_T_LO, RATIO_T_HI] and |n log1p(t)|
#: <= RATIO_X; past it (a seat far past its end stops, or a bad input) the ratios are libm's (:func:`_seat_force`).
RATIO_T_LO, RATIO_T_HI, RATIO_X = -0.5, 1.0, 1.7
#: (2^j, 2^-2^j) for j = 5 .. 0: 2^-k for a whole k < 64 is the product of the factors of k's binary digits, exact
_HALVINGS = tuple((2.0**j, 2.0 ** -(2.0**j)) for j in range(5, -1, -1))
#: |y| past which tanh(y) is 1.0 in float64 (1 - tanh(19.1) < 2^-54)
TANH_ONE = 19.1


def _expm1_reduced(r):
    """e^r - 1 for |r| <= ln2 / 2: r + r^2 Q(r), Q the Taylor series' next 12 terms, by Estrin's scheme (four
    levels of products, not Horner's twelve: the single env's stage forces are a chain, so latency counts);
    within an ulp or two of libm's expm1 (tests/test_kernel.py)."""
    e = _EXP
    r2 = r * r
    r4 = r2 * r2
    q0 = (e[0] + e[1] * r) + (e[2] + e[3] * r) * r2
    q1 = (e[4] + e[5] * r) + (e[6] + e[7] * r) * r2
    q2 = (e[8] + e[9] * r) + (e[10] + e[11] * r) * r2
    return r + r2 * ((q0 + q1 * r4) + q2 * (r4 * r4))


def _log1p_near(t):
    """log1p(t) for t in [-0.5, 1]: a factor 2^e (e = -1, 0, 1) taken out of 1 + t (exact in float64 by
    Sterbenz's lemma), then 2 atanh(s), s = u / (2 + u), as 2 s + 2 s s^2 P(s^2), P by Estrin's scheme."""
    big, small = t > 0.41421356237309515, t < -0.2928932188134524  # 1 + t beyond sqrt2, 1/sqrt2
    u = (t - 1.0) * 0.5 if big else (2.0 * t + 1.0 if small else t)  # (1 + t) 2^-e - 1
    e = 1.0 if big else (-1.0 if small else 0.0)
    s = u / (2.0 + u)
    z = s * s
    z2 = z * z
    z4 = z2 * z2
    g = _LOG
    q0 = (g[0] + g[1] * z) + (g[2] + g[3] * z) * z2
    q1 = (g[4] + g[5] * z) + (g[6] + g[7] * z) * z2
    q = (q0 + q1 * z4) + (g[8] + g[9] * z) * (z4 * z4)
    two_s = 2.0 * s
    return e * _LN2_HI + (e * _LN2_LO + (two_s + two_s * z * q))


def _ratio_near(t, n):
    """(1 + t)^(-n) [-] (Eq 2's (V0/V)^n, Eq 4's (d0/(d0 + d))^n), and whether (t, n) lie in the range where it
    holds (:data:`RATIO_T_LO` ..): e^x, x = -n log1p(t), as 2^k (1 + expm1(r)), k = round(x / ln 2) in -2..2.
    Arithmetic alone, no call, so a loop over plants vectorises it; within a few ulps of libm's
    exp(-n log1p(t)) (tests/test_kernel.py)."""
    x = -n * _log1p_near(t)
    k = (x * _INV_LN2 + _ROUND) - _ROUND  # round(x / ln 2), a float
    r = (x - k * _LN2_HI) - k * _LN2_LO
    scale = 4.0 if k > 1.5 else (2.0 if k > 0.5 else (1.0 if k > -0.5 else (0.5 if k > -1.5 else 0.25)))
    ok = t >= RATIO_T_LO and t <= RATIO_T_HI and abs(x) <= RATIO_X
    return scale + scale * _expm1_reduced(r), ok


def _tanh(y):
    """tanh(y) for every float64 y, arithmetic alone: -m / (2 + m), m = e^-2|y| - 1 = 2^-k (1 + expm1(r)) - 1
    (m = expm1(r) when k = 0, so small |y| keep their relative accuracy), with the sign of y; 1.0 past
    :data:`TANH_ONE`. 2^-k (k <= 55) is a product of exact powers of two."""
    a = abs(y)
    t = 2.0 * min(a, TANH_ONE)
    k = (t * _INV_LN2 + _ROUND) - _ROUND
    r = (t - k * _LN2_HI) - k * _LN2_LO
    q = _expm1_reduced(-r)
    kk, scale = k, 1.0
    for bits, factor in _HALVINGS:  # 2^-k by k's binary digits
        if kk >= bits:
            scale *= factor
            kk -= bits
    m = q if k == 0.0 else scale + (scale * q - 1.0)
    th = 1.0 if a >= TANH_ONE else -m / (2.0 + m)
    return th if y >= 0.0 else -th


def _seat_force_near(zs, zsd, sgn_v, p0, ps0, m, nss, cs, e2, guide, c, libm):
    """(force on the seat [N], whether its pressure ratios lie where :func:`_ratio_near` holds): the suspension,
    the guide's friction, the end stops (sim.seat_force for one plant), given sgn_v = :func:`_tanh` (z_s' / v_f);
    with ``libm`` the two ratios are libm's exp(-n log1p(t)) (for a plant outside the near range: a constant False
    where a loop is to vectorise, so the compiler drops the calls).
    ``cs``, ``e2`` and ``guide`` are the plant's seat parameters (pack's c[5], c[12], c[15], or an ensemble
    member's: :data:`SEAT_ROWS`).

    The same expressions as :mod:`nss_gym.pneumatics`, rearranged for speed where exact arithmetic agrees:
    (V0/V)^n as (1 + (V - V0)/V0)^-n by :func:`_ratio_near`, divisions by constants as products with their
    reciprocals (c[23:]), and the one regularised sign tanh(z_s' / v_f) (:func:`_tanh`) shared by the guide's
    and the PLA seals' Coulomb terms. No call and no branch but selects: a loop over plants vectorises it (with
    the tanh in a loop of its own: LLVM leaves the two in one loop scalar)."""
    a0, a1, a2, ns, pa, g = c[0], c[1], c[2], c[4], c[6], c[7]
    ap, n, c1, l0 = c[8], c[10], c[11], c[14]
    third, inv_v0, inv_d0 = c[23], c[24], c[25]  # 1/3, 1/V0, 1/d0
    area = a0 * (1.0 + a1 * zs + a2 * zs * zs)
    dv = a0 * (zs + a1 * zs * zs * 0.5 + a2 * zs * zs * zs * third)  # V - V0
    s = math.sqrt(l0 * l0 + zs * zs)
    inv_s = 1.0 / s
    d = s - l0  # Eq 5
    dd = zs * zsd * inv_s
    r_s, ok_s = _ratio_near(dv * inv_v0, ns)
    r_p, ok_p = _ratio_near(d * inv_d0, n)
    if libm:
        r_s, r_p = math.exp(-ns * math.log1p(dv * inv_v0)), math.exp(-n * math.log1p(d * inv_d0))
    f_s = (ps0 * r_s - pa) * area - cs * zsd  # Eq 2: (V0 / V)^n
    f_pla = ap * (p0 * r_p - pa) - c1 * dd  # Eq 4: P0 (d0 / (d0 + d))^n
    # Eq 4's Coulomb term, sgn(d_dot) = sgn(z_s) sgn(z_s_dot) (pneumatics.rod_velocity_sign)
    seal = (sgn_v if zs > 0.0 else -sgn_v) * e2 * (p0 - pa)
    f_pla = f_pla - seal if zs != 0.0 else f_pla
    f_nss = 2.0 * f_pla * zs * inv_s  # Eq 3
    f = f_s + f_nss - m * g if nss else _conventional_force(zs, zsd, c)  # -F_r, Eq 11 / the conventional seat
    return _guide_and_stops(f, zs, zsd, sgn_v, guide, c), (ok_s and ok_p) or not nss


def _conventional_force(zs, zsd, c):
    """The conventional seat's spring and damper on the seat [N]: -(K z_s + C z_s') (pack's c[21], c[22])."""
    return -(c[21] * zs + c[22] * zsd)


def _guide_and_stops(f, zs, zsd, sgn_v, guide, c):
    """Seat force ``f`` [N] of either seat's suspension plus the guide's friction, -guide sgn_v (both seats), and
    the end stops past |z_s| = c[17] (sim.seat_force)."""
    f -= guide * sgn_v
    over = abs(zs) - c[17]
    side = 1.0 if zs > 0 else -1.0
    ramp = over / c[20]
    ramp = 1.0 if ramp > 1.0 else ramp  # min(ramp, 1), as a select (numba's min keeps the loop scalar)
    push = c[18] * over + c[19] * ramp * side * zsd
    return f - side * push if over > 0.0 and push > 0.0 else f


def _seat_force(zs, zsd, p0, ps0, m, nss, cs, e2, guide, c):
    """Force on the seat [N] (sim.seat_force for one plant): :func:`_seat_force_near`, with libm's pressure ratios
    where the near ones do not hold."""
    sgn_v = _tanh(zsd * c[26])  # c[26] = 1 / v_f
    f, ok = _seat_force_near(zs, zsd, sgn_v, p0, ps0, m, nss, cs, e2, guide, c, False)
    return f if ok else _seat_force_near(zs, zsd, sgn_v, p0, ps0, m, nss, cs, e2, guide, c, True)[0]


def _travel(x, jb):
    """Eq 9: the seat travel z_s = z_p - J_b q and its rate, from a state laid out as sim's (x[:16])."""
    zs = x[7]
    zsd = x[15]
    for q in range(7):
        zs -= jb[q] * x[q]
        zsd -= jb[q] * x[8 + q]
    return zs, zsd


BLOCK = 64  #: plants a block (_Block): its map input and output, 2 x 24 x 64 float64 = 24 kB, stay in the L1 cache
#: A block of at least PAD_FROM plants is stepped PAD_WIDTH lanes at a time, at least PAD_LEAST: the compiler's
#: vector loops take 16 plants or more, and their remainder a plant at a time, at about the cost of 8 lanes
#: (measured, one thread, the NSS seat, sim.simulate: 18 plants 3.66 us a sample, 24 plants 3.10; 5 plants
#: 2.83, 16 plants 2.86).
PAD_FROM, PAD_WIDTH, PAD_LEAST = 6, 8, 16


def _padded(ids):
    """Block ``ids`` widened by copies of its last plant to a whole number of PAD_WIDTH lanes (PAD_LEAST at least),
    if it has PAD_FROM plants or more. A copy computes its plant's numbers to the bit (each plant's arithmetic is
    its own, whatever its lane), so what it writes back is what its plant writes."""
    n = ids.shape[0]
    if n < PAD_FROM:
        return ids
    wide = max(PAD_LEAST, (n + PAD_WIDTH - 1) // PAD_WIDTH * PAD_WIDTH)
    if wide == n:
        return ids
    out = np.empty(wide, dtype=np.int64)
    for b in range(wide):
        out[b] = ids[min(b, n - 1)]
    return out


def _travel_all(w, jb, zs, zsd):
    """:func:`_travel` of every plant of a block (column b of w), plants innermost (SIMD across plants)."""
    nb = w.shape[1]
    for b in range(nb):
        zs[b] = w[7, b]
        zsd[b] = w[15, b]
    for q in range(7):
        j = jb[q]
        for b in range(nb):
            zs[b] -= j * w[q, b]
            zsd[b] -= j * w[8 + q, b]


def _map_rows(gt, w, o, n_rows):
    """o[:n_rows] = rows 0 .. n_rows - 1 of the map of every plant's w (column b), plants innermost (a block of one
    plant: all N_W rows, :func:`_map_one`)."""
    nb = w.shape[1]
    if nb == 1:  # one plant (the single env): every row, eight at a time (_map_one)
        _map_one(gt, w.reshape(N_W), o.reshape(N_W))
        return
    for r in range(n_rows):
        for b in range(nb):
            acc = 0.0
            for q in range(N_W):
                acc += gt[q, r] * w[q, b]
            o[r, b] = acc


def _map_one(gt, w1, o1):
    """o1 = every row of the map of one plant's w1, eight rows at a time with their sums held in registers over q
    (the same sums in the same order as _map_rows'; 2.4x faster for one plant than a loop over the rows inside the
    one over q, which stores every partial sum: 111 against 269 ns a sample on the project's 2-core machine). It
    computes all N_W rows (24: three groups of eight): those past the ones asked for (the floor's, the spare) are
    not read before they are written again."""
    for r in range(0, N_W, 8):
        a0 = a1 = a2 = a3 = a4 = a5 = a6 = a7 = 0.0
        for q in range(N_W):
            g = w1[q]
            a0 += gt[q, r] * g
            a1 += gt[q, r + 1] * g
            a2 += gt[q, r + 2] * g
            a3 += gt[q, r + 3] * g
            a4 += gt[q, r + 4] * g
            a5 += gt[q, r + 5] * g
            a6 += gt[q, r + 6] * g
            a7 += gt[q, r + 7] * g
        o1[r], o1[r + 1], o1[r + 2], o1[r + 3] = a0, a1, a2, a3
        o1[r + 4], o1[r + 5], o1[r + 6], o1[r + 7] = a4, a5, a6, a7


def _fc(gf, gs, q, r, inv_m):
    """Stage force f_q's coefficient in row r of the maps, for a plant of mass 1 / inv_m: Gf + Gs / m."""
    return gf[q, r] + inv_m * gs[q, r]


def _block_forces(f, k, zs, zsd, p, ps0, m, nss, seat, c, tmp):
    """f[k, b] = the seat force of each plant b of a block at travel zs[b], rate zsd[b] (seat: rows cs, e2, guide),
    as :func:`_seat_force` takes it: the tanh of every plant (into tmp[0], scratch), then the rest (each loop
    vectorised across plants; tmp[1] = 1.0 where the ratios held), then the rare plant whose ratios leave the near
    range. Inlined at its two calls (_rk4_block's four stages take it at one call, in a loop over the stages): a copy
    at each of five calls made numba's compile minutes long; called, not inlined, an RK4 step was 14-28 % slower."""
    nb = zs.shape[0]
    if nb == 1:  # a block of one (the single env): at index 0, as its loop of one costs more than the force
        f[k, 0] = _seat_force(zs[0], zsd[0], p[0], ps0[0], m[0], nss[0], seat[0, 0], seat[1, 0], seat[2, 0], c)
        return
    v_f = c[26]
    for b in range(nb):
        tmp[0, b] = _tanh(zsd[b] * v_f)
    any_nss = False
    for b in range(nb):
        any_nss |= nss[b]
    if not any_nss:  # a block of conventional seats (sim.simulate sorts its plants by seat): no pressure ratios
        for b in range(nb):
            f[k, b] = _guide_and_stops(_conventional_force(zs[b], zsd[b], c), zs[b], zsd[b], tmp[0, b], seat[2, b], c)
        return
    far = False
    for b in range(nb):
        f[k, b], ok = _seat_force_near(zs[b], zsd[b], tmp[0, b], p[b], ps0[b], m[b], nss[b], seat[0, b], seat[1, b],
                                       seat[2, b], c, False)  # fmt: skip
        tmp[1, b] = 1.0 if ok else 0.0
        far |= not ok
    if far:
        for b in range(nb):
            if tmp[1, b] == 0.0:
                f[k, b] = _seat_force_near(zs[b], zsd[b], tmp[0, b], p[b], ps0[b], m[b], nss[b], seat[0, b],
                                           seat[1, b], seat[2, b], c, True)[0]  # fmt: skip


def _one_plant_stages(w, o, f, gf, gs, im, p, ps0, m, nss, seat, c):
    """_rk4_block's stages 2-4 and new state for a block of one plant (index 0; im its 1 / mass)."""
    for k in range(1, 4):
        r = 14 + 2 * k
        y, yd = o[r, 0], o[r + 1, 0]
        for j in range(k):
            y += _fc(gf, gs, j, r, im) * f[j, 0]
            yd += _fc(gf, gs, j, r + 1, im) * f[j, 0]
        f[k, 0] = _seat_force(y, yd, p[0], ps0[0], m[0], nss[0], seat[0, 0], seat[1, 0], seat[2, 0], c)
    f1, f2, f3, f4 = f[0, 0], f[1, 0], f[2, 0], f[3, 0]
    for r in range(16):
        w[r, 0] = (o[r, 0] + _fc(gf, gs, 0, r, im) * f1 + _fc(gf, gs, 1, r, im) * f2 + _fc(gf, gs, 2, r, im) * f3
                   + _fc(gf, gs, 3, r, im) * f4)  # fmt: skip


def _rk4_block(w, o, f, zs, zsd, scratch, gt, gf, gs, jb, c, p, ps0, m, inv_m, nss, seat):
    """One RK4 step of a block of plants by the maps (column b is a plant): ``w`` = [x, z0_k, z0_k+1] in, x_{k+1}
    written to w[:16]. f[0] gets f_1, the seat force at the step's start, and zs, zsd the travel there; o holds
    the map's rows before ROW_FLOOR (the floor row, which the sensors and sim.simulate read, is :func:`_floor_row`'s).
    ``scratch`` (4 x nb) is working space, allocated once by the caller, not at every sample."""
    nb = w.shape[1]
    _map_rows(gt, w, o, ROW_FLOOR)
    _travel_all(w, jb, zs, zsd)
    sgn, y, yd = scratch[:2], scratch[2], scratch[3]  # _block_forces' scratch, the stages' travel and rate
    if nb == 1:  # one plant (the single env): at index 0, since its loops of one cost more than their bodies
        _block_forces(f, 0, zs, zsd, p, ps0, m, nss, seat, c, sgn)
        _one_plant_stages(w, o, f, gf, gs, inv_m[0], p, ps0, m, nss, seat, c)
        return
    # the four stage forces at one call of _block_forces (inlined): 14-28 % faster an RK4 step than a call at each
    # stage (16-64 plants, measured), and one copy of its code to compile
    for k in range(4):
        if k == 0:
            for b in range(nb):
                y[b] = zs[b]
                yd[b] = zsd[b]
        elif k == 1:
            for b in range(nb):
                f1 = f[0, b]
                y[b] = o[16, b] + _fc(gf, gs, 0, 16, inv_m[b]) * f1
                yd[b] = o[17, b] + _fc(gf, gs, 0, 17, inv_m[b]) * f1
        elif k == 2:
            for b in range(nb):
                f1, f2 = f[0, b], f[1, b]
                y[b] = o[18, b] + _fc(gf, gs, 0, 18, inv_m[b]) * f1 + _fc(gf, gs, 1, 18, inv_m[b]) * f2
                yd[b] = o[19, b] + _fc(gf, gs, 0, 19, inv_m[b]) * f1 + _fc(gf, gs, 1, 19, inv_m[b]) * f2
        else:
            for b in range(nb):
                f1, f2, f3 = f[0, b], f[1, b], f[2, b]
                im = inv_m[b]
                y[b] = (o[20, b] + _fc(gf, gs, 0, 20, im) * f1 + _fc(gf, gs, 1, 20, im) * f2
                        + _fc(gf, gs, 2, 20, im) * f3)  # fmt: skip
                yd[b] = (o[21, b] + _fc(gf, gs, 0, 21, im) * f1 + _fc(gf, gs, 1, 21, im) * f2
                         + _fc(gf, gs, 2, 21, im) * f3)  # fmt: skip
        _block_forces(f, k, y, yd, p, ps0, m, nss, seat, c, sgn)
    for r in range(16):
        for b in range(nb):
            im = inv_m[b]
            w[r, b] = (o[r, b] + _fc(gf, gs, 0, r, im) * f[0, b] + _fc(gf, gs, 1, r, im) * f[1, b]
                       + _fc(gf, gs, 2, r, im) * f[2, b] + _fc(gf, gs, 3, r, im) * f[3, b])  # fmt: skip


def _floor_row(gt, w, o):
    """o[ROW_FLOOR] = the map's floor row of every plant's w (column b), plants innermost: the sum in _map_rows'
    order, so the same to the bit."""
    nb = w.shape[1]
    for b in range(nb):
        o[ROW_FLOOR, b] = 0.0
    for q in range(N_W):
        g = gt[q, ROW_FLOOR]
        for b in range(nb):
            o[ROW_FLOOR, b] += g * w[q, b]


def _block_readings(w, o, f, zs, zsd, scratch, gt, gf, gs, jb, c, p, ps0, m, inv_m, nss, seat, readings):
    """What the sensors read at the block's states w[:16] on the road rows w[16:] (the rate from the sample before,
    as 2 z_now - z_prev in w[20:]): readings[b] = z_s, z_s', z_p'', floor acceleration (sim.outputs)."""
    nb = w.shape[1]
    _floor_row(gt, w, o)
    _travel_all(w, jb, zs, zsd)
    _block_forces(f, 0, zs, zsd, p, ps0, m, nss, seat, c, scratch[:2])
    for b in range(nb):
        readings[b, 0] = zs[b]
        readings[b, 1] = zsd[b]
        readings[b, 2] = f[0, b] / m[b]
        readings[b, 3] = o[ROW_FLOOR, b] + _fc(gf, gs, 0, ROW_FLOOR, inv_m[b]) * f[0, b]


def _env_block(ids, k0, cmd, x, roads, n_sub, plant, sos, fst, gt, gf, gs, jb, c, rec, record, res, readings):
    """Plants ``ids`` (a block) over one control step: the valve, RK4 and the Wk filter per sample, as
    structure-of-arrays (column b of each array is plant ids[b]). k0[b] is its step's first road sample in its
    window, cmd[b] its pressure command [Pa]. res[:, b] gets (sum a_w^2, peak |z_p''|, samples on an end stop,
    a_w), readings[b] the sensors' readings at the new state."""
    nb = ids.shape[0]
    n_sec = sos.shape[0]
    w, o = np.empty((N_W, nb)), np.empty((N_W, nb))
    f, zs, zsd, scratch = np.empty((4, nb)), np.empty(nb), np.empty(nb), np.empty((4, nb))  # scratch: _rk4_block's
    p, ps0, m, inv_m, alpha = np.empty(nb), np.empty(nb), np.empty(nb), np.empty(nb), np.empty(nb)
    nss, seat, fs = np.empty(nb, dtype=np.bool_), np.empty((3, nb)), np.empty((n_sec, 2, nb))
    acc, yy = np.empty(nb), np.empty(nb)
    for b in range(nb):
        i = ids[b]
        for q in range(16):
            w[q, b] = x[i, q]
        p[b], ps0[b], m[b] = plant[P_PRESSURE, i], plant[P_PS0, i], plant[P_MASS, i]
        inv_m[b] = 1.0 / m[b]
        alpha[b] = plant[P_ALPHA, i]
        nss[b] = plant[P_NSS, i] != 0.0
        seat[0, b] = plant[P_EPS_S, i] * c[13]  # pack's layout: c[5] = eps_s / (2 pi f), c[13] = 1 / (2 pi f)
        seat[1, b] = plant[P_EPS_2, i]
        seat[2, b] = plant[P_GUIDE, i]
        for s in range(n_sec):
            fs[s, 0, b] = fst[s, 0, i]
            fs[s, 1, b] = fst[s, 1, i]
        for k in range(4):
            res[k, b] = 0.0
    lim = c[17]
    for j in range(n_sub):
        for b in range(nb):
            p[b] += alpha[b] * (cmd[b] - p[b])
            i, k = ids[b], k0[b] + j
            for q in range(4):
                w[16 + q, b] = roads[i, k, q]
                w[20 + q, b] = roads[i, k + 1, q]
        _rk4_block(w, o, f, zs, zsd, scratch, gt, gf, gs, jb, c, p, ps0, m, inv_m, nss, seat)
        _travel_all(w, jb, zs, zsd)
        for b in range(nb):
            acc[b] = f[0, b] / m[b]  # z_p'' at the sample's start
            yy[b] = acc[b]
        for s in range(n_sec):  # streaming Wk (transposed direct form II, comfort.StreamingFilter), across plants
            b0, b1, b2, a1, a2 = sos[s, 0], sos[s, 1], sos[s, 2], sos[s, 4], sos[s, 5]
            for b in range(nb):
                out = b0 * yy[b] + fs[s, 0, b]
                fs[s, 0, b] = b1 * yy[b] - a1 * out + fs[s, 1, b]
                fs[s, 1, b] = b2 * yy[b] - a2 * out
                yy[b] = out
        for b in range(nb):
            res[0, b] += yy[b] * yy[b]
            if abs(acc[b]) > res[1, b]:
                res[1, b] = abs(acc[b])
            if abs(zs[b]) > lim:
                res[2, b] += 1.0
            res[3, b] = yy[b]
            if record:
                rec[0, ids[b], j] = acc[b]
                rec[1, ids[b], j] = yy[b]
    for b in range(nb):
        i, kn = ids[b], k0[b] + n_sub
        for q in range(16):
            x[i, q] = w[q, b]
        plant[P_PRESSURE, i] = p[b]
        for s in range(n_sec):
            fst[s, 0, i] = fs[s, 0, b]
            fst[s, 1, i] = fs[s, 1, b]
        for q in range(4):
            w[16 + q, b] = roads[i, kn, q]
            w[20 + q, b] = 2.0 * roads[i, kn, q] - roads[i, kn - 1, q]  # so the map's road rate is z_now - z_prev
    _block_readings(w, o, f, zs, zsd, scratch, gt, gf, gs, jb, c, p, ps0, m, inv_m, nss, seat, readings)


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
    the twin's kept in plant (SeatCore.step's reward); twin[2] the twin's end-stop and travel penalties."""
    comfort = (sq - twin[0, i] if cfg[C_TWIN] != 0.0 else sq) / n_sub / a_ref**2
    stop = cfg[C_STOP_PENALTY] * contact / n_sub
    if cfg[C_TRAVEL_PENALTY] > 0:
        excess = max(abs(zs) - cfg[C_SOFT], 0.0) / (cfg[C_LIMIT] - cfg[C_SOFT])
        stop = stop + cfg[C_TRAVEL_PENALTY] * excess**2
    if cfg[C_PENALTY_TWIN] != 0.0:  # penalty_baseline="passive": what the pressure changed of them
        stop = stop - twin[2, i]
    episode_peak = max(plant[P_PEAK, i], peak)
    plant[P_PEAK, i] = episode_peak
    if cfg[C_PEAK_PENALTY] > 0:  # the change of the episode peak's excess over the twin's (twin[1]: its episode peak)
        excess = max(episode_peak - twin[1, i], 0.0)
        stop = stop + cfg[C_PEAK_PENALTY] * (excess - plant[P_EXCESS, i]) / a_ref
        plant[P_EXCESS, i] = excess
    return comfort, stop


def _idle_row(i, obs, out, x, plant, sensors, jb):
    """A plant not stepped (just reset): the observation of its reset, an idle info row."""
    for q in range(obs.shape[1]):
        obs[i, q] = sensors[i, q]
    for k in range(out.shape[1]):
        out[i, k] = 0.0
    out[i, OUT_ZS] = _travel(x[i], jb)[0]
    out[i, OUT_PRESSURE] = plant[P_PRESSURE, i] / 1e5
    out[i, OUT_COMMAND] = plant[P_PRESSURE, i] / 1e5
    out[i, OUT_AW] = plant[P_AW, i]


def _env_rows(ids, action, noise, twin, trace_pos, record, obs, out, x, roads, steps, fst, plant, sensors, trace,
              rec, gt, gf, gs, jb, c, cfg, sos, lo, hi):  # fmt: skip
    """SeatCore.step for the block of plants ``ids``: command, plant step (_env_block), observation, reward and
    info row (OUT_FIELDS)."""
    nb = ids.shape[0]
    n_sub = rec.shape[2]
    wide = _padded(ids)  # the plant step on whole vectors of lanes; the rest of the step for ids alone
    nw = wide.shape[0]
    cmd, guard_active, k0 = np.empty(nw), np.empty(nw), np.empty(nw, dtype=np.int64)
    for b in range(nw):
        i = wide[b]
        cmd[b], guard_active[b] = _command(i, action, plant, sensors, cfg)
        k0[b] = steps[i] * n_sub - int(plant[P_BASE, i])  # the step's first road sample, in the plant's road window
    res, readings = np.empty((4, nw)), np.empty((nw, 4))
    _env_block(wide, k0, cmd, x, roads, n_sub, plant, sos, fst, gt, gf, gs, jb, c, rec, record, res, readings)
    for b in range(nb):
        i = ids[b]
        sq, peak, contact, y = res[0, b], res[1, b], res[2, b], res[3, b]
        ps0, a_ref = plant[P_PS0, i], plant[P_AREF, i]
        plant[P_AW, i] = y
        steps[i] += 1
        trace[i, trace_pos] = y
        failed = _observe(i, x, readings[b], y, plant[P_PRESSURE, i], ps0, noise, obs, sensors, lo, hi)
        comfort, stop = _reward(i, sq, peak, contact, readings[b, 0], twin, plant, cfg, n_sub, a_ref)
        reward = cfg[C_FAILURE] if failed else -(comfort + stop)
        vals_out = (reward, 1.0 if failed else 0.0, 1.0 if steps[i] >= cfg[C_MAX_STEPS] else 0.0,
                    math.sqrt(sq / n_sub), peak, comfort, sq, stop, 1.0 if contact > 0 else 0.0, readings[b, 0],
                    plant[P_PRESSURE, i] / 1e5, cmd[b] / 1e5, guard_active[b], y)  # fmt: skip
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


def _split(active, x, plant, sensors, obs, out, jb, threads):
    """The active plants' indices, and their block size (_block_size); the idle plants' rows written
    (_idle_row)."""
    n = active.shape[0]
    ids = np.empty(n, dtype=np.int64)
    n_act = 0
    for i in range(n):
        if active[i]:
            ids[n_act] = i
            n_act += 1
        else:
            _idle_row(i, obs, out, x, plant, sensors, jb)
    return ids[:n_act], _block_size(n_act, threads)


def _block_size(n, threads):
    """Plants a block for ``n`` plants on ``threads`` threads: at most BLOCK, and as many blocks for each thread
    (a thread takes a run of blocks: 132 plants on 2 threads are 4 blocks of 33, not 64, 64 and 4 of which
    one thread would step 128)."""
    per_thread = max(1, (n + threads * BLOCK - 1) // (threads * BLOCK))
    n_blocks = threads * per_thread
    return max(1, (n + n_blocks - 1) // n_blocks)


def _env_step_serial(action, active, noise, twin, trace_pos, record, obs, out, x, roads, steps, fst, plant, sensors,
                     trace, rec, consts):  # fmt: skip
    """SeatCore.step of every plant, a block of plants at a time (_env_rows); returns _env_check's status, and
    steps nothing unless 0."""
    gt, gf, gs, jb, c, cfg, sos, lo, hi, _ = _unpack_constants(consts, fst.shape[0], obs.shape[1])
    status = _env_check(action, active, steps, cfg[C_MAX_STEPS])
    if status:
        return status
    ids, size = _split(active, x, plant, sensors, obs, out, jb, 1)
    for b0 in range(0, ids.shape[0], size):
        _env_rows(ids[b0 : b0 + size], action, noise, twin, trace_pos, record, obs, out, x, roads, steps, fst, plant,
                  sensors, trace, rec, gt, gf, gs, jb, c, cfg, sos, lo, hi)  # fmt: skip
    return 0


def _env_step_parallel(action, active, noise, twin, trace_pos, record, obs, out, x, roads, steps, fst, plant,
                       sensors, trace, rec, consts):  # fmt: skip
    """:func:`_env_step_serial` with the blocks spread over threads (``prange``)."""
    gt, gf, gs, jb, c, cfg, sos, lo, hi, threads = _unpack_constants(consts, fst.shape[0], obs.shape[1])
    status = _env_check(action, active, steps, cfg[C_MAX_STEPS])
    if status:
        return status
    ids, size = _split(active, x, plant, sensors, obs, out, jb, threads)
    n_blocks = (ids.shape[0] + size - 1) // size
    for k in prange(n_blocks):
        b0 = k * size
        _env_rows(ids[b0 : b0 + size], action, noise, twin, trace_pos, record, obs, out, x, roads, steps, fst, plant,
                  sensors, trace, rec, gt, gf, gs, jb, c, cfg, sos, lo, hi)  # fmt: skip
    return 0


def _env_rollout(actions, active, noise, twin, trace_pos, record, obs, out, x, roads, steps, fst, plant, sensors,
                 trace, rec, consts):  # fmt: skip
    """H = actions.shape[0] calls of :func:`_env_step_serial` (``_parallel`` where ``consts`` gives more than one
    thread) in one: step j's actions are actions[j], its rows out[j] and, with ``record``, its samples rec[j].
    Returns the first refused step's status (_env_check's), the steps before it taken. (A parallel loop over the
    blocks inside the loop over steps, or the other way round, ran the same steps 1.5-1.8x slower than the calls
    of the threaded step, at 32-128 plants on 2 threads: the cause was not found.)"""
    threaded = _unpack_constants(consts, fst.shape[0], obs.shape[1])[9] > 1
    for j in range(actions.shape[0]):
        args = (actions[j], active, noise, twin, (trace_pos + j) % 250, record, obs, out[j], x, roads, steps, fst,
                plant, sensors, trace, rec[j if record else 0], consts)  # fmt: skip
        status = _env_step_parallel(*args) if threaded else _env_step_serial(*args)
        if status:
            return status
    return 0


def _simulate_block(ids, x0, roads, road_index, p0, ps0_all, mass, nss_all, gt, gf, gs, jb, c,
                    zs_rec, zsd_rec, acc_rec, floor_rec, stop_rec):  # fmt: skip
    """sim.simulate for the block of plants ``ids`` at constant pressures: RK4 over the whole road, observables
    per sample, structure-of-arrays as _env_block (on whole vectors of lanes: _padded)."""
    ids = _padded(ids)
    nb = ids.shape[0]
    n_t = roads.shape[1]
    w, o = np.empty((N_W, nb)), np.empty((N_W, nb))
    f, zs, zsd, scratch = np.empty((4, nb)), np.empty(nb), np.empty(nb), np.empty((4, nb))  # scratch: _rk4_block's
    p, ps0, m, inv_m = np.empty(nb), np.empty(nb), np.empty(nb), np.empty(nb)
    nss, seat, readings = np.empty(nb, dtype=np.bool_), np.empty((3, nb)), np.empty((nb, 4))
    for b in range(nb):
        i = ids[b]
        for q in range(16):
            w[q, b] = x0[i, q]
        p[b], ps0[b], m[b], nss[b] = p0[i], ps0_all[i], mass[i], nss_all[i]
        inv_m[b] = 1.0 / m[b]
        seat[0, b], seat[1, b], seat[2, b] = c[5], c[12], c[15]
    lim = c[17]
    for k in range(n_t - 1):
        for b in range(nb):
            r = road_index[ids[b]]
            for q in range(4):
                w[16 + q, b] = roads[r, k, q]
                w[20 + q, b] = roads[r, k + 1, q]
        # the floor row apart from _rk4_block's map (when the two callers asked it for different rows, numba compiled
        # _rk4_block, seat force and all, twice)
        _floor_row(gt, w, o)
        _rk4_block(w, o, f, zs, zsd, scratch, gt, gf, gs, jb, c, p, ps0, m, inv_m, nss, seat)
        for b in range(nb):
            i = ids[b]
            zs_rec[i, k] = zs[b]
            zsd_rec[i, k] = zsd[b]
            stop_rec[i, k] = abs(zs[b]) > lim
            acc_rec[i, k] = f[0, b] / m[b]
            floor_rec[i, k] = o[ROW_FLOOR, b] + _fc(gf, gs, 0, ROW_FLOOR, inv_m[b]) * f[0, b]
    k = n_t - 1  # the last sample: its readings only (the road's rate from the sample before)
    for b in range(nb):
        r = road_index[ids[b]]
        for q in range(4):
            w[16 + q, b] = roads[r, k, q]
            w[20 + q, b] = 2.0 * roads[r, k, q] - roads[r, k - 1, q]
    _block_readings(w, o, f, zs, zsd, scratch, gt, gf, gs, jb, c, p, ps0, m, inv_m, nss, seat, readings)
    for b in range(nb):
        i = ids[b]
        zs_rec[i, k], zsd_rec[i, k], acc_rec[i, k], floor_rec[i, k] = readings[b, 0], readings[b, 1], \
            readings[b, 2], readings[b, 3]  # fmt: skip
        stop_rec[i, k] = abs(readings[b, 0]) > lim
        for q in range(16):
            x0[i, q] = w[q, b]


def _by_seat(nss):
    """The plants' indices, the conventional seats' first (each in index order): blocks of one seat, so that a
    block of conventional seats skips the NSS's pressure ratios (_block_forces). Each plant's arithmetic is its own,
    whatever its block (tests/test_kernel.py), so the order changes no result."""
    return np.argsort(nss.astype(np.int64), kind="mergesort")


def _simulate_serial(x0, roads, road_index, p0, threads, ps0, mass, nss, gt, gf, gs, jb, c,
                     zs_rec, zsd_rec, acc_rec, floor_rec, stop_rec):  # fmt: skip
    """sim.simulate at constant pressures for every plant, a block of plants at a time (_simulate_block); the
    ``threads`` argument is the parallel entry's, unused here."""
    ids = _by_seat(nss)
    size = _block_size(ids.shape[0], 1)
    for b0 in range(0, ids.shape[0], size):
        _simulate_block(ids[b0 : b0 + size], x0, roads, road_index, p0, ps0, mass, nss, gt, gf, gs, jb, c,
                        zs_rec, zsd_rec, acc_rec, floor_rec, stop_rec)  # fmt: skip


def _simulate_parallel(x0, roads, road_index, p0, threads, ps0, mass, nss, gt, gf, gs, jb, c,
                       zs_rec, zsd_rec, acc_rec, floor_rec, stop_rec):  # fmt: skip
    """:func:`_simulate_serial` with blocks spread over ``threads`` threads (``prange``)."""
    ids = _by_seat(nss)
    size = _block_size(ids.shape[0], threads)
    for k in prange((ids.shape[0] + size - 1) // size):
        _simulate_block(ids[k * size : (k + 1) * size], x0, roads, road_index, p0, ps0, mass, nss, gt, gf, gs, jb,
                        c, zs_rec, zsd_rec, acc_rec, floor_rec, stop_rec)  # fmt: skip


def _interp_ring(xv, ring, t, a, n_grid, dx, j):
    """np.interp(xv, grid, tracks[t]) with grid[g] = (a + g) dx and tracks[t][g] the ring's sample a + g (column
    (a + g) % R): numpy's search (grid[j] <= xv < grid[j + 1]) and arithmetic, so bit for bit RoadStream.take's.
    ``j`` is a guess of the index; returns (value, index)."""
    r = ring.shape[1]
    j = min(max(j, 0), n_grid - 1)
    while j > 0 and (a + j) * dx > xv:
        j -= 1
    while j < n_grid - 1 and (a + j + 1) * dx <= xv:
        j += 1
    if xv < a * dx:
        return ring[t, a % r], 0
    if j == n_grid - 1:  # at the grid's last point or past it: its value (np.interp's right)
        return ring[t, (a + j) % r], j
    x0 = (a + j) * dx
    y0, y1 = ring[t, (a + j) % r], ring[t, (a + j + 1) % r]
    if x0 == xv:
        return y0, j
    slope = (y1 - y0) / ((a + j + 1) * dx - x0)
    v = slope * (xv - x0) + y0
    if math.isnan(v):  # numpy's: if nan in one direction, try the other
        v = slope * (xv - (a + j + 1) * dx) + y1
        if math.isnan(v) and y0 == y1:
            v = y0
    return v, j


def _fill_windows(roads, due, old, new, end, rings, dx, wheelbase, reach):
    """The road windows of plants ``due`` moved on (SeatCore._move_windows): window i now starts at road sample
    new[k] (it started at old[k]); what it kept moves to its start, wheel inputs [old + L, end) come from the
    plant's ring of tracks as RoadStream.take makes them (fl, fr by np.interp a wheelbase ahead; rl, rr on the
    grid; the bump is added by the caller), and the rest, past the episode's end, holds the last sample. reach[k]:
    the track samples its front wheels read beyond the rear's (road.front_reach)."""
    n_win = roads.shape[1]
    for k in prange(due.shape[0]):
        i, o, nw, e = due[k], old[k], new[k], end[k]
        keep = n_win - (nw - o)
        for r in range(keep):  # forward: the source is ahead of the destination
            for q in range(4):
                roads[i, r, q] = roads[i, nw - o + r, q]
        a, d = o + n_win, dx[i]
        n_grid = e + reach[k] - a
        rr = rings.shape[2]
        j0 = j1 = 0
        for kk in range(a, e):
            row = keep + kk - a
            xv = kk * d + wheelbase
            roads[i, row, 0], j0 = _interp_ring(xv, rings[i], 0, a, n_grid, d, j0)
            roads[i, row, 1], j1 = _interp_ring(xv, rings[i], 1, a, n_grid, d, j1)
            roads[i, row, 2] = rings[i, 0, kk % rr]
            roads[i, row, 3] = rings[i, 1, kk % rr]
        for r in range(e - nw, n_win):  # past the episode's end: never read
            for q in range(4):
                roads[i, r, q] = roads[i, e - nw - 1, q]


def _noise_into(rng, scale, zi, a, dx, tracks):
    """One noise of a road stream's block of noise, added into ``tracks`` (2 x n) as :meth:`RoadStream._draw_block
    <nss_gym.road.RoadStream._draw_block>` adds it, bit for bit: n standard normals a track from ``rng`` (track 0's,
    then track 1's; numba's Generator draws numpy's own sequence), times ``scale``, through zi.shape[0] leaky
    integrators y_j = z, z = dx u_j + a y_j (scipy's lfilter with b = [0, dx], a = [1, -a], in its order of
    operations) from their states zi (stages x 2 x 1), left at their states after the block."""
    n = tracks.shape[1]
    u = rng.standard_normal((2, n))
    na = -a
    for j in range(n):  # both tracks at each sample: two independent chains of the integrators' states in flight
        for t in range(2):
            w = u[t, j] * scale
            for q in range(zi.shape[0]):
                y = zi[q, t, 0] + 0.0 * w  # lfilter's z + b0 x, b0 = 0
                zi[q, t, 0] = w * dx - y * na
                w = y
            tracks[t, j] += w


def _draw_rings(gens, rows, need, blocks, n_noises, scale, stages, zi, pole, dx, rings, tracks):
    """The blocks of noise plants ``rows`` lack, drawn into their rings at once, each as its :class:`RoadStream
    <nss_gym.road.RoadStream>` in ring mode draws it (:func:`_noise_into`, bit for bit), the plants spread over the
    threads: plant i = rows[k] draws until its blocks[i] blocks hold track samples [0, need[k]), from generator
    gens[i] (a typed List of every plant's), with its n_noises[i] noises' scale[i] and stages[i] (integrators) and
    their states zi[i] (noise x stage x track x 1), pole[i] = road._leak_pole(dx[i]). Its blocks[i] and zi[i] are
    its stream's own (``RoadStream(state=...)``), so the stream goes on from where this leaves it. ``tracks``
    (threads x 2 x block): working space, a row a thread."""
    n_block = tracks.shape[2]
    r = rings.shape[2]
    n_threads = tracks.shape[0]
    per = (rows.shape[0] + n_threads - 1) // n_threads
    for t in prange(n_threads):  # a run of plants a thread, each with its own row of working space
        buf = tracks[t]
        for k in range(t * per, min((t + 1) * per, rows.shape[0])):
            i = rows[k]
            while blocks[i] * n_block < need[k]:
                for q in range(2):
                    for j in range(n_block):
                        buf[q, j] = 0.0
                for e in range(n_noises[i]):
                    _noise_into(gens[i], scale[i, e], zi[i, e, : stages[i, e]], pole[i], dx[i], buf)
                s0 = blocks[i] * n_block % r
                for q in range(2):
                    for j in range(n_block):
                        rings[i, q, (s0 + j) % r] = buf[q, j]
                blocks[i] += 1


def _generator_list(g, n):
    """A typed List of ``n`` references to numpy Generator ``g`` (the slots :func:`_draw_rings` reads; a plant's
    is set to its stream's generator by :func:`_set_generator`)."""
    out = List()
    for _ in range(n):
        out.append(g)
    return out


def _set_generator(gens, i, g):
    """Slot i of typed List ``gens`` set to numpy Generator ``g`` (from Python, ~12 us; the List's own item
    assignment from Python took 140-210 us, measured)."""
    gens[i] = g


def threads() -> int:
    """The threads numba's parallel loops use now (1 without numba): how many the parallel entry points split
    their plants' blocks between."""
    if not jit_enabled():
        return 1
    import numba

    return int(numba.get_num_threads())


def jit_enabled() -> bool:
    """numba is installed and not switched off (``NUMBA_DISABLE_JIT``, read as numba reads it, without importing it)."""
    if not HAVE_NUMBA:
        return False
    try:
        return int(os.environ.get("NUMBA_DISABLE_JIT", "0") or 0) == 0
    except ValueError:
        return True


#: what :func:`compiled` jits: helpers inlined, inner functions, and the entry points (name: (body, parallel))
_HELPERS = ("_expm1_reduced", "_log1p_near", "_ratio_near", "_tanh", "_conventional_force", "_guide_and_stops",
            "_seat_force_near", "_travel", "_command", "_observe", "_reward", "_fc", "_travel_all", "_map_rows",
            "_map_one", "_interp_ring", "_one_plant_stages", "_block_forces", "_floor_row")  # fmt: skip
#: compiled once and called (the seat force's: inlined at each of their calls, they made the compile minutes long)
_INNER = ("_seat_force", "_rk4_block", "_block_readings", "_env_block", "_idle_row", "_env_rows",
          "_env_check", "_split", "_unpack_constants", "_simulate_block", "_by_seat", "_padded",
          "_block_size", "_noise_into")  # fmt: skip
_ENTRY = {
    "env_step_serial": ("_env_step_serial", False),
    "env_step_parallel": ("_env_step_parallel", True),
    "env_rollout": ("_env_rollout", False),
    "simulate_serial": ("_simulate_serial", False),
    "simulate_parallel": ("_simulate_parallel", True),
    "fill_windows": ("_fill_windows", True),
    "draw_rings": ("_draw_rings", True),
    "generator_list": ("_generator_list", False),
    "set_generator": ("_set_generator", False),
}
_COMPILED: SimpleNamespace | None = None
#: why the kernel compiles without a disk cache, if it does (None: it caches)
CACHE_PROBLEM: str | None = None


def _jit_all(cache: bool) -> SimpleNamespace:
    import numba

    g = globals()
    python = g.setdefault("_PYTHON", {n: g[n] for n in (*_HELPERS, *_INNER, *(v[0] for v in _ENTRY.values()))})
    g["prange"] = numba.prange
    g["List"] = numba.typed.List
    # error_model "numpy": a float division by zero gives inf/nan instead of raising, so a division (1 / s, the
    # ramp's) leaves a loop over plants vectorisable; no divisor of the kernel is ever 0 (the same results)
    jit = functools.partial(numba.njit, cache=cache, error_model="numpy")
    for name in _HELPERS:  # inlined: ~2 % faster env step, measured
        g[name] = jit(inline="always")(python[name])
    for name in _INNER:
        g[name] = jit()(python[name])
    entries = SimpleNamespace(**{k: jit(parallel=par)(python[src]) for k, (src, par) in _ENTRY.items()})
    g["_env_step_serial"], g["_env_step_parallel"] = entries.env_step_serial, entries.env_step_parallel  # (rollout's)
    return entries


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
