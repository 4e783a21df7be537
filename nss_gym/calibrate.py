"""Fit the parameters the paper leaves out to its Tables 2 and 3, on roads eval.py does not use, and cross-validate.

    python -m nss_gym.calibrate                      # the fit, its in-sample residual per cell (~2-3 min on 2 cores)
    python -m nss_gym.calibrate --cv --json fit.json # + leave-one-table-out and leave-one-mass-out (4.5 min, 0.8 GB)

What is fitted (``n_fitted`` = 8 numbers and one discrete choice, against 42 targets: Table 2's 12 and Table 3's
9 conventional levels, and their 21 % changes):

1. **Bump reading and seat position** (1 number): Eq 17 taken literally (a hump of length L/2) or as a bump of
   length L, and r_bx within a driver's range, by bounded scalar minimisation of the conventional seat's peak
   errors against Table 3's passive column. The bump is deterministic: no road seeds.
2. **Road amplitude per class** (4 numbers): ISO 8608 admits a factor 2 either side of each class mean
   G_d(n0). The conventional seat's Wk rms scales as sqrt(scale) but for its guide friction, so the scale that
   fits Table 2's passive column (least squares in log over the three masses) is found by a fixed-point
   iteration, clipped to [0.5, 2]. It depends on the guide friction, so it is redone inside step 3.
3. **Seat** (3 numbers, :data:`NSS_FIT`): eps_s (the NSS seat's viscous damping), the guide friction (on both
   seats) and the PLA seal friction eps_2, by ``scipy.optimize.least_squares`` on the % changes (in points) of
   the cells the fit is given, within physical bounds.

The fit runs the study on the calibration roads (``--seed-base``, default :data:`CALIBRATION_SEED_BASE`), never
on eval.py's default base, with fixed seeds (common random numbers, so the objective is deterministic). Its
residuals are in-sample; eval.py's are predictions on other roads. ``--cv`` refits step 3 on part of the
targets and reports the error on the part it did not see: Table 3's changes from a fit on Table 2's alone and
the reverse, and each mass's cells from a fit on the other two masses'. In those folds the held-out table's
conventional levels still set the road scales and r_bx (steps 1-2): they fix the excitation, not the seats.
"""

from __future__ import annotations

import argparse
import math
import sys
import time
from dataclasses import replace

import numpy as np

from . import road, study
from .params import IsolatorParams, seat_values, with_seat
from .sim import PlantParams

#: Road seed base of the calibration (eval.py's default, 2020, is never used to fit).
CALIBRATION_SEED_BASE = 1
#: The NSS-seat and seat-structure parameters fitted in step 3: name, bounds, unit, where the bounds come from.
NSS_FIT = (
    (
        "air_spring.structural_damping_n_per_m",
        (1068.0, 16022.0),
        "N/m",
        "c_s = eps_s / (2 pi f) within [100, 1500] N s/m: from a bare bellows' hysteresis (loss factor ~0.1) "
        "to 1.5x the conventional seat's optimised damper (C = 1 kN s/m, §4)",
    ),
    (
        "guide_friction_n",
        (0.0, 25.0),
        "N",
        "<= 4% of a 60 kg passenger's weight (both seats); also what the 1 kHz RK4 step resolves at v_f = 1 mm/s "
        "(sim.friction_step_ratio)",
    ),
    ("pla.friction_area_m2", (0.0, 1.8e-4), "m^2", "seal friction <= 10% of the PLA's force A (P0 - P_a)"),
)
SEAT_X_RANGE_M = (-0.41, 0.09)  #: r_bx of a driver 1.0-1.5 m behind the front axle (W_f = 1.087 m)
THETA0 = (6000.0, 15.0, 1.0e-4)  #: step 3's start when no previous fit is given


def _constant(p: IsolatorParams):
    from agents import controller_factory, get_policy

    return controller_factory(get_policy("passive-optimum", p))


