"""Figures of the paper's study (Figs 6-11) from the arrays of :mod:`nss_gym.study`. PNG, matplotlib Agg."""

from __future__ import annotations

from pathlib import Path

import numpy as np


def _plt():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def save(fig, axes, path: Path, legend: bool = True) -> Path:
    """Grid (and legend) on every axis, then write ``path`` as PNG and free the figure."""
    plt = _plt()
    for ax in axes:
        ax.grid(alpha=0.3, which="both")
        if legend:
            ax.legend(fontsize=8)
    fig.tight_layout()
    from .io import atomic_path

    with atomic_path(path) as tmp:  # a kill leaves the old figure or the new one, never half a PNG
        fig.savefig(tmp, dpi=110, format="png")
    plt.close(fig)
    return path


def _welch(x, fs):
    from scipy.signal import welch

    return welch(x, fs=fs, nperseg=min(len(x), 2**14))


def _pick(r: dict, **where) -> np.ndarray:
    """Index of the first plant matching every key = value (seed 0 for roads)."""
    sel = np.ones(r["mass_kg"].shape, dtype=bool)
    for k, v in where.items():
        sel &= r[k] == v
    if "seed" in r:
        sel &= r["seed"] == r["seed"].min()
    idx = np.flatnonzero(sel)
    if idx.size == 0:
        raise KeyError(where)
    return int(idx[0])


