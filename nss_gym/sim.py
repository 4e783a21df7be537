"""The batched plant: N independent cars, each with its own seat, passenger, road and PLA pressure.

State of each plant (16 values, SI): ``x = [q (7), z_p, q' (7), z_p']`` with
``q`` the car coordinates of :mod:`nss_gym.vehicle` and ``z_p`` the seat's
absolute displacement from static equilibrium (the 8th DOF of Eq 7). The seat
travel is ``z_s = z_p - z_b`` with z_b from Eq 9.

The seat force on the seat (upwards) is, per plant,

* NSS seat: ``-F_r(z_s, z_s')`` of Eq 11 (air spring + two PLAs, with damping
  and friction), at the plant's PLA pressure, with the air spring levelled for
  its passenger (the car's static equilibrium includes the passenger's weight);
* conventional seat: ``-(K z_s + C z_s')`` (§4: K = 5 kN/m, C = 1 kN s/m);

plus, on both (the seat structure they share), the guide's Coulomb friction of
:func:`nss_gym.isolator.guide_friction_force` and the end stops of
:func:`nss_gym.isolator.end_stop_force`.

Integration: classical RK4 at a fixed step (``fs_hz * substeps``; default
1 kHz). The road is sampled at ``fs_hz`` and taken as piecewise linear in time
between samples, so the wheel-input velocity is constant over a sample. The
step is one array call over all plants: no per-plant Python loops.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from functools import lru_cache

import numpy as np

from .isolator import check_mass, end_stop_force, guide_friction_force, levelling_pressure_pa, restoring_force
from .params import CarParams, ConventionalSeatParams, IsolatorParams, SeatMount, with_seat
from .vehicle import N_DOF, CarModel, build_car

N_STATE = 2 * (N_DOF + 1)
SEAT = N_DOF  # index of z_p
VEL = N_DOF + 1  # offset of the velocities

#: What the seat's sensors report, one row per plant: (name, unit, description). The edge of the model:
#: the env's observation and the agents' input, so travel is in mm and pressures in bar abs.
OBS_FIELDS = (
    ("zs_mm", "mm", "seat travel z_s from the LVDT, positive up"),
    ("zs_dot_m_s", "m/s", "seat travel rate"),
    ("seat_acc_m_s2", "m/s^2", "seat vertical acceleration"),
    ("floor_acc_m_s2", "m/s^2", "cabin-floor vertical acceleration under the seat"),
    ("pla_pressure_bar", "bar abs", "measured PLA pressure"),
    ("ps0_bar", "bar abs", "air-spring levelled pressure (what the levelling valve holds: tells the mass)"),
)


def sensor_observation(zs_m, zs_dot_m_s, seat_acc_m_s2, floor_acc_m_s2, pla_pressure_pa, ps0_pa) -> np.ndarray:
    """Stack the sensors' readings (N,) into observations (N x 6) in :data:`OBS_FIELDS` units."""
    return np.stack(
        [
            np.asarray(zs_m, dtype=float) * 1e3,
            np.asarray(zs_dot_m_s, dtype=float),
            np.asarray(seat_acc_m_s2, dtype=float),
            np.asarray(floor_acc_m_s2, dtype=float),
            np.asarray(pla_pressure_pa, dtype=float) / 1e5,
            np.asarray(ps0_pa, dtype=float) / 1e5,
        ],
        axis=1,
    )


#: RK4's stability bound on the real axis, |h lambda| <= 2.785 (with a little margin).
RK4_REAL_BOUND = 2.7


def friction_step_ratio(p) -> float:
    """h * (the regularised Coulomb laws' slope / mass) at the worst point of the supported range [-].

    Below v_f the guide's friction and the PLA seals' (projected by Eq 3) act as a damper of slope
    (F_g + 2 eps_2 (P_max - P_a) |z|/sqrt(L0^2 + z^2)) / v_f; with the lightest passenger and the PLAs at their
    rated pressure and the seat at its end stop, h times slope / m must stay inside RK4's stability bound.
    """
    iso = p.isolator
    lim, l0 = iso.end_stop.travel_limit_m, iso.geometry.joint_distance_m
    pla = 2.0 * iso.pla.friction_area_m2 * (iso.max_pla_pressure_pa - iso.ambient_pressure_pa) * lim / np.hypot(l0, lim)
    rate = (iso.guide_friction_n + pla) / (iso.friction_velocity_m_s * iso.mass_range_kg[0])
    return rate * p.dt_s / p.substeps