def with_nss(iso: IsolatorParams, theta) -> IsolatorParams:
    """``iso`` with the step-3 parameters set to ``theta`` (order of :data:`NSS_FIT`)."""
    return with_seat(iso, *theta)


def theta_of(iso: IsolatorParams) -> np.ndarray:
    """The step-3 parameters of ``iso`` (order of :data:`NSS_FIT`)."""
    return np.array(seat_values(iso))


def paper_column(table: dict, keys, col: int) -> np.ndarray:
    return np.array([table[k][col] for k in keys])


KEYS2 = [(c, int(m)) for c in "ABCD" for m in study.MASSES_KG]  #: Table 2's cells, in the study's order
KEYS3 = [(int(v), int(m)) for v in study.BUMP_SPEEDS_KMH for m in study.MASSES_KG]  #: Table 3's cells


def bump_passive_errors(params: PlantParams, cfg: study.StudyConfig) -> np.ndarray:
    """Conventional-seat bump peaks' % errors against Table 3's passive column."""
    b = study.run_bump_study(_constant(params.isolator), cfg, params, seats=("conventional",))
    return 100 * (b["peak"] / paper_column(study.PAPER_TABLE3, KEYS3, 0) - 1)


def choose_bump_form_and_seat_x(params: PlantParams, cfg: study.StudyConfig) -> tuple[str, float, dict]:
    """Step 1: per bump reading, the r_bx [m] that fits Table 3's passive peaks; the better reading wins."""
    from scipy.optimize import minimize_scalar

    fits = {}
    for form in road.BUMP_FORMS:
        c = replace(cfg, bump_form=form)

        def cost(x, c=c):
            p = replace(params, mount=replace(params.mount, x_m=float(x)))
            return float(np.sqrt(np.mean(bump_passive_errors(p, c) ** 2)))

        res = minimize_scalar(cost, bounds=SEAT_X_RANGE_M, method="bounded", options={"xatol": 2e-3})
        p = replace(params, mount=replace(params.mount, x_m=float(res.x)))
        fits[form] = (float(res.x), bump_passive_errors(p, c))
    best = min(fits, key=lambda f: float(np.sqrt(np.mean(fits[f][1] ** 2))))
    return best, fits[best][0], fits


def _cell_means(r: dict, values: np.ndarray) -> np.ndarray:
    """Mean over seeds of per-row ``values`` for each Table 2 cell (KEYS2 order)."""
    return np.array([np.mean(values[(r["class"] == c) & (r["mass_kg"] == m)]) for c, m in KEYS2])


def fit_road_scales(
    params: PlantParams,
    cfg: study.StudyConfig,
    target: dict | None = None,
    *,
    start: dict | None = None,
    tol: float = 1e-4,
    max_iter: int = 8,
) -> dict:
    """Step 2: the ISO 8608 scale per class that fits Table 2's passive rms, clipped to [0.5, 2].

    A fixed-point iteration s <- s (target / ours)^2 (geometric mean over the masses) from ``start`` (1 by
    default), exact in one step for a linear seat; with the guide's friction it converges to ``tol`` (relative)
    in a few. ``target``: {(class, mass): (passive rms, ...)}, Table 2 by default.
    """
    target = study.PAPER_TABLE2 if target is None else target
    scales = dict(start) if start is not None else dict.fromkeys("ABCD", 1.0)
    for _ in range(max_iter):
        r = study.run_road_study(
            _constant(params.isolator), replace(cfg, road_scale=scales), params, seats=("conventional",)
        )
        new = {}
        for c in "ABCD":
            sel = r["class"] == c
            keys = [(c, int(m)) for m in r["mass_kg"][sel]]
            ratio = paper_column(target, keys, 0) / r["rms"][sel]
            new[c] = float(np.clip(scales[c] * np.exp(2 * np.mean(np.log(ratio))), 0.5, 2.0))
        change = max(abs(new[c] / scales[c] - 1) for c in "ABCD")
        scales = new
        if change < tol:
            break
    return scales


