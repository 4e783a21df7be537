"""The env core's compiled step and constant-pressure simulation as they were before the structure-of-arrays
rewrite (nss_gym/kernel.py at 0dcc8fb: one plant at a time), kept only so that ``benchmarks/bench.py`` can time the
two in one run and compare their numbers. Not used by the package. It reads the new kernel's layouts and
``env_constants`` (the trailing thread count unread) and ``pack``'s arrays; :func:`compiled` jits its entry points
(``env_step_serial``, ``env_step_parallel``, ``simulate_serial``, ``simulate_parallel``) in every process, with no disk
cache: numba keys a cached function by its own file alone, so a cache of this one would keep the helpers and layout
sizes of a kernel.py that has changed since (a new ``CFG_FIELDS`` entry once made the cached old kernel read every
constant after it one place off).
"""

from __future__ import annotations

import math
from types import SimpleNamespace

import numpy as np

from nss_gym.kernel import (  # the layouts, which the old kernel shares with the new
    C_FAILURE,
    C_MAX_STEPS,
    CFG_FIELDS,
    N_SEAT,
    N_W,
    OUT_AW,
    OUT_COMMAND,
    OUT_PRESSURE,
    OUT_ZS,
    P_ALPHA,
    P_AREF,
    P_AW,
    P_BASE,
    P_EPS_2,
    P_EPS_S,
    P_GUIDE,
    P_MASS,
    P_NSS,
    P_PRESSURE,
    P_PS0,
    ROW_FLOOR,
    _command,
    _env_check,
    _observe,
    _reward,
    _travel,
)
from nss_gym.kernel import compiled as _NEW_COMPILED  # (bound now: a caller may swap kernel.compiled for ours)

prange = range  #: numba.prange once compiled() has run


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


_HELPERS = ("_seat_force",)
_INNER = ("_force_coefficients", "_rk4_sample", "_readings", "_env_plant", "_env_row", "_unpack_constants",
          "_simulate_plant")  # fmt: skip
#: the new kernel's helpers, unchanged since (imported above; compiled() swaps in their compiled versions)
_SHARED = ("_travel", "_command", "_observe", "_reward", "_env_check")
_ENTRY = {"env_step_serial": False, "env_step_parallel": True, "simulate_serial": False, "simulate_parallel": True}
_COMPILED: SimpleNamespace | None = None


def compiled() -> SimpleNamespace:
    """The old kernel's entry points, jitted on the first call (helpers inlined, as the kernel did then)."""
    global _COMPILED, prange
    if _COMPILED is None:
        import numba

        from nss_gym import kernel

        _NEW_COMPILED()  # the new kernel's helpers compiled
        g = globals()
        g.update({name: getattr(kernel, name) for name in _SHARED})
        prange = numba.prange
        for name in _HELPERS:
            g[name] = numba.njit(inline="always")(g[name])
        for name in _INNER:
            g[name] = numba.njit(g[name])
        _COMPILED = SimpleNamespace(**{k: numba.njit(parallel=par)(g["_" + k]) for k, par in _ENTRY.items()})
    return _COMPILED