@dataclass(frozen=True)
class PlantParams:
    """Everything fixed across the plants of a batch."""

    isolator: IsolatorParams = field(default_factory=IsolatorParams)
    car: CarParams = field(default_factory=CarParams)
    mount: SeatMount = field(default_factory=SeatMount)
    conventional: ConventionalSeatParams = field(default_factory=ConventionalSeatParams)
    #: Road sample / output rate [Hz]. Chosen: 1 kHz, 10x the 100 Hz Wk band limit.
    fs_hz: float = 1000.0
    #: RK4 steps per road sample (the step is 1 / (fs_hz * substeps)).
    substeps: int = 1

    def __post_init__(self) -> None:
        if not (np.isfinite(self.fs_hz) and self.fs_hz >= 250.0):
            raise ValueError(f"fs_hz must be >= 250 Hz, got {self.fs_hz}")
        if not (isinstance(self.substeps, int) and 1 <= self.substeps <= 64):
            raise ValueError(f"substeps must be an integer within [1, 64], got {self.substeps!r}")
        ratio = friction_step_ratio(self)
        if ratio > RK4_REAL_BOUND:
            raise ValueError(
                f"isolator.friction_velocity_m_s = {self.isolator.friction_velocity_m_s:g} m/s is too small for the "
                f"{1e3 * self.dt_s / self.substeps:g} ms RK4 step: the Coulomb laws' slope gives h * rate = "
                f"{ratio:.2f} > {RK4_REAL_BOUND} (RK4's stability bound) for the lightest passenger: raise it"
            )

    @property
    def dt_s(self) -> float:
        return 1.0 / self.fs_hz


@dataclass(frozen=True)
class Batch:
    """Per-plant configuration, arrays of shape (N,)."""

    mass_kg: np.ndarray
    nss: np.ndarray  #: True: NSS seat; False: conventional seat
    ps0_pa: np.ndarray  #: levelled air-spring pressure [Pa abs] (NSS seats; informative for the others)
    #: Per-plant seat parameters (3 x N: eps_s [N/m], guide friction [N], eps_2 [m^2]; see
    #: :func:`nss_gym.params.with_seat`), as an ensemble's members set them; None: the isolator's own for all.
    seat: np.ndarray | None = None

    @property
    def n(self) -> int:
        return int(self.mass_kg.shape[0])


def make_batch(mass_kg, nss, params: PlantParams) -> Batch:
    """Validate masses [kg] and seat kinds (bool, broadcast) and level each air spring."""
    m = np.atleast_1d(np.asarray(mass_kg, dtype=float))
    for v in m:
        check_mass(v, params.isolator)
    kinds = np.broadcast_to(np.asarray(nss, dtype=bool), m.shape).copy()
    ps0 = np.array([levelling_pressure_pa(v, params.isolator) for v in m])
    return Batch(mass_kg=m, nss=kinds, ps0_pa=ps0)


@dataclass(frozen=True)
class Plant:
    """A batch with its assembled car (what :func:`step` needs)."""

    params: PlantParams
    batch: Batch
    car: CarModel


def make_plant(mass_kg, nss, params: PlantParams | None = None) -> Plant:
    p = params or PlantParams()
    return Plant(params=p, batch=make_batch(mass_kg, nss, p), car=build_car(p.car, p.mount))


def seat_travel(x: np.ndarray, car: CarModel) -> tuple[np.ndarray, np.ndarray]:
    """z_s = z_p - z_b and its rate [m, m/s] (Eq 9)."""
    jb = car.seat_row
    return x[:, SEAT] - x[:, :N_DOF] @ jb, x[:, VEL + SEAT] - x[:, VEL : VEL + N_DOF] @ jb


def seat_force(zs, zs_dot, p0_pa, plant: Plant) -> np.ndarray:
    """Force on the seat [N], upwards, per plant: its suspension plus the seat structure both seats share.

    Suspension: the NSS seat's air spring and PLAs (-F_r of Eq 11) or the conventional seat's K, C (§4).
    Structure, the same on both: the guide's Coulomb friction and the end stops. With per-plant seat
    parameters (``batch.seat``) each group of plants sharing them is evaluated with its own.
    """
    b, iso, conv = plant.batch, plant.params.isolator, plant.params.conventional
    if b.seat is None:
        return _seat_force(zs, zs_dot, p0_pa, b.ps0_pa, b.mass_kg, b.nss, iso, conv)
    if np.all(b.seat == b.seat[:, :1]):  # one parameter set for all (a nominal env core, say)
        return _seat_force(zs, zs_dot, p0_pa, b.ps0_pa, b.mass_kg, b.nss, _with_seat(iso, *b.seat[:, 0]), conv)
    p0 = np.broadcast_to(np.asarray(p0_pa, dtype=float), zs.shape)
    f = np.empty(zs.shape)
    groups, which = np.unique(b.seat.T, axis=0, return_inverse=True)
    for k, values in enumerate(groups):
        s = which.reshape(-1) == k
        iso_k = _with_seat(iso, *values)
        f[s] = _seat_force(zs[s], zs_dot[s], p0[s], b.ps0_pa[s], b.mass_kg[s], b.nss[s], iso_k, conv)
    return f