class Objective:
    """The study as a function of the step-3 parameters: every cell's % change, levels and end-stop contacts.

    The conventional seat depends on theta only through the guide friction, so its runs (and the road scales
    fitted to them) are cached by that value; a new value's scales start from the nearest cached value's. The
    cache keeps each run's per-plant figures, not its time traces (:data:`TRACE_KEYS`): least squares tries a
    new guide friction at every step and Jacobian column, and with the traces ``--cv`` grew past 10 GB.
    """

    #: a study's time-series entries (study.run_road_study / run_bump_study), left out of the cache
    TRACE_KEYS = ("out", "aw", "roads")

    def __init__(self, params: PlantParams, cfg: study.StudyConfig, verbose: bool = True):
        self.params, self.cfg, self.verbose = params, cfg, verbose
        self._conv: dict[float, tuple] = {}
        self.n_eval = 0

    def _conventional_runs(self, guide_n: float, scales: dict) -> tuple[dict, dict]:
        iso = replace(self.params.isolator, guide_friction_n=guide_n)
        p = replace(self.params, isolator=iso)
        cfg = replace(self.cfg, road_scale=scales)
        return (study.run_road_study(_constant(iso), cfg, p, seats=("conventional",)),
                study.run_bump_study(_constant(iso), cfg, p, seats=("conventional",)))  # fmt: skip

    def conventional(self, guide_n: float, traces: bool = False) -> tuple[dict, dict, dict]:
        """(road scales, conventional road study, conventional bump study) with guide friction ``guide_n``; the
        studies' time traces too only with ``traces`` (run again: the roads are the same, so are the runs)."""
        if guide_n not in self._conv:
            p = replace(self.params, isolator=replace(self.params.isolator, guide_friction_n=guide_n))
            near = min(self._conv, key=lambda g: abs(g - guide_n), default=None)
            scales = fit_road_scales(p, self.cfg, start=None if near is None else self._conv[near][0])
            r, b = self._conventional_runs(guide_n, scales)
            slim = [{k: v for k, v in x.items() if k not in self.TRACE_KEYS} for x in (r, b)]
            self._conv[guide_n] = (scales, *slim)
            if traces:
                return scales, r, b
        if traces:
            scales = self._conv[guide_n][0]
            return (scales, *self._conventional_runs(guide_n, scales))
        return self._conv[guide_n]

    def evaluate(self, theta, *, keep_runs: bool = False) -> dict:
        """Per cell (KEYS2, KEYS3): % changes, conventional levels, NSS end-stop contacts; the road scales."""
        theta = np.asarray(theta, dtype=float)
        scales, conv_r, conv_b = self.conventional(float(theta[1]), traces=keep_runs)
        iso = with_nss(self.params.isolator, theta)
        p = replace(self.params, isolator=iso)
        cfg = replace(self.cfg, road_scale=scales)
        r = study.run_road_study(_constant(iso), cfg, p, seats=("nss",))
        b = study.run_bump_study(_constant(iso), cfg, p, seats=("nss",))
        out = {
            "scales": scales,
            "ch2": _cell_means(r, 100 * (r["rms"] / conv_r["rms"] - 1)),  # each seed against its own road
            "ch3": 100 * (b["peak"] / conv_b["peak"] - 1),
            "conv2": _cell_means(conv_r, conv_r["rms"]),
            "conv3": conv_b["peak"],
            "hits2": np.array(
                [int(np.sum(r["end_stop_hits"][(r["class"] == c) & (r["mass_kg"] == m)])) for c, m in KEYS2]
            ),
            "hits3": b["end_stop_hits"].astype(int),
        }
        if keep_runs:
            out["nss_road"], out["conv_road"] = r, conv_r
        return out

    def residuals(self, theta, use2: np.ndarray, use3: np.ndarray) -> np.ndarray:
        """Points off the paper's % change on the cells the fit is given (boolean masks over KEYS2, KEYS3)."""
        t0 = time.perf_counter()
        e = self.evaluate(theta)
        res = np.concatenate(
            [
                (e["ch2"] - paper_column(study.PAPER_TABLE2, KEYS2, 2))[use2],
                (e["ch3"] - paper_column(study.PAPER_TABLE3, KEYS3, 2))[use3],
            ]
        )
        self.n_eval += 1
        if self.verbose:
            print(
                f"  eval {self.n_eval:3d}: theta = {np.array2string(np.asarray(theta), precision=4)}  "
                f"rms residual {np.sqrt(np.mean(res**2)):6.2f} points  ({time.perf_counter() - t0:.1f} s)",
                flush=True,
            )
        return res


