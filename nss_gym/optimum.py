"""Command line: the optimum PLA pressure table (§3, Eqs 14-15) and Figs 4-5.

    python -m nss_gym.optimum --mass 60 75 90
    python -m nss_gym.optimum --mass 75 --plot figures/

Pressures are absolute. f_n is the natural frequency of the air spring alone at
z_s = 0, sqrt(k_s(0) / m) / (2 pi).
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

from . import io
from .figures import save
from .isolator import (
    DEFAULT_PARAMS,
    OptimumNotConverged,
    OptimumResult,
    air_spring_stiffness,
    equilibria,
    free_vibration,
    levelling_pressure_pa,
    nss_stiffness,
    optimum_pressure,
    restoring_stiffness,
)
from .params import BAR

HEADER = (
    f"{'mass':>6} {'P_s0':>9} {'P0 seed':>9} {'P0 opt':>9} {'z_s opt':>8} {'iter':>5} {'f_n':>6}\n"
    f"{'[kg]':>6} {'[bar abs]':>9} {'(Eq 15)':>9} {'[bar abs]':>9} {'[mm]':>8} {'':>5} {'[Hz]':>6}"
)


def format_row(r: OptimumResult) -> str:
    return (
        f"{r.mass_kg:6.1f} {r.ps0_bar:9.3f} {r.seed_p0_bar:9.3f} {r.p0_bar:9.3f} "
        f"{r.zs_mm:8.3f} {r.iterations:5d} {r.natural_frequency_hz:6.3f}"
    )


def fig5_pressures_bar(opt: OptimumResult) -> list[float]:
    """PLA pressures of the Fig 5 study: none, two below, the optimum, one above [bar abs]."""
    pa = DEFAULT_PARAMS.ambient_pressure_pa / BAR
    return [pa, 4.0, 5.0, opt.p0_bar, opt.p0_bar + 0.5]


def write_plots(out_dir: Path, mass_kg: float) -> list[Path]:
    """Write Fig 4a, Fig 4b and Fig 5 for ``mass_kg`` as PNG into ``out_dir``; return the paths."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    out_dir.mkdir(parents=True, exist_ok=True)
    p = DEFAULT_PARAMS
    opt = optimum_pressure(mass_kg)
    lim = p.end_stop.travel_limit_m
    z = np.linspace(-lim, lim, 801)
    ps0 = levelling_pressure_pa(mass_kg)
    paths = []

    fig, ax = plt.subplots(figsize=(6, 4))
    ax.plot(z * 1e3, air_spring_stiffness(z, ps0, p) / 1e3, label="air spring $k_s$")
    ax.plot(z * 1e3, nss_stiffness(z, opt.p0_pa, p) / 1e3, label=f"NSS $k_{{NSS}}$ ({opt.p0_bar:.2f} bar)")
    ax.plot(z * 1e3, restoring_stiffness(z, opt.p0_bar, mass_kg) / 1e3, label="isolator $k_r = k_s - k_{NSS}$")
    ax.axvline(opt.zs_mm, color="0.6", ls=":", lw=1)
    ax.set(
        xlabel="$z_s$ [mm]", ylabel="stiffness [kN/m]", title=f"Fig 4a: {mass_kg:g} kg, tangency at {opt.zs_mm:.2f} mm"
    )
    paths.append(save(fig, [ax], out_dir / "fig4a_stiffness.png"))

    fig, ax = plt.subplots(figsize=(6, 4))
    for p0 in fig5_pressures_bar(opt):
        ax.plot(z * 1e3, restoring_stiffness(z, p0, mass_kg) / 1e3, label=f"$P_0$ = {p0:.2f} bar")
    ax.axhline(0, color="k", lw=0.8)
    ax.set(xlabel="$z_s$ [mm]", ylabel="$k_r$ [kN/m]", title=f"Fig 4b: isolator stiffness, {mass_kg:g} kg")
    paths.append(save(fig, [ax], out_dir / "fig4b_stiffness_vs_pressure.png"))

    fig, (ax_t, ax_ph) = plt.subplots(1, 2, figsize=(11, 4))
    for p0 in fig5_pressures_bar(opt):
        fv = free_vibration(p0, mass_kg)
        ax_t.plot(fv.t_s, fv.zs_m * 1e3, label=f"$P_0$ = {p0:.2f} bar")
        ax_ph.plot(fv.zs_m * 1e3, fv.zs_dot_m_s, lw=1)
    ax_t.set(xlabel="t [s]", ylabel="$z_s$ [mm]", title="Fig 5a: free vibration from 25 mm")
    ax_ph.set(xlabel="$z_s$ [mm]", ylabel="$\\dot z_s$ [m/s]", title="Fig 5b: phase plane")
    ax_t.legend(fontsize=8)
    paths.append(save(fig, [ax_t, ax_ph], out_dir / "fig5_free_vibration.png", legend=False))
    return paths


def fig5_report(mass_kg: float) -> list[str]:
    """One line per Fig 5 pressure: where the seat settles and the static equilibria."""
    opt = optimum_pressure(mass_kg)
    lines = []
    for p0 in fig5_pressures_bar(opt):
        fv = free_vibration(p0, mass_kg)
        eq = ", ".join(f"{z * 1e3:+.2f} mm ({'stable' if s else 'unstable'})" for z, s in equilibria(p0, mass_kg))
        lines.append(
            f"  P0 = {p0:5.2f} bar abs: z_s(t = {fv.t_s[-1]:.0f} s) = {fv.zs_m[-1] * 1e3:+6.2f} mm; equilibria {eq}"
        )
    return lines


def main(argv: list[str] | None = None) -> int:
    lo, hi = DEFAULT_PARAMS.mass_range_kg
    ap = argparse.ArgumentParser(prog="python -m nss_gym.optimum", description=__doc__.split("\n")[0])
    ap.add_argument(
        "--mass", type=float, nargs="+", default=[60.0, 75.0, 90.0], help=f"passenger masses [kg], {lo:g}-{hi:g}"
    )
    ap.add_argument("--plot", type=Path, metavar="DIR", help="write Fig 4a, 4b and 5 (PNG) for --plot-mass into DIR")
    ap.add_argument("--plot-mass", type=float, default=75.0, help="mass [kg] of the figures and the Fig 5 report")
    ap.add_argument("--fig5", action="store_true", help="also report the free-vibration study of Fig 5")
    args = ap.parse_args(argv)
    try:
        if args.plot is not None:  # before any work: a file there, or a folder that cannot be written, is refused
            io.check_output_folder(args.plot, "--plot")
        rows = [optimum_pressure(m) for m in args.mass]
        print(HEADER)
        for r in rows:
            print(format_row(r))
        if args.fig5 or args.plot:
            print(f"\nFig 5, free vibration of the isolated seat from 25 mm, {args.plot_mass:g} kg:")
            print("\n".join(fig5_report(args.plot_mass)))
        if args.plot:
            for path in write_plots(args.plot, args.plot_mass):
                print(f"wrote {path}")
    except (ValueError, OptimumNotConverged) as e:
        ap.error(str(e))
    return 0


if __name__ == "__main__":
    sys.exit(main())