@lru_cache(maxsize=64)
def _with_seat(iso: IsolatorParams, damping, guide, friction_area) -> IsolatorParams:
    """:func:`nss_gym.params.with_seat`, remembered: the numpy step asks for the same few sets at every stage."""
    return with_seat(iso, float(damping), float(guide), float(friction_area))


def _seat_force(zs, zs_dot, p0_pa, ps0_pa, mass_kg, nss, iso: IsolatorParams, conv: ConventionalSeatParams):
    f_nss = -restoring_force(zs, zs_dot, p0_pa, ps0_pa, mass_kg, iso)
    f_conv = -(conv.stiffness_n_per_m * zs + conv.damping_n_s_per_m * zs_dot)
    return np.where(nss, f_nss, f_conv) + guide_friction_force(zs_dot, iso) + end_stop_force(zs, zs_dot, iso.end_stop)


def rows_times(x: np.ndarray, m: np.ndarray) -> np.ndarray:
    """x @ m.T (N x k) for a batch ``x`` (N x j), each row summed on its own: BLAS's matrix product rounds a row by
    where it lies in a small batch (seen with OpenBLAS on AVX2: rows of a 21-row batch differ in the last bit),
    and a plant's path must not depend on its neighbours (tests/test_sim.py). Of the row-wise forms tried
    (this, einsum), this one is nearest the compiled kernel."""
    return (x[:, None, :] * m[None]).sum(axis=2)


def derivatives(x, z0, z0_dot, p0_pa, plant: Plant):
    """dx/dt (N x 16) and the seat force (N,) for states ``x`` and wheel inputs (N x 4) [m, m/s]."""
    car = plant.car
    zs, zs_dot = seat_travel(x, car)
    f = seat_force(zs, zs_dot, p0_pa, plant)
    xdot = np.empty_like(x)
    xdot[:, :VEL] = x[:, VEL:]
    car_state = np.concatenate([x[:, :N_DOF], x[:, VEL : VEL + N_DOF]], axis=1)
    acc = (
        rows_times(car_state, car.a[N_DOF:])
        + rows_times(z0, car.b_disp[N_DOF:])
        + rows_times(z0_dot, car.b_vel[N_DOF:])
    )
    xdot[:, VEL : VEL + N_DOF] = acc + f[:, None] * car.b_seat[None, N_DOF:]
    xdot[:, VEL + SEAT] = f / plant.batch.mass_kg
    return xdot, f


def outputs(x, xdot, p0_pa, plant: Plant) -> dict:
    """Observables of each plant at state ``x`` with derivative ``xdot`` (see :data:`OBS_FIELDS`)."""
    zs, zs_dot = seat_travel(x, plant.car)
    lim = plant.params.isolator.end_stop.travel_limit_m
    return {
        "zs_m": zs,
        "zs_dot_m_s": zs_dot,
        "seat_acc_m_s2": xdot[:, VEL + SEAT],
        "floor_acc_m_s2": xdot[:, VEL : VEL + N_DOF] @ plant.car.seat_row,
        "pla_pressure_pa": np.broadcast_to(np.asarray(p0_pa, dtype=float), zs.shape),
        "ps0_pa": plant.batch.ps0_pa,
        "end_stop": np.abs(zs) > lim,
    }