def fit_seat(obj: Objective, theta0, use2=None, use3=None, max_nfev: int = 20):
    """Step 3 on the cells of ``use2``/``use3`` (all by default), from ``theta0`` (clipped into the bounds)."""
    from scipy.optimize import least_squares

    use2 = np.ones(len(KEYS2), dtype=bool) if use2 is None else np.asarray(use2, dtype=bool)
    use3 = np.ones(len(KEYS3), dtype=bool) if use3 is None else np.asarray(use3, dtype=bool)
    lo = np.array([b[0] for _, b, *_ in NSS_FIT])
    hi = np.array([b[1] for _, b, *_ in NSS_FIT])
    scale = np.array([1000.0, 5.0, 2e-5])
    return least_squares(
        obj.residuals,
        np.clip(np.asarray(theta0, dtype=float), lo, hi),
        args=(use2, use3),
        bounds=(lo, hi),
        x_scale=scale,
        diff_step=0.05,
        max_nfev=max_nfev,
    )


def errors(e: dict, use2=None, use3=None) -> dict:
    """Mean and max |points off the paper's % change| per table, over the cells selected (all by default)."""
    d2 = np.abs(e["ch2"] - paper_column(study.PAPER_TABLE2, KEYS2, 2))
    d3 = np.abs(e["ch3"] - paper_column(study.PAPER_TABLE3, KEYS3, 2))
    s2 = slice(None) if use2 is None else np.asarray(use2, dtype=bool)
    s3 = slice(None) if use3 is None else np.asarray(use3, dtype=bool)
    return {
        "t2": {"mean_pp": float(d2[s2].mean()), "max_pp": float(d2[s2].max())},
        "t3": {"mean_pp": float(d3[s3].mean()), "max_pp": float(d3[s3].max())},
    }


def residual_rows(e: dict) -> tuple[list[dict], list[dict]]:
    """One row per cell of each table: our conventional level and % change beside the paper's."""
    out = []
    for keys, table, conv, ch, hits in (
        (KEYS2, study.PAPER_TABLE2, e["conv2"], e["ch2"], e["hits2"]),
        (KEYS3, study.PAPER_TABLE3, e["conv3"], e["ch3"], e["hits3"]),
    ):
        rows = []
        for k, ours, c, h in zip(keys, conv, ch, hits, strict=True):
            pas, _, pch = table[k]
            rows.append(
                {
                    "cell": list(k),
                    "conventional": float(ours),
                    "conventional_err_pct": float(100 * (ours / pas - 1)),
                    "change_pct": float(c),
                    "paper_change_pct": pch,
                    "points_off": float(c - pch),
                    "end_stop_hits": int(h),
                }
            )
        out.append(rows)
    return out[0], out[1]


def print_rows(rows2: list[dict], rows3: list[dict], title: str) -> None:
    print(f"\n{title}")
    for name, rows, keys, table, label in (
        ("Table 2 (Wk rms, m/s^2)", rows2, KEYS2, study.PAPER_TABLE2, "{0} {1:3d} kg"),
        ("Table 3 (peak, m/s^2)", rows3, KEYS3, study.PAPER_TABLE3, "{0} km/h {1:3d} kg"),
    ):
        print(f"  {name}: cell, conventional ours/paper [% off], NSS change ours/paper [points], hits")
        for r, k in zip(rows, keys, strict=True):
            level = f"{r['conventional']:.3f}/{table[k][0]:.3f} [{r['conventional_err_pct']:+5.1f}%]"
            change = f"{r['change_pct']:+6.1f}/{r['paper_change_pct']:+6.1f} [{r['points_off']:+5.1f}]"
            print(f"    {label.format(*k)}  {level}  {change}  {r['end_stop_hits']}")