def study_figures(r: dict, b: dict, params, cfg, out: Path) -> list[Path]:
    """Write Figs 6-11 for the road study ``r`` and the bump study ``b``; return the paths written."""
    plt = _plt()
    fs = params.fs_hz
    k0 = round(cfg.discard_s * fs)
    masses = sorted(set(r["mass_kg"].tolist()))
    m_mid = 75.0 if 75.0 in masses else masses[len(masses) // 2]
    m_lo, m_hi = masses[0], masses[-1]
    paths = []

    fig, ax = plt.subplots(figsize=(6, 4))
    for (c, s), z in zip(r["road_keys"], r["roads"], strict=True):
        if s == r["seed"].min():
            f, p = _welch(z[k0:, 0], fs)
            ax.loglog(f[1:], p[1:], lw=1, label=f"type {c}, {cfg.speeds_kmh[c]:.0f} km/h")
    ax.set(
        xlabel="frequency [Hz]",
        ylabel="PSD of $z_0$ [m$^2$/Hz]",
        title="Fig 6: road inputs (front left)",
        xlim=(0.3, 100),
    )
    paths.append(save(fig, [ax], out / "fig6_road_psd.png"))

    def psd_panel(ax, c, m):
        for nss, name in ((False, "conventional"), (True, "NSS")):
            i = _pick(r, **{"class": c, "mass_kg": m, "nss": nss})
            f, p = _welch(r["aw"][i, k0:], fs)
            ax.semilogx(f[1:], p[1:], lw=1, label=name)
        ax.set(
            xlabel="frequency [Hz]",
            ylabel="PSD of $a_w$ [(m/s$^2$)$^2$/Hz]",
            title=f"type {c}, {m:g} kg",
            xlim=(0.3, 30),
        )

    fig, axes = plt.subplots(1, 2, figsize=(11, 4))
    psd_panel(axes[0], "A", m_mid)
    psd_panel(axes[1], "D", m_mid)
    fig.suptitle("Fig 7: weighted seat acceleration")
    paths.append(save(fig, axes, out / "fig7_aw_psd_roads.png"))

    fig, axes = plt.subplots(1, 2, figsize=(11, 4))
    psd_panel(axes[0], "D", m_lo)
    psd_panel(axes[1], "D", m_hi)
    fig.suptitle("Fig 8: weighted seat acceleration, type D")
    paths.append(save(fig, axes, out / "fig8_aw_psd_masses.png"))

    fig, ax = plt.subplots(figsize=(7, 3.5))
    t = r["out"]["t_s"]
    win = (t >= cfg.discard_s + 2.0) & (t < cfg.discard_s + 5.0)
    for nss, name in ((False, "conventional"), (True, "NSS")):
        i = _pick(r, **{"class": "D", "mass_kg": m_lo, "nss": nss})
        ax.plot(t[win], r["aw"][i, win], lw=1, label=name)
    ax.set(xlabel="t [s]", ylabel="$a_w$ [m/s$^2$]", title=f"Fig 9: weighted acceleration, type D, {m_lo:g} kg")
    paths.append(save(fig, [ax], out / "fig9_aw_trace.png"))

    def bump_panel(ax, v, m):
        tb = b["out"]["t_s"]
        for nss, name in ((False, "conventional"), (True, "NSS")):
            i = _pick(b, speed_kmh=v, mass_kg=m, nss=nss)
            ax.plot(tb, b["out"]["seat_acc_m_s2"][i], lw=1, label=name)
        ax.set(xlabel="t [s]", ylabel="$\\ddot z_p$ [m/s$^2$]", title=f"{v:g} km/h, {m:g} kg")

    bm = sorted(set(b["mass_kg"].tolist()))
    fig, axes = plt.subplots(1, 2, figsize=(11, 4))
    bump_panel(axes[0], 40.0, bm[0])
    bump_panel(axes[1], 40.0, bm[-1])
    fig.suptitle("Fig 10: seat acceleration over the bump")
    paths.append(save(fig, axes, out / "fig10_bump_masses.png"))

    fig, axes = plt.subplots(1, 2, figsize=(11, 4))
    mid = 75.0 if 75.0 in bm else bm[len(bm) // 2]
    bump_panel(axes[0], 30.0, mid)
    bump_panel(axes[1], 50.0, mid)
    fig.suptitle("Fig 11: seat acceleration over the bump")
    paths.append(save(fig, axes, out / "fig11_bump_speeds.png"))
    return paths


def pressure_figure(r: dict, passive: dict, cfg, policy: str, path: Path) -> Path:
    """What a trained agent does: its PLA pressure over 10 s beside the fixed optimum, 75 kg, roads A-D."""
    plt = _plt()
    fig, axes = plt.subplots(4, 1, figsize=(9, 8), sharex=True)
    masses = sorted(set(r["mass_kg"].tolist()))
    m = 75.0 if 75.0 in masses else masses[len(masses) // 2]
    seed = r["seed"].min()
    for ax, c in zip(axes, "ABCD", strict=True):
        for res, label, style in ((r, policy, "-"), (passive, "passive-optimum", "--")):
            i = _pick(res, **{"class": c, "mass_kg": m, "seed": seed})
            p = res["out"]["pla_pressure_bar"][i]
            t = np.arange(p.size) / (p.size / cfg.duration_s)
            sel = (t >= cfg.discard_s) & (t < cfg.discard_s + 10.0)
            ax.plot(t[sel], p[sel], style, lw=1, label=label)
        ax.set(ylabel="PLA [bar abs]", title=f"type {c}, {cfg.speeds_kmh[c]:.0f} km/h, {m:g} kg")
        ax.grid(alpha=0.3)
    axes[0].legend(fontsize=8)
    axes[-1].set_xlabel("time [s]")
    fig.suptitle("PLA pressure the agent commands (valve output)")
    return save(fig, list(axes), path)


def gain_figure(runs: list[tuple[str, dict]], path: Path) -> Path:
    """The gain against passive-optimum per Table 2 cell [%] of each run (label, an eval.py results.json that
    compares its policy with passive-optimum: a trained agent or preview-mpc), grouped bars per cell."""
    plt = _plt()
    cells = [(r["road_class"], r["mass_kg"]) for r in runs[0][1]["vs_passive_optimum"]["road"]]
    fig, ax = plt.subplots(figsize=(10, 4.2))
    width = 0.8 / len(runs)
    x = np.arange(len(cells))
    for k, (label, res) in enumerate(runs):
        rows = {(r["road_class"], r["mass_kg"]): r for r in res["vs_passive_optimum"]["road"]}
        if set(rows) != set(cells):
            raise ValueError(f"{label}: its Table 2 cells are not the first run's")
        gain = [rows[c]["change_vs_passive_optimum_pct"] for c in cells]
        mean = res["vs_passive_optimum"]["mean_change_vs_passive_optimum_pct"]
        ax.bar(x - 0.4 + width * (k + 0.5), gain, width, label=f"{label} (mean {mean:+.1f} %)")
    ax.axhline(0.0, color="k", lw=0.8)
    ax.set_xticks(x, [f"{c}\n{m:.0f} kg" for c, m in cells])
    seeds = runs[0][1]["config"]["seeds"]
    base = runs[0][1]["config"]["seed_base"]
    roads = "1 road" if seeds == 1 else f"{seeds} roads"
    ax.set(
        ylabel="Wk rms vs passive-optimum [%]",
        title=f"Gain of pressure control per Table 2 cell (seed base {base}, {roads} per cell; lower is better)",
    )
    ax.legend(fontsize=8, ncol=min(len(runs), 4), loc="upper center", bbox_to_anchor=(0.5, -0.2))
    return save(fig, [ax], path, legend=False)


def main(argv=None) -> int:
    """``python -m nss_gym.figures OUT.png LABEL=results.json ...``: :func:`gain_figure` of eval.py runs."""
    import argparse
    import json
    import sys

    ap = argparse.ArgumentParser(description="the per-cell gain figure of eval.py runs against passive-optimum")
    ap.add_argument("out", type=Path, help="the PNG to write")
    ap.add_argument("runs", nargs="+", help="LABEL=PATH of an eval.py results.json (an agent's or preview-mpc's)")
    args = ap.parse_args(argv)
    runs = []
    for spec in args.runs:
        label, sep, path = spec.partition("=")
        if not sep or not label:
            ap.error(f"a run is LABEL=PATH, got {spec!r}")
        try:
            res = json.loads(Path(path).read_text())
        except (OSError, ValueError) as e:
            ap.error(f"{label}: cannot read {path}: {e}")
        if "vs_passive_optimum" not in res:
            ap.error(f"{label}: {path} has no comparison with passive-optimum (a baseline's run?)")
        runs.append((label, res))
    try:
        print(gain_figure(runs, args.out))
    except ValueError as e:
        print(f"nss_gym.figures: error: {e}", file=sys.stderr)
        return 2
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