def step(x, z0_k, z0_k1, p0_pa, plant: Plant):
    """Advance all plants by one road sample (1 / fs_hz) with RK4, the road linear in between.

    Returns (x_next, xdot at x) -- the derivative at the start is the first RK4
    stage, so observables at ``x`` cost nothing extra.
    """
    n_sub = plant.params.substeps
    h = plant.params.dt_s / n_sub
    z0_dot = (z0_k1 - z0_k) / plant.params.dt_s
    xdot0 = None
    for j in range(n_sub):
        za = z0_k + (z0_k1 - z0_k) * (j / n_sub)
        zm = z0_k + (z0_k1 - z0_k) * ((j + 0.5) / n_sub)
        zb = z0_k + (z0_k1 - z0_k) * ((j + 1.0) / n_sub)
        k1, _ = derivatives(x, za, z0_dot, p0_pa, plant)
        if xdot0 is None:
            xdot0 = k1
        k2, _ = derivatives(x + 0.5 * h * k1, zm, z0_dot, p0_pa, plant)
        k3, _ = derivatives(x + 0.5 * h * k2, zm, z0_dot, p0_pa, plant)
        k4, _ = derivatives(x + h * k3, zb, z0_dot, p0_pa, plant)
        x = x + (h / 6.0) * (k1 + 2.0 * k2 + 2.0 * k3 + k4)
    return x, xdot0


def initial_state(n: int) -> np.ndarray:
    """Static equilibrium on a level road: all zeros (coordinates are measured from it)."""
    return np.zeros((n, N_STATE))


def static_state(z0: np.ndarray, car: CarModel) -> np.ndarray:
    """Static equilibrium standing on wheel inputs ``z0`` (N x 4) [m]: K q = K_t P^T z0, seat at z_s = 0.

    The levelled seat exerts no force at z_s = 0, so the car's equilibrium is the seatless one.
    """
    q = np.linalg.solve(car.stiffness, car.road_disp @ np.asarray(z0, dtype=float).T).T
    x = np.zeros((q.shape[0], N_STATE))
    x[:, :N_DOF] = q
    x[:, SEAT] = q @ car.seat_row
    return x


def observation_array(out: dict) -> np.ndarray:
    """The outputs of :func:`outputs` as sensor observations (N x 6, :data:`OBS_FIELDS` units)."""
    return sensor_observation(
        out["zs_m"],
        out["zs_dot_m_s"],
        out["seat_acc_m_s2"],
        out["floor_acc_m_s2"],
        out["pla_pressure_pa"],
        out["ps0_pa"],
    )


RECORD = ("zs_m", "zs_dot_m_s", "seat_acc_m_s2", "floor_acc_m_s2", "end_stop")


def simulate(
    road: np.ndarray,
    p0_pa,
    plant: Plant,
    *,
    road_index: np.ndarray | None = None,
    controller=None,
    control_every: int = 20,
    x0: np.ndarray | None = None,
    progress=None,
    backend: str = "auto",
) -> dict:
    """Run all plants over their roads and return the recorded observables (N x T) and ``t_s`` (T,).

    ``road``: wheel inputs (T, 4) shared by all plants, or (R, T, 4) with
    ``road_index`` (N,) choosing each plant's road (default: plant i takes road i).
    ``p0_pa``: PLA pressure [Pa abs], scalar or (N,), held constant unless a
    ``controller`` is given: it is called every ``control_every`` samples with
    the observation dict of :func:`outputs` and returns the new pressures (N,).
    ``progress``, if given, is called with the number of samples done since its last call.
    ``backend``: at a constant pressure (no controller), "auto" runs the compiled twin of this loop
    (:func:`nss_gym.kernel.simulate_serial`, held equal to it by ``tests/test_kernel.py``) when numba is there;
    "numpy" always runs the loop below, the readable reference.
    """
    if backend not in ("auto", "numba", "numpy"):
        raise ValueError(f"backend must be 'auto', 'numba' or 'numpy', got {backend!r}")
    n = plant.batch.n
    road = np.asarray(road, dtype=float)
    if road.ndim == 2:
        road = road[None]
        road_index = np.zeros(n, dtype=int)
    if road_index is None:
        road_index = np.arange(n)
    road_index = np.asarray(road_index, dtype=int)
    if road.ndim != 3 or road.shape[-1] != 4 or road_index.shape != (n,) or road_index.max() >= road.shape[0]:
        raise ValueError(f"road must be (T, 4) or (R, T, 4) with a road_index of {n} plants, got {road.shape}")
    p0 = np.array(np.broadcast_to(np.asarray(p0_pa, dtype=float), (n,)))
    x = initial_state(n) if x0 is None else np.array(x0, dtype=float)
    n_t = road.shape[1]
    if backend == "numba" and plant.batch.seat is not None:
        raise ValueError(
            "backend='numba' simulates one seat parameter set per batch; per-plant seat parameters (batch.seat) "
            "run on backend='numpy' (or 'auto', which picks it)"
        )
    if controller is None and backend != "numpy" and plant.params.substeps == 1 and plant.batch.seat is None:
        from . import kernel

        if kernel.jit_enabled() or (backend == "numba" and kernel.HAVE_NUMBA):
            return _simulate_kernel(road, road_index, p0, x, plant, progress)
        if backend == "numba":
            raise ValueError("backend='numba' needs numba installed (pip install numba)")
    rec = {k: np.empty((n, n_t), dtype=bool if k == "end_stop" else float) for k in RECORD}
    rec["pla_pressure_pa"] = np.empty((n, n_t))
    z_next = road[road_index, 0]
    for k in range(n_t):
        z_k = z_next
        if k + 1 < n_t:
            z_next = road[road_index, k + 1]
            x_next, xdot = step(x, z_k, z_next, p0, plant)
        else:
            xdot, _ = derivatives(x, z_k, (z_k - road[road_index, k - 1]) * plant.params.fs_hz, p0, plant)
            x_next = x
        out = outputs(x, xdot, p0, plant)
        for key in RECORD:
            rec[key][:, k] = out[key]
        rec["pla_pressure_pa"][:, k] = p0
        if controller is not None and (k + 1) % control_every == 0:
            p0 = np.asarray(controller(out), dtype=float).reshape(n)
        x = x_next
        if progress is not None and (k + 1) % 1000 == 0:
            progress(1000)
    if progress is not None and n_t % 1000:
        progress(n_t % 1000)
    rec["t_s"] = np.arange(n_t) / plant.params.fs_hz
    rec["x_final"] = x
    return rec