def velocity_report(e: dict, params: PlantParams, cfg: study.StudyConfig) -> dict:
    """Per road class, the NSS and conventional seats' travel-rate distribution against the friction width v_f:
    rms seat rate [mm/s], share of samples with |z_s'| < v_f, rms PLA rod rate [mm/s] (Eq 5)."""
    vf = params.isolator.friction_velocity_m_s
    l0 = params.isolator.geometry.joint_distance_m
    k0 = round(cfg.discard_s * params.fs_hz)
    rep = {}
    for seat, r in (("nss", e["nss_road"]), ("conventional", e["conv_road"])):
        for c in "ABCD":
            sel = r["class"] == c
            v = r["out"]["zs_dot_m_s"][sel, k0:]
            z = r["out"]["zs_m"][sel, k0:]
            rep.setdefault(c, {})[seat] = {
                "rms_rate_mm_s": float(1e3 * np.sqrt(np.mean(v**2))),
                "share_below_v_f": float(np.mean(np.abs(v) < vf)),
                "rms_rod_rate_mm_s": float(1e3 * np.sqrt(np.mean((z * v / np.hypot(l0, z)) ** 2))),
            }
    return rep


def calibrate(params: PlantParams, cfg: study.StudyConfig, *, theta0=None, max_nfev: int = 20, verbose=True):
    """Steps 1-3 on ``cfg``'s roads. Returns (params with the fit, cfg with the fit, the objective, theta)."""
    form, seat_x, fits = choose_bump_form_and_seat_x(params, cfg)
    if verbose:
        print("Step 1, bump reading and seat r_bx: conventional-seat peak vs Table 3 passive [% error]")
        for f, (x, err) in fits.items():
            print(f"  {f:12s} r_bx {x:+.3f} m  rms {np.sqrt(np.mean(err**2)):5.1f}%")
        print(f"  -> {form}, r_bx = {seat_x:+.4f} m")
    cfg = replace(cfg, bump_form=form)
    params = replace(params, mount=replace(params.mount, x_m=seat_x))
    obj = Objective(params, cfg, verbose=verbose)
    if verbose:
        print("Steps 2-3, road scales (inside) and the seat by least squares on the 21 % changes:")
    sol = fit_seat(obj, theta_of(params.isolator) if theta0 is None else theta0, max_nfev=max_nfev)
    theta = sol.x
    scales = obj.conventional(float(theta[1]))[0]
    params = replace(params, isolator=with_nss(params.isolator, theta))
    return params, replace(cfg, road_scale=scales), obj, theta


def fitted_values(params: PlantParams, cfg: study.StudyConfig) -> dict:
    """The fitted numbers by name (what the ensemble file and the JSON hold)."""
    iso = params.isolator
    out = {"bump_form": cfg.bump_form, "mount.x_m": params.mount.x_m}
    out.update({f"road_scale.{c}": float(cfg.road_scale[c]) for c in "ABCD"})
    out.update({name: float(v) for (name, *_), v in zip(NSS_FIT, theta_of(iso), strict=True)})
    return out


