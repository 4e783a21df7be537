"""The isolated seat: restoring force and stiffness, levelling and optimum pressure (Eqs 10-15).

SI inside (m, Pa absolute, N); the public wrappers that take or return bar say
so in their names (``_bar``). Sign convention as in :mod:`nss_gym.pneumatics`:
``zs`` positive when the seat moves up relative to the floor.

Restoring force and stiffness
-----------------------------
Eq 10 is m z_p'' = -F^_s + F_NSS with F^_s = m g - F_s (Eq 1), so the
restoring force of Eq 11 is ``F_r = m g - F_s - F_NSS`` and the overall
stiffness is ``k_r = dF_r/dz_s = k_s - k_NSS`` with ``k_s = -dF_s/dz_s`` and
``k_NSS = dF_NSS/dz_s``. The paper's Eq 12 writes the air-spring part with the
opposite sign (+dF_s/dz_s, its first two terms); that is a sign slip -- its own
Eq 13 and Fig 4a use the positive spring stiffness k_s -- and we use -dF_s/dz_s.
The stiffness here is Eq 12 *at rest* (z_s_dot = 0), where its damping and
friction terms vanish and it equals Eq 13 with the full, nonlinear k_s.
Derivatives are exact: the elastic force laws are evaluated on Taylor jets
(:mod:`nss_gym._jet`), so there is one force definition for the simulator and
the analysis.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from functools import lru_cache

import numpy as np

from . import pneumatics as pn
from ._jet import Jet
from .params import BAR, AirSpringParams, EndStopParams, IsolatorParams

DEFAULT_PARAMS = IsolatorParams()


class OptimumNotConverged(RuntimeError):
    """Newton-Raphson for Eq 14 did not converge; the message carries the residuals."""


# --- input checks ---------------------------------------------------------------
def _params(params: IsolatorParams | None) -> IsolatorParams:
    if params is None:
        return DEFAULT_PARAMS
    if not isinstance(params, IsolatorParams):
        raise TypeError(f"params must be an IsolatorParams, got {type(params).__name__}")
    return params


def check_mass(mass_kg, params: IsolatorParams) -> float:
    """Validate a passenger mass [kg]; return it as a float."""
    lo, hi = params.mass_range_kg
    try:
        m = float(mass_kg)
    except (TypeError, ValueError):
        raise ValueError(f"mass_kg must be a number within [{lo:g}, {hi:g}] kg, got {mass_kg!r}") from None
    if not (math.isfinite(m) and lo <= m <= hi):
        raise ValueError(f"mass_kg must be within [{lo:g}, {hi:g}] kg (the supported range), got {mass_kg!r}")
    return m


def check_pla_pressure_pa(p0_pa, params: IsolatorParams) -> float:
    """Validate an absolute PLA pressure [Pa]: ambient <= P0 <= max_pla_pressure_pa."""
    lo, hi = params.ambient_pressure_pa, params.max_pla_pressure_pa
    try:
        p = float(p0_pa)
    except (TypeError, ValueError):
        raise ValueError(f"PLA pressure must be a number, got {p0_pa!r}") from None
    if not (math.isfinite(p) and lo <= p <= hi):
        raise ValueError(
            f"PLA pressure must be within [{lo / BAR:.5g}, {hi / BAR:.5g}] bar abs "
            f"(ambient .. rated), got {p / BAR if math.isfinite(p) else p!r} bar abs"
        )
    return p


def _check_travel(zs, params: IsolatorParams) -> np.ndarray:
    z = np.asarray(zs, dtype=float)
    if not np.all(np.isfinite(z)):
        raise ValueError("zs_m must be finite")
    # Beyond ~2.5x the travel limit the PLA leaves its stroke; the force law has no meaning there.
    zmax = 2.5 * params.end_stop.travel_limit_m
    if np.any(np.abs(z) > zmax):
        raise ValueError(f"zs_m must be within [-{zmax:g}, {zmax:g}] m, got max |zs| = {np.max(np.abs(z)):g} m")
    return z


# --- levelling (§3: the LVDT/PID loop that keeps the PLAs horizontal) ------------
def levelling_pressure_pa(mass_kg: float, params: IsolatorParams | None = None) -> float:
    """Air-spring pressure P_s0 [Pa abs] that holds ``mass_kg`` at z_s = 0.

    At z_s = 0 the PLAs are horizontal (F_NSS = 0, Eq 3), so Eq 1 at rest gives
    (P_s0 - P_a) A_s(0) = m g.
    """
    p = _params(params)
    m = check_mass(mass_kg, p)
    return p.ambient_pressure_pa + m * p.gravity_m_s2 / float(pn.air_spring_area(0.0, p.air_spring))


def static_pressure_bar(mass_kg: float, params: IsolatorParams | None = None) -> float:
    """Levelling air-spring pressure P_s0 [bar abs] for a passenger of ``mass_kg`` [kg]."""
    return levelling_pressure_pa(mass_kg, params) / BAR


# --- restoring force (Eq 11) and stiffness (Eqs 12-13) ---------------------------
def elastic_restoring_force(zs, p0_pa, ps0_pa, mass_kg, params: IsolatorParams):
    """Eq 11 at rest: F_r = m g - F_s - F_NSS [N], elastic terms only (jet-friendly)."""
    a, pla, l0 = params.air_spring, params.pla, params.geometry.joint_distance_m
    pa = params.ambient_pressure_pa
    f_s = pn.air_spring_elastic_force(zs, ps0_pa, pa, a)
    f_nss = pn.nss_force(zs, pn.pla_elastic_force(pn.pla_extension(zs, l0), p0_pa, pa, pla), l0)
    return mass_kg * params.gravity_m_s2 - f_s - f_nss


def guide_friction_force(zs_dot, params: IsolatorParams):
    """Coulomb friction of the seat guide on the seat [N], upwards positive: -F_g tanh(z_s_dot / v_f).

    Not in the paper: part of the seat's structure, on both seats (:func:`nss_gym.sim.seat_force`).
    """
    if params.guide_friction_n == 0.0:
        return 0.0 * np.asarray(zs_dot, dtype=float)
    return -params.guide_friction_n * pn.smooth_sign(zs_dot, params.friction_velocity_m_s)


def restoring_force(zs, zs_dot, p0_pa, ps0_pa, mass_kg, params: IsolatorParams):
    """Eq 11 in motion: F_r = m g - F_s - F_NSS [N], with the damping and friction of Eqs 2 and 4.

    The NSS suspension alone (air spring and PLAs); the seat guide's friction and the end stops, which both seats
    share, are added by :func:`nss_gym.sim.seat_force`.
    """
    a, pla, l0 = params.air_spring, params.pla, params.geometry.joint_distance_m
    pa, f = params.ambient_pressure_pa, params.damping_frequency_hz
    f_s = pn.air_spring_force(zs, zs_dot, ps0_pa, pa, a, f)
    d = pn.pla_extension(zs, l0)
    d_dot = pn.pla_extension_rate(zs, zs_dot, l0)
    sgn = pn.rod_velocity_sign(zs, zs_dot, params.friction_velocity_m_s)
    f_nss = pn.nss_force(zs, pn.pla_force(d, d_dot, sgn, p0_pa, pa, pla, f), l0)
    return mass_kg * params.gravity_m_s2 - f_s - f_nss


def end_stop_force(zs, zs_dot, es: EndStopParams):
    """Force of the travel limits on the seat [N], upwards positive.

    Zero within +-``travel_limit_m``; beyond it a spring-damper contact whose
    damping ramps in over ``damping_ramp_m`` of penetration (so the force is
    continuous at touch-down) and that can only push the seat back, never pull.
    """
    zs = np.asarray(zs, dtype=float)
    zs_dot = np.asarray(zs_dot, dtype=float)
    over = np.abs(zs) - es.travel_limit_m
    side = np.sign(zs)
    ramp = np.clip(over / es.damping_ramp_m, 0.0, 1.0)
    push = es.stiffness_n_per_m * over + es.damping_n_s_per_m * ramp * side * zs_dot  # along -side
    return np.where(over > 0.0, -side * np.maximum(push, 0.0), 0.0)


def stiffness_derivatives(zs, p0_pa, ps0_pa, params: IsolatorParams, order: int = 1) -> list[np.ndarray]:
    """[k_r, dk_r/dz_s, ..., d^order k_r/dz_s^order] at rest (Eqs 12-13), exact, in N/m, N/m^2, ..."""
    jet = elastic_restoring_force(Jet.variable(zs, order + 1), p0_pa, ps0_pa, 0.0, params)
    return [jet.derivative(k) for k in range(1, order + 2)]


def air_spring_stiffness(zs, ps0_pa, params: IsolatorParams) -> np.ndarray:
    """k_s = -dF_s/dz_s [N/m] of the air spring alone, at rest (Eq 13's k_s)."""
    jet = pn.air_spring_elastic_force(Jet.variable(zs, 1), ps0_pa, params.ambient_pressure_pa, params.air_spring)
    return -jet.derivative(1)


def nss_stiffness(zs, p0_pa, params: IsolatorParams) -> np.ndarray:
    """k_NSS = dF_NSS/dz_s [N/m] of the two PLAs, at rest (Eq 13: k_r = k_s - k_NSS)."""
    l0 = params.geometry.joint_distance_m
    z = Jet.variable(zs, 1)
    f_pla = pn.pla_elastic_force(pn.pla_extension(z, l0), p0_pa, params.ambient_pressure_pa, params.pla)
    return pn.nss_force(z, f_pla, l0).derivative(1)


def stiffness_per_pascal(zs, order: int, params: IsolatorParams) -> list[np.ndarray]:
    """d/dP0 of [k_r, dk_r/dz_s, ...]: F_NSS is affine in P0 (Eq 4), so this is exact.

    dF_NSS/dP0 is F_NSS evaluated with P0 = 1 Pa and P_a = 0; k_r = ... - dF_NSS/dz.
    """
    l0 = params.geometry.joint_distance_m
    z = Jet.variable(zs, order + 1)
    per_pa = pn.nss_force(z, pn.pla_elastic_force(pn.pla_extension(z, l0), 1.0, 0.0, params.pla), l0)
    return [-per_pa.derivative(k) for k in range(1, order + 2)]


def restoring_stiffness(zs_m, p0_bar: float, mass_kg: float, params: IsolatorParams | None = None) -> np.ndarray:
    """Overall stiffness k_r(z_s) [N/m] of the isolator at rest (Eq 12 with z_s_dot = 0, Eq 13).

    ``zs_m``: seat travel [m], scalar or array; ``p0_bar``: PLA pressure [bar abs];
    ``mass_kg``: passenger mass, which sets the levelled air-spring pressure.
    """
    p = _params(params)
    z = _check_travel(zs_m, p)
    p0 = check_pla_pressure_pa(float(p0_bar) * BAR, p)
    ps0 = levelling_pressure_pa(mass_kg, p)
    return stiffness_derivatives(z, p0, ps0, p, order=0)[0]


# --- the optimum (Eqs 14-15) -------------------------------------------------------
def seed_pressure_pa(ps0_pa, params: IsolatorParams):
    """Eq 15: P0_seed = k_s(0) L0 / (2 A) + P_a [Pa abs], the Newton seed at z_s = 0 (a float for a float P_s0,
    an array for an array)."""
    k_s0 = air_spring_stiffness(np.zeros_like(np.asarray(ps0_pa, dtype=float)), ps0_pa, params)
    seed = k_s0 * params.geometry.joint_distance_m / (2.0 * params.pla.piston_area_m2) + params.ambient_pressure_pa
    return float(seed) if np.ndim(seed) == 0 else seed


@dataclass(frozen=True)
class OptimumResult:
    """Solution of Eq 14 for one passenger mass. Pressures absolute."""

    mass_kg: float
    p0_bar: float  #: optimum PLA pressure P0_bar [bar abs]
    zs_mm: float  #: tangency point z_s_bar [mm]
    ps0_bar: float  #: levelled air-spring pressure P_s0 [bar abs]
    seed_p0_bar: float  #: Eq 15 seed [bar abs]
    iterations: int  #: Newton iterations from the seed
    natural_frequency_hz: float  #: air spring alone at z_s = 0: sqrt(k_s(0)/m) / (2 pi)
    residual_n_per_m: float  #: k_r at the solution [N/m]
    residual_slope_n_per_m2: float  #: dk_r/dz_s at the solution [N/m^2]

    @property
    def p0_pa(self) -> float:
        return self.p0_bar * BAR

    @property
    def zs_m(self) -> float:
        return self.zs_mm * 1e-3


def solve_optimum_pa(
    ps0_pa: float, params: IsolatorParams, *, max_iter: int = 50, tol_p_pa: float = 1e-6, tol_z_m: float = 1e-12
) -> tuple[float, float, int]:
    """Newton-Raphson on Eq 14 {k_r = 0, dk_r/dz_s = 0} from the Eq 15 seed (P0_seed, z_s = 0).

    Returns (P0 [Pa], z_s [m], iterations); raises :class:`OptimumNotConverged`. :func:`solve_optima_pa` for
    one levelled pressure (the same arithmetic, so the same numbers as in a batch).
    """
    tols = {"max_iter": max_iter, "tol_p_pa": tol_p_pa, "tol_z_m": tol_z_m}
    p0, z, it = solve_optima_pa(np.array([float(ps0_pa)]), params, **tols)
    return float(p0[0]), float(z[0]), int(it[0])


def solve_optima_pa(
    ps0_pa: np.ndarray, params: IsolatorParams, *, max_iter: int = 50, tol_p_pa: float = 1e-6, tol_z_m: float = 1e-12
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """:func:`solve_optimum_pa` for an array of levelled pressures at once (a batch of passengers: an env's
    resets), each element stopped as it converges, with its own steps: elementwise, what one alone would give.

    Exact Jacobian: d/dz_s from the jets, d/dP0 from the affinity of Eq 4 in P0; the 2 x 2 Newton step by
    Cramer's rule. Returns (P0 [Pa], z_s [m], iterations), arrays; raises :class:`OptimumNotConverged` naming the
    first element that failed.
    """
    ps0 = np.asarray(ps0_pa, dtype=float).reshape(-1)
    p0 = seed_pressure_pa(ps0, params)  # Eq 15, elementwise
    z = np.zeros_like(ps0)
    iters = np.zeros(ps0.size, dtype=int)
    todo = np.ones(ps0.size, dtype=bool)
    zlim = params.end_stop.travel_limit_m
    r = np.full((2, ps0.size), np.nan)
    for it in range(1, max_iter + 1):
        i = np.flatnonzero(todo)
        k, dk, d2k = stiffness_derivatives(z[i], p0[i], ps0[i], params, order=2)
        gk, gdk = stiffness_per_pascal(z[i], 1, params)
        r[:, i] = k, dk
        det = gk * d2k - dk * gdk  # of the Jacobian [[gk, dk], [gdk, d2k]]
        with np.errstate(divide="ignore", invalid="ignore"):
            step_p, step_z = (dk * dk - k * d2k) / det, (gdk * k - gk * dk) / det
        p0[i] += step_p
        z[i] += step_z
        ok = np.isfinite(p0[i]) & np.isfinite(z[i]) & (np.abs(z[i]) <= zlim) & (p0[i] > params.ambient_pressure_pa)
        if not ok.all():
            it_failed, bad = it, i[~ok][0]
            break
        done = (np.abs(step_p) <= tol_p_pa) & (np.abs(step_z) <= tol_z_m)
        iters[i[done]] = it
        todo[i[done]] = False
        if not todo.any():
            return p0, z, iters
    else:
        it_failed, bad = max_iter, np.flatnonzero(todo)[0]
    raise OptimumNotConverged(
        f"Newton-Raphson on Eq 14 did not converge from the Eq 15 seed (P_s0 = {ps0[bad] / BAR:.4f} bar abs): "
        f"last P0 = {p0[bad] / BAR:.6g} bar abs, z_s = {z[bad] * 1e3:.6g} mm, residuals k_r = {r[0, bad]:.3g} N/m, "
        f"dk_r/dz_s = {r[1, bad]:.3g} N/m^2 after {it_failed} iterations"
    )


def optimum_pressure(mass_kg: float, params: IsolatorParams | None = None) -> OptimumResult:
    """Optimum PLA pressure for a passenger of ``mass_kg`` [kg] (Eqs 14-15).

    The air spring is levelled for the mass (P_s0), then Newton-Raphson from the
    Eq 15 seed finds the PLA pressure at which the overall stiffness k_r(z_s)
    touches zero tangentially at z_s_bar (zero and a minimum). 75 kg -> 5.93 bar
    abs at 5.39 mm (§3). Raises ValueError for a mass outside the supported
    range and :class:`OptimumNotConverged` (with residuals) if Newton fails.
    """
    p = _params(params)
    m = check_mass(mass_kg, p)
    ps0 = levelling_pressure_pa(m, p)
    p0, z, it = solve_optimum_pa(ps0, p)
    check_rated(m, p0, p)
    k, dk = (float(v) for v in stiffness_derivatives(z, p0, ps0, p, order=1))
    k_s0 = float(air_spring_stiffness(0.0, ps0, p))
    return OptimumResult(
        mass_kg=m,
        p0_bar=float(p0) / BAR,
        zs_mm=float(z) * 1e3,
        ps0_bar=ps0 / BAR,
        seed_p0_bar=seed_pressure_pa(ps0, p) / BAR,
        iterations=it,
        natural_frequency_hz=math.sqrt(k_s0 / m) / (2.0 * math.pi),
        residual_n_per_m=k,
        residual_slope_n_per_m2=dk,
    )


@lru_cache(maxsize=4096)
def optimum_pressure_pa(mass_kg: float, params: IsolatorParams | None = None) -> float:
    """:func:`optimum_pressure` [Pa abs] alone, cached per (mass, params): for controllers and env resets."""
    return optimum_pressure(float(mass_kg), params).p0_pa


def optimum_pressures_pa(masses_kg, params: IsolatorParams | None = None) -> np.ndarray:
    """:func:`optimum_pressure_pa` [Pa abs] for an array of passenger masses [kg] in one batched Newton solve
    (:func:`solve_optima_pa`; each element as the single solve gives it): for an env's resets."""
    p = _params(params)
    ms = [check_mass(m, p) for m in np.asarray(masses_kg, dtype=object).reshape(-1)]
    p0 = solve_optima_pa(np.array([levelling_pressure_pa(m, p) for m in ms]), p)[0]
    for m, p0_m in zip(ms, p0, strict=True):
        check_rated(m, float(p0_m), p)
    return p0


def check_rated(mass_kg: float, p0_pa: float, params: IsolatorParams) -> None:
    """ValueError if the optimum PLA pressure ``p0_pa`` [Pa abs] for ``mass_kg`` is above the PLAs' rating."""
    if p0_pa > params.max_pla_pressure_pa:
        raise ValueError(
            f"the optimum PLA pressure for {mass_kg:g} kg is {p0_pa / BAR:.3f} bar abs, above the rated "
            f"{params.max_pla_pressure_pa / BAR:g} bar abs: narrow mass_range_kg or raise max_pla_pressure_pa"
        )


# --- calibration of the air-spring curve to the paper's optimum --------------------
def calibrate_air_spring(
    params: IsolatorParams | None = None,
    *,
    mass_kg: float = 75.0,
    ps0_bar: float = 3.77,
    p0_bar: float = 5.93,
    zs_mm: float = 5.39,
) -> AirSpringParams:
    """Fit A_s0, a1 and V_s0 so that ``mass_kg`` levels at ``ps0_bar`` and its optimum is (``p0_bar``, ``zs_mm``).

    Defaults are the paper's §3 numbers. ``a2``, ``n_s`` and eps_s are kept from
    ``params.air_spring``. A_s0 follows from the levelling in closed form; (a1, V_s0)
    solve Eq 14 at the given optimum by Newton's method (scipy ``root``, hybr).
    """
    from scipy.optimize import root

    p = _params(params)
    a0 = mass_kg * p.gravity_m_s2 / (ps0_bar * BAR - p.ambient_pressure_pa)
    ps0, p0, z = ps0_bar * BAR, p0_bar * BAR, zs_mm * 1e-3

    def spring(x):
        return replace(p.air_spring, area_m2=a0, area_slope_per_m=x[0], volume_m3=x[1] * 1e-3)

    def residual(x):
        if x[1] <= 0:
            return [1e6, 1e6]
        q = replace(p, air_spring=spring(x))
        k, dk = stiffness_derivatives(z, p0, ps0, q, order=1)
        return [float(k) / 1e3, float(dk) / 1e6]  # kN/m, kN/m per mm

    sol = root(residual, x0=[0.0, 0.35], method="hybr", options={"xtol": 1e-13})
    # Judge by the residual (1e-9 kN/m = 1 uN/m), not by the step test, which can stop at round-off.
    if not np.all(np.abs(sol.fun) < 1e-9):
        raise RuntimeError(f"air-spring calibration failed: {sol.message} (residual {sol.fun})")
    return spring([float(v) for v in sol.x])


# --- free vibration of the isolated seat (Fig 5) ------------------------------------
@dataclass(frozen=True)
class FreeVibration:
    """Free response of the isolated seat on a fixed floor (Fig 5)."""

    p0_bar: float
    mass_kg: float
    t_s: np.ndarray  #: time [s]
    zs_m: np.ndarray  #: seat travel [m]
    zs_dot_m_s: np.ndarray  #: seat velocity [m/s]
    end_stop_contact: bool  #: whether |z_s| exceeded the travel limit


def free_vibration(
    p0_bar: float,
    mass_kg: float,
    *,
    zs0_m: float = 0.025,
    duration_s: float = 4.0,
    fs_hz: float = 500.0,
    params: IsolatorParams | None = None,
) -> FreeVibration:
    """Release the seat from ``zs0_m`` at rest and integrate Eq 10 with damping, friction and end stops.

    The floor is fixed (z_b = 0), as in the paper's Fig 5. Integrated by scipy's
    LSODA at rtol 1e-8 and sampled at ``fs_hz``.
    """
    from scipy.integrate import solve_ivp

    p = _params(params)
    m = check_mass(mass_kg, p)
    p0 = check_pla_pressure_pa(float(p0_bar) * BAR, p)
    if not (math.isfinite(zs0_m) and abs(zs0_m) <= p.end_stop.travel_limit_m):
        raise ValueError(f"zs0_m must be within +-{p.end_stop.travel_limit_m} m, got {zs0_m!r}")
    if not (math.isfinite(duration_s) and 0 < duration_s <= 600):
        raise ValueError(f"duration_s must be within (0, 600] s, got {duration_s!r}")
    ps0 = levelling_pressure_pa(m, p)

    def rhs(_t, y):
        z, v = y
        f = -restoring_force(z, v, p0, ps0, m, p) + guide_friction_force(v, p) + end_stop_force(z, v, p.end_stop)
        return [v, float(f) / m]

    t = np.arange(0.0, duration_s + 0.5 / fs_hz, 1.0 / fs_hz)
    sol = solve_ivp(rhs, (0.0, t[-1]), [zs0_m, 0.0], method="LSODA", t_eval=t, rtol=1e-8, atol=1e-11, max_step=0.01)
    if not sol.success:
        raise RuntimeError(f"free-vibration integration failed: {sol.message}")
    z = sol.y[0]
    return FreeVibration(
        p0_bar=p0 / BAR,
        mass_kg=m,
        t_s=sol.t,
        zs_m=z,
        zs_dot_m_s=sol.y[1],
        end_stop_contact=bool(np.any(np.abs(z) > p.end_stop.travel_limit_m)),
    )


def equilibria(p0_bar: float, mass_kg: float, params: IsolatorParams | None = None) -> list[tuple[float, bool]]:
    """Static equilibria of the isolated seat within the end stops' reach.

    Roots of the elastic net force -F_r(z_s) + F_stop(z_s) = 0, as (z_s [m], stable)
    with stable meaning a positive net stiffness there.
    """
    from scipy.optimize import brentq

    p = _params(params)
    m = check_mass(mass_kg, p)
    p0 = check_pla_pressure_pa(float(p0_bar) * BAR, p)
    ps0 = levelling_pressure_pa(m, p)
    lim = p.end_stop.travel_limit_m

    def net(z):
        return float(-elastic_restoring_force(z, p0, ps0, m, p) + end_stop_force(z, 0.0, p.end_stop))

    grid = np.linspace(-1.5 * lim, 1.5 * lim, 3001)
    vals = np.array([net(z) for z in grid])
    roots: list[tuple[float, bool]] = []
    for i in range(len(grid) - 1):
        if vals[i] == 0.0:
            z0 = grid[i]
        elif vals[i] * vals[i + 1] < 0:
            z0 = brentq(net, grid[i], grid[i + 1], xtol=1e-12)
        else:
            continue
        h = 1e-6
        stable = (net(z0 + h) - net(z0 - h)) / (2 * h) < 0
        roots.append((float(z0), bool(stable)))
    return roots