def _simulate_kernel(road, road_index, p0, x, plant: Plant, progress) -> dict:
    from . import kernel

    n, n_t = plant.batch.n, road.shape[1]
    rec = {k: np.empty((n, n_t), dtype=bool if k == "end_stop" else float) for k in RECORD}
    packed = kernel.pack(plant)
    k = kernel.compiled()
    fn = k.simulate_parallel if n >= 2 else k.simulate_serial
    kernel.call(fn, x, np.ascontiguousarray(road), road_index, p0, kernel.threads(),
                np.asarray(plant.batch.ps0_pa, float), np.asarray(plant.batch.mass_kg, float),
                np.asarray(plant.batch.nss, bool), *packed, rec["zs_m"], rec["zs_dot_m_s"], rec["seat_acc_m_s2"],
                rec["floor_acc_m_s2"], rec["end_stop"])  # fmt: skip
    if progress is not None:
        progress(n_t)
    rec["pla_pressure_pa"] = np.repeat(p0[:, None], n_t, axis=1)
    rec["t_s"] = np.arange(n_t) / plant.params.fs_hz
    rec["x_final"] = x
    return rec


def simulate_reference(road: np.ndarray, p0_pa, plant: Plant, *, rtol: float = 1e-9, atol: float = 1e-12) -> dict:
    """The same plant integrated by ``scipy.integrate.solve_ivp`` (DOP853) at tight tolerance.

    A check on the fixed-step core, not a production path. The road (N x T x 4)
    is the same piecewise-linear input. Integrated one road sample at a time so
    the input's kinks fall on step boundaries. Records the seat acceleration and
    travel at the samples.
    """
    from scipy.integrate import solve_ivp

    n = plant.batch.n
    road = np.asarray(road, dtype=float)
    if road.ndim == 2:
        road = np.broadcast_to(road, (n, *road.shape))
    p0 = np.broadcast_to(np.asarray(p0_pa, dtype=float), (n,))
    fs = plant.params.fs_hz
    x = initial_state(n)
    n_t = road.shape[1]
    acc = np.empty((n, n_t))
    zs = np.empty((n, n_t))
    for k in range(n_t):
        k1 = min(k + 1, n_t - 1)
        z0_dot = (road[:, k1] - road[:, k1 - 1]) * fs

        def rhs(t, y, k=k, z0_dot=z0_dot):
            z0 = road[:, k] + z0_dot * t
            return derivatives(y.reshape(n, N_STATE), z0, z0_dot, p0, plant)[0].ravel()

        xdot, _ = derivatives(x, road[:, k], z0_dot, p0, plant)
        acc[:, k] = xdot[:, VEL + SEAT]
        zs[:, k] = seat_travel(x, plant.car)[0]
        if k + 1 < n_t:
            sol = solve_ivp(rhs, (0.0, 1.0 / fs), x.ravel(), method="DOP853", rtol=rtol, atol=atol)
            if not sol.success:
                raise RuntimeError(f"solve_ivp failed at sample {k}: {sol.message}")
            x = sol.y[:, -1].reshape(n, N_STATE)
    return {"seat_acc_m_s2": acc, "zs_m": zs, "t_s": np.arange(n_t) / fs}