def cross_validate(obj: Objective, theta: np.ndarray, max_nfev: int, verbose: bool = True) -> dict:
    """Leave-one-table-out and leave-one-mass-out: step 3 refitted on part of the cells, errors on the rest."""
    n2, n3 = len(KEYS2), len(KEYS3)
    all2, all3 = np.ones(n2, dtype=bool), np.ones(n3, dtype=bool)
    none2, none3 = ~all2, ~all3
    out = {"leave_table_out": {}, "leave_mass_out": {}, "folds": []}
    for name, u2, u3, held in (("t3_from_t2", all2, none3, "t3"), ("t2_from_t3", none2, all3, "t2")):
        if verbose:
            print(f"\nCV fold {name}:")
        sol = fit_seat(obj, theta, u2, u3, max_nfev)
        e = errors(obj.evaluate(sol.x))
        out["leave_table_out"][name] = e[held]
        out["folds"].append({"fold": name, "theta": sol.x.tolist(), **e})
    d2 = np.zeros(n2)
    d3 = np.zeros(n3)
    for m in study.MASSES_KG:
        u2 = np.array([k[1] != int(m) for k in KEYS2])
        u3 = np.array([k[1] != int(m) for k in KEYS3])
        if verbose:
            print(f"\nCV fold: leave {m:.0f} kg out:")
        sol = fit_seat(obj, theta, u2, u3, max_nfev)
        e = obj.evaluate(sol.x)
        d2[~u2] = np.abs(e["ch2"] - paper_column(study.PAPER_TABLE2, KEYS2, 2))[~u2]
        d3[~u3] = np.abs(e["ch3"] - paper_column(study.PAPER_TABLE3, KEYS3, 2))[~u3]
        out["folds"].append({"fold": f"leave_{m:.0f}kg_out", "theta": sol.x.tolist(), **errors(e, ~u2, ~u3)})
    out["leave_mass_out"] = {
        "t2": {"mean_pp": float(d2.mean()), "max_pp": float(d2.max())},
        "t3": {"mean_pp": float(d3.mean()), "max_pp": float(d3.max())},
    }
    return out


def _pp(e: dict) -> str:
    return f"mean {e['mean_pp']:.2f} pp, max {e['max_pp']:.2f} pp"


def parse_args(argv: list[str] | None):
    """The calibration's arguments, checked (a usage error, exit status 2, names the flag and its range)."""
    ap = argparse.ArgumentParser(prog="python -m nss_gym.calibrate", description=__doc__.split("\n")[0])
    ap.add_argument("--seed-base", type=int, default=CALIBRATION_SEED_BASE, help="road seeds of the fit, >= 0")
    ap.add_argument("--duration", type=float, default=60.0, help="simulated seconds per road cell in the fit [s]")
    ap.add_argument("--seeds", type=int, default=3, help="road realisations per cell in the fit")
    ap.add_argument("--max-nfev", type=int, default=20, help="iteration budget of each least-squares fit")
    ap.add_argument("--cv", action="store_true", help="also leave-one-table-out and leave-one-mass-out")
    ap.add_argument("--json", metavar="PATH", help="write the fit, residuals and cross-validation as JSON")
    args = ap.parse_args(argv)
    if args.seed_base < 0:
        ap.error(f"--seed-base must be >= 0, got {args.seed_base}")
    if not (math.isfinite(args.duration) and 10.0 <= args.duration <= 600.0):
        ap.error(f"--duration must be within [10, 600] s, got {args.duration}")
    if not 1 <= args.seeds <= 20:
        ap.error(f"--seeds must be within [1, 20], got {args.seeds}")
    if not 1 <= args.max_nfev <= 500:
        ap.error(f"--max-nfev must be within [1, 500], got {args.max_nfev}")
    if args.json is not None:
        from .io import check_output_file

        try:  # before the fit, not after it
            check_output_file(args.json, "--json")
        except ValueError as e:
            ap.error(str(e))
    return args


