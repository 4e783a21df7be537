"""Fit the parameters the paper leaves out to its Tables 2 and 3, and print the residual of every cell.

    python -m nss_gym.calibrate                 # the fit as documented (a few minutes on 2 cores)
    python -m nss_gym.calibrate --json fit.json

Three steps, each bounded to a physical range:

1. **Bump reading** (Eq 17 taken literally, a hump of length L/2, or as a bump of
   length L): the one whose conventional-seat peaks fit Table 3's passive column
   better. The conventional seat is linear, so this needs no other parameter.
2. **Road amplitude per class**: ISO 8608 admits a factor 2 either side of each
   class mean G_d(n0). The conventional seat is linear, so its Wk rms scales as
   sqrt(scale): the scale that fits Table 2's passive column (least squares in
   log over the three masses) is closed-form, then clipped to [0.5, 2].
3. **NSS seat**: eps_s (air-spring structural damping), the PLA Coulomb
   parameter eps_2, and the seat-guide friction (outside the paper, see
   :class:`nss_gym.params.IsolatorParams`) by ``scipy.optimize.least_squares``
   on the 21 % changes of Tables 2 and 3 (in points), the 75 kg optimum kept
   exact (the air-spring curve is not touched: a2 != 0 either breaks the
   tangency at 5.39 mm for a2 < 0 or steepens k_r for a2 > 0).

The fit runs the study at ``--duration`` s per road cell with fixed seeds
(common random numbers, so the objective is deterministic).
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import time
from dataclasses import replace

import numpy as np

from . import road, study
from .params import IsolatorParams
from .sim import PlantParams

#: NSS parameters fitted in step 3: name, bounds, unit.
NSS_FIT = (
    ("air_spring.structural_damping_n_per_m", (500.0, 20_000.0), "N/m"),
    ("guide_friction_n", (0.0, 50.0), "N"),
    ("pla.friction_area_m2", (0.0, 1.8e-4), "m^2 (<= 10% of A)"),
)


def _constant(p: IsolatorParams):
    from agents import controller_factory, get_policy

    return controller_factory(get_policy("passive-optimum", p))


def with_nss(iso: IsolatorParams, theta) -> IsolatorParams:
    """``iso`` with the step-3 parameters set to ``theta`` (order of :data:`NSS_FIT`)."""
    eps_s, guide, eps2 = (float(v) for v in theta)
    return replace(
        iso,
        air_spring=replace(iso.air_spring, structural_damping_n_per_m=eps_s),
        pla=replace(iso.pla, friction_area_m2=eps2),
        guide_friction_n=guide,
    )


def paper_column(table: dict, keys, col: int) -> np.ndarray:
    return np.array([table[k][col] for k in keys])


SEAT_X_RANGE_M = (-0.41, 0.09)  #: r_bx of a driver 1.0-1.5 m behind the front axle (W_f = 1.087 m)


def bump_passive_errors(params: PlantParams, cfg: study.StudyConfig) -> np.ndarray:
    """Conventional-seat bump peaks' % errors against Table 3's passive column."""
    b = study.run_bump_study(_constant(params.isolator), cfg, params, seats=("conventional",))
    keys = [(int(v), int(m)) for v, m in zip(b["speed_kmh"], b["mass_kg"], strict=True)]
    return 100 * (b["peak"] / paper_column(study.PAPER_TABLE3, keys, 0) - 1)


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


def fit_road_scales(params: PlantParams, cfg: study.StudyConfig, target: dict | None = None) -> dict:
    """Step 2: the ISO 8608 scale per class that fits Table 2's passive rms (closed form, clipped to [0.5, 2]).

    ``target``: {(class, mass): (passive rms, ...)}, Table 2 by default.
    """
    target = study.PAPER_TABLE2 if target is None else target
    unit = replace(cfg, road_scale=dict.fromkeys("ABCD", 1.0))
    r = study.run_road_study(_constant(params.isolator), unit, params, seats=("conventional",))
    scales = {}
    for c in "ABCD":
        sel = r["class"] == c
        keys = [(c, int(m)) for m in r["mass_kg"][sel]]
        ratio = paper_column(target, keys, 0) / r["rms"][sel]
        scales[c] = float(np.clip(np.exp(2 * np.mean(np.log(ratio))), 0.5, 2.0))
    return scales


class NSSObjective:
    """Step 3's residuals: the 21 % changes (points) of the NSS seat under passive-optimum."""

    def __init__(self, params: PlantParams, cfg: study.StudyConfig, verbose: bool = True):
        self.params, self.cfg, self.verbose = params, cfg, verbose
        ctrl = _constant(params.isolator)
        self.conv_road = study.run_road_study(ctrl, cfg, params, seats=("conventional",))
        self.conv_bump = study.run_bump_study(ctrl, cfg, params, seats=("conventional",))
        rows2 = [(c, int(m)) for c, m in zip(self.conv_road["class"], self.conv_road["mass_kg"], strict=True)]
        self.keys2 = list(dict.fromkeys(rows2))  # the 12 cells; each has cfg.seeds rows
        self.cell_of_row = np.array([self.keys2.index(k) for k in rows2])
        self.passive2 = self._cell_mean(self.conv_road["rms"])
        self.keys3 = [
            (int(v), int(m)) for v, m in zip(self.conv_bump["speed_kmh"], self.conv_bump["mass_kg"], strict=True)
        ]
        self.n_eval = 0

    def _cell_mean(self, per_row: np.ndarray) -> np.ndarray:
        return np.bincount(self.cell_of_row, weights=per_row) / np.bincount(self.cell_of_row)

    def changes(self, theta) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """% changes per Table 2 cell (mean over seeds, each seed against its own road), per Table 3 cell,
        and the NSS seat's end-stop hits per Table 2 cell (summed over seeds)."""
        iso = with_nss(self.params.isolator, theta)
        p = replace(self.params, isolator=iso)
        r = study.run_road_study(_constant(iso), self.cfg, p, seats=("nss",))
        b = study.run_bump_study(_constant(iso), self.cfg, p, seats=("nss",))
        ch2 = self._cell_mean(100 * (r["rms"] / self.conv_road["rms"] - 1))
        ch3 = 100 * (b["peak"] / self.conv_bump["peak"] - 1)
        hits = np.bincount(self.cell_of_row, weights=r["end_stop_hits"]).astype(int)
        return ch2, ch3, hits

    def __call__(self, theta) -> np.ndarray:
        t0 = time.perf_counter()
        ch2, ch3, *_ = self.changes(theta)
        res = np.concatenate(
            [
                ch2 - paper_column(study.PAPER_TABLE2, self.keys2, 2),
                ch3 - paper_column(study.PAPER_TABLE3, self.keys3, 2),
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


def residual_rows(keys, table: dict, passive, change, hits, label: str) -> list[dict]:
    """Print and return one row per cell: our passive level and % change beside the paper's."""
    rows = []
    for k, ours, ch, h in zip(keys, passive, change, hits, strict=True):
        pas, _, pch = table[k]
        err = 100 * (ours / pas - 1)
        rows.append(
            {
                "cell": list(k),
                "passive": float(ours),
                "passive_err_pct": err,
                "change_pct": float(ch),
                "paper_change_pct": pch,
                "points_off": float(ch - pch),
                "end_stop_hits": int(h),
            }
        )
        print(
            f"  {label.format(*k)}  {ours:.3f}/{pas:.3f} [{err:+5.1f}%]  {ch:+6.1f}/{pch:+6.1f} [{ch - pch:+5.1f}]  {h}"
        )
    return rows


def fit_nss(obj: NSSObjective, theta0, max_nfev: int = 40):
    from scipy.optimize import least_squares

    lo = np.array([b[0] for _, b, _ in NSS_FIT])
    hi = np.array([b[1] for _, b, _ in NSS_FIT])
    scale = np.array([1000.0, 5.0, 2e-5])
    return least_squares(
        obj, np.clip(theta0, lo, hi), bounds=(lo, hi), x_scale=scale, diff_step=0.05, max_nfev=max_nfev
    )


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="python -m nss_gym.calibrate", description=__doc__.split("\n")[0])
    ap.add_argument("--duration", type=float, default=60.0, help="simulated seconds per road cell in the fit [s]")
    ap.add_argument("--seeds", type=int, default=3, help="road realisations per cell in the fit (eval's default)")
    ap.add_argument("--max-nfev", type=int, default=30, help="evaluation budget of the NSS least squares")
    ap.add_argument("--json", metavar="PATH", help="write the fitted set and the residuals as JSON")
    args = ap.parse_args(argv)
    if not (math.isfinite(args.duration) and 10.0 <= args.duration <= 600.0):
        ap.error(f"--duration must be within [10, 600] s, got {args.duration}")
    if not 1 <= args.seeds <= 20:
        ap.error(f"--seeds must be within [1, 20], got {args.seeds}")
    if not 1 <= args.max_nfev <= 500:
        ap.error(f"--max-nfev must be within [1, 500], got {args.max_nfev}")

    params = PlantParams()
    cfg = replace(study.StudyConfig(), duration_s=args.duration, seeds=args.seeds)
    t0 = time.perf_counter()
    form, seat_x, fits = choose_bump_form_and_seat_x(params, cfg)
    print("Step 1, bump reading and seat r_bx: conventional-seat peak vs Table 3 passive [% error]")
    for f, (x, e) in fits.items():
        print(f"  {f:12s} r_bx {x:+.3f} m  rms {np.sqrt(np.mean(e**2)):5.1f}%  cells {np.array2string(e, precision=1)}")
    print(f"  -> {form}, r_bx = {seat_x:+.3f} m")
    cfg = replace(cfg, bump_form=form)
    params = replace(params, mount=replace(params.mount, x_m=seat_x))

    scales = fit_road_scales(params, cfg)
    print(
        "Step 2, ISO 8608 amplitude factor per class (fits Table 2 passive):",
        {k: round(v, 4) for k, v in scales.items()},
    )
    cfg = replace(cfg, road_scale=scales)

    print("Step 3, NSS seat parameters by least squares on the 21 % changes:")
    obj = NSSObjective(params, cfg)
    iso = params.isolator
    theta0 = [6000.0, 15.0, iso.pla.friction_area_m2]
    sol = fit_nss(obj, theta0, args.max_nfev)
    ch2, ch3, hits2 = obj.changes(sol.x)
    print(f"  {sol.message} ({obj.n_eval} evaluations, {time.perf_counter() - t0:.0f} s in all)")
    for (name, bounds, unit), v in zip(NSS_FIT, sol.x, strict=True):
        print(f"  {name:40s} = {v:.6g} {unit}  bounds {bounds}")

    print("\nTable 2 (Wk rms, m/s^2): cell, passive ours/paper [% off], NSS change ours/paper [points off], hits")
    rows2 = residual_rows(obj.keys2, study.PAPER_TABLE2, obj.passive2, ch2, hits2, "{0} {1:3d} kg")
    print("Table 3 (peak, m/s^2): cell, passive ours/paper [% off], NSS change ours/paper [points off], hits")
    hits3 = np.zeros(len(obj.keys3), dtype=int)
    rows3 = residual_rows(obj.keys3, study.PAPER_TABLE3, obj.conv_bump["peak"], ch3, hits3, "{0} km/h {1:3d} kg")
    d2, d3 = np.abs(ch2 - [x["paper_change_pct"] for x in rows2]), np.abs(ch3 - [x["paper_change_pct"] for x in rows3])
    print(
        f"Table 2: mean {d2.mean():.1f} points off (max {d2.max():.1f}); "
        f"Table 3: mean {d3.mean():.1f} (max {d3.max():.1f})"
    )
    if args.json:
        out = {
            "bump_form": form,
            "seat_x_m": seat_x,
            "road_scale": scales,
            "nss": {n: float(v) for (n, _, _), v in zip(NSS_FIT, sol.x, strict=True)},
            "duration_s": args.duration,
            "seeds": args.seeds,
            "table2": rows2,
            "table3": rows3,
        }
        with open(args.json, "w") as fh:
            json.dump(out, fh, indent=2, default=float)
        print(f"wrote {args.json}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