def diagnostics(e: dict, obj, theta, params: PlantParams, cfg) -> tuple[dict, dict, dict]:
    """Print and return the seat travel rates against the friction width, and the equal-damping ablation (the NSS
    seat at the conventional seat's damping): (velocities, ablation errors, ablation evaluation)."""
    vel = velocity_report(e, params, cfg)
    vf = params.isolator.friction_velocity_m_s
    print(f"\nSeat travel rates against the friction width v_f = {1e3 * vf:g} mm/s (NSS seat / conventional seat):")
    for c, d in vel.items():
        n, k = d["nss"], d["conventional"]
        print(
            f"  {c}: rms {n['rms_rate_mm_s']:5.1f} / {k['rms_rate_mm_s']:5.1f} mm/s, below v_f "
            f"{100 * n['share_below_v_f']:4.1f} / {100 * k['share_below_v_f']:4.1f} %, "
            f"PLA rod rms {n['rms_rod_rate_mm_s']:.2f} mm/s"
        )

    eq = theta.copy()
    eq[0] = params.conventional.damping_n_s_per_m * 2 * math.pi * params.isolator.damping_frequency_hz
    abl = errors(obj.evaluate(eq))
    e_eq = obj.evaluate(eq)
    print(
        f"\nAblation, the NSS seat at the conventional seat's damping (c_s = C = "
        f"{params.conventional.damping_n_s_per_m:g} N s/m): Table 2 changes {np.array2string(e_eq['ch2'], precision=1)}"
        f"\n  Table 3 changes {np.array2string(e_eq['ch3'], precision=1)}; off the paper: Table 2 {_pp(abl['t2'])}, "
        f"Table 3 {_pp(abl['t3'])}"
    )
    return vel, abl, e_eq


def main(argv: list[str] | None = None) -> int:
    args = parse_args(argv)
    t0 = time.perf_counter()
    cfg = study.StudyConfig(duration_s=args.duration, seeds=args.seeds, base_seed=args.seed_base)
    params, cfg, obj, theta = calibrate(PlantParams(), cfg, max_nfev=args.max_nfev)
    values = fitted_values(params, cfg)
    print(f"\nFitted ({len(values) - 1} numbers + the bump reading, on seed base {args.seed_base}):")
    for (name, bounds, unit, why), v in zip(NSS_FIT, theta, strict=True):
        print(f"  {name:40s} = {v:.6g} {unit}  bounds {bounds}: {why}")
    for k, v in values.items():
        if k.startswith(("mount", "road_scale", "bump")):
            print(f"  {k:40s} = {v}")
    e = obj.evaluate(theta, keep_runs=True)
    rows2, rows3 = residual_rows(e)
    print_rows(rows2, rows3, f"In-sample residuals (seed base {args.seed_base}, {args.seeds} x {args.duration:g} s):")
    ins = errors(e)
    print(f"  in sample: Table 2 {_pp(ins['t2'])}; Table 3 {_pp(ins['t3'])}")

    vel, abl, e_eq = diagnostics(e, obj, theta, params, cfg)

    out = {
        "seed_base": args.seed_base,
        "duration_s": args.duration,
        "seeds": args.seeds,
        "params": values,
        "n_fitted": len(values) - 1,
        "n_targets": 2 * (len(KEYS2) + len(KEYS3)),
        "in_sample": ins,
        "table2": rows2,
        "table3": rows3,
        "velocities": vel,
        "equal_damping_ablation": {
            **abl,
            "t2_change_pct": e_eq["ch2"].tolist(),
            "t3_change_pct": e_eq["ch3"].tolist(),
        },
    }
    if args.cv:
        cv = cross_validate(obj, theta, args.max_nfev)
        out.update(cv)
        print("\nCross-validation (points off the paper's % change, on cells the fit did not see):")
        print(f"  Table 3 predicted from a fit on Table 2: {_pp(cv['leave_table_out']['t3_from_t2'])}")
        print(f"  Table 2 predicted from a fit on Table 3: {_pp(cv['leave_table_out']['t2_from_t3'])}")
        print(
            f"  leave one mass out: Table 2 {_pp(cv['leave_mass_out']['t2'])}; "
            f"Table 3 {_pp(cv['leave_mass_out']['t3'])}"
        )
    print(f"\n{obj.n_eval} fit evaluations, {time.perf_counter() - t0:.0f} s in all")
    if args.json:
        from .io import write_json

        write_json(args.json, out)
        print(f"wrote {args.json}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
