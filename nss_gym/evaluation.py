"""Reproduce the paper's Tables 2 and 3 with a PLA-pressure policy, beside the paper's own numbers.

    python eval.py --policy passive-optimum            # the paper's NSS seat vs the conventional seat
    python eval.py --policy no-nss --seeds 5 --out results/no-nss
    python eval.py --policy passive-optimum --quick    # a smoke run (short roads, one mass)
    python eval.py --policy sac-pretrained             # the shipped agent (agents/pretrained/) vs the baselines
    python eval.py --policy runs/NAME/best_model.zip   # a train.py run (writes results/NAME-best_model/)

Table 2: Wk-weighted rms seat acceleration (ISO 2631-1) on ISO 8608 roads A-D at the paper's speeds,
60/75/90 kg. Table 3: peak seat acceleration over the Eq 17 speed bump at 30/40/50 km/h. Every cell's
conventional seat (K = 5 kN/m, C = 1 kN s/m) and NSS seat ride the same road realisation. The policy's seat
runs through the environment's own core (valve lag, 50 Hz control: what agents train on); the conventional
seat through the direct simulation. Writes a JSON, CSVs and figures (Figs 6-11 of the paper) to --out
(default ``results/POLICY/``), each to a temporary name renamed into place.

A trained agent is run beside passive-optimum and zero-stiffness on the same roads (the study's seeds, base
2020: neither training, which draws its roads from the env's generator, nor train.py's held-out set uses them),
and the JSON, CSV and printout add its change against passive-optimum per cell, plus a figure of the PLA
pressure it commands (``agent_pressure.png``).
"""

from __future__ import annotations

import argparse
import csv
import io
import json
import math
import sys
import time
from dataclasses import replace
from pathlib import Path

import numpy as np

import agents
from agents import POLICIES, PreviewMPC, controller_factory, get_policy
from agents.trained import PRETRAINED, is_model_path, model_file, trained_policy
from nss_gym import ensemble, rollout, study
from nss_gym.calibrate import CALIBRATION_SEED_BASE
from nss_gym.envs.config import EnvConfig
from nss_gym.io import write_json, write_text
from nss_gym.sim import PlantParams

#: eval.py's road seed base: not one the calibration or the ensemble was fitted on.
EVAL_SEED_BASE = 2020
#: preview-mpc's settings when eval.py's flags leave them out: the run within the cost target (24 min on the full grid).
#: The shipped bound is the same with horizon_s 1.0 (1.6 points tighter, 51 min); how far converged: docs/bound.md
MPC_DEFAULTS = {"horizon_s": 0.5, "samples": 8, "iterations": 4, "knot_s": 0.1}
#: the shipped clairvoyant bounds (results.json of ``python eval.py --policy preview-mpc --seeds 1 ...``): a trained
#: agent's gain is set against the one whose roads are the run's
BOUND_DIR = Path(agents.__file__).resolve().parent / "bound"
#: ``--ray`` without an address: a local Ray started inside this process
LOCAL_RAY = "local"


def parse_args(argv):
    """eval.py's arguments, checked: a usage error (exit status 2) names the flag and what it takes."""
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    add_study_arguments(ap)
    add_run_arguments(ap)
    args = ap.parse_args(argv)
    check_arguments(ap, args)
    if args.out is None:
        args.out = default_out(args.policy, args.quick, args.seed_base)
    try:
        check_writable(args.out, args.json)
    except ValueError as e:
        ap.error(str(e))
    return args


def add_study_arguments(ap: argparse.ArgumentParser) -> None:
    """The policy, the roads and the outputs."""
    ap.add_argument(
        "--policy",
        required=True,
        help=f"PLA pressure policy: one of {', '.join(sorted(POLICIES) + sorted(PRETRAINED))}, a model .zip, or a "
        "train.py or rl-zoo3 run folder (its best_model.zip, else its final model), or an exported agent's folder (its "
        "model.zip)",
    )
    ap.add_argument("--seeds", type=int, default=3, help="road realisations per cell, 1-100 (mean +- sd reported)")
    ap.add_argument("--duration", type=float, default=60.0, help="simulated seconds per road cell, 10-3600 [s]")
    ap.add_argument(
        "--out",
        type=Path,
        help="folder for CSV, JSON and figures (default results/POLICY/, results/POLICY-quick/ with --quick, "
        "results/POLICY-baseB/ with another --seed-base B; a model zip's POLICY is its run folder and file name)",
    )
    ap.add_argument("--json", type=Path, help="also write the JSON to this path (default: OUT/results.json)")
    ap.add_argument(
        "--seed-base",
        type=int,
        default=EVAL_SEED_BASE,
        help=f"road realisations: seed s of class c is default_rng((BASE, c, s)), BASE >= 0 (default {EVAL_SEED_BASE}, "
        "never used to fit the model: the results are predictions)",
    )
    ap.add_argument(
        "--ensemble",
        action="store_true",
        help="also run the grids on every member of the plausible-plant ensemble (mean and range over them)",
    )
    ap.add_argument(
        "--no-held-out",
        action="store_true",
        help="a trained agent: skip the held-out conditions (55 / 105 kg, class E at 60 km/h, the valve at +-50 %%)",
    )
    guard = ap.add_mutually_exclusive_group()
    guard.add_argument(
        "--no-guard",
        action="store_true",
        help="a trained agent: run it without the deployment guard its run.yml switches on (guard=False)",
    )
    guard.add_argument(
        "--guard",
        action="store_true",
        help="a trained agent: run it with the deployment guard's travel rule although its run.yml leaves it off "
        "(guard=True; the shock rule as the run's guard_shock, on by default)",
    )


def add_run_arguments(ap: argparse.ArgumentParser) -> None:
    """The preview MPC's settings, the bound, Ray, and how the grids run."""
    mpc = ap.add_argument_group("preview-mpc", "the model-predictive bound (--policy preview-mpc, agents/mpc.py)")
    mpc.add_argument(
        "--horizon-s", type=float, help=f"planning horizon [s], 0.04-5 (default {MPC_DEFAULTS['horizon_s']:g})"
    )
    mpc.add_argument(
        "--samples", type=int, help=f"candidate plans per plant and round, 6-1024 (default {MPC_DEFAULTS['samples']})"
    )
    mpc.add_argument(
        "--iterations", type=int, help=f"optimiser rounds per control step, 1-10 (default {MPC_DEFAULTS['iterations']})"
    )
    mpc.add_argument(
        "--knot-s",
        type=float,
        help="spacing of the plan's knots [s]: whole 0.02 s control steps, up to the horizon "
        f"(default {MPC_DEFAULTS['knot_s']:g})",
    )
    mpc.add_argument(
        "--preview-s",
        type=float,
        help="look-ahead sensor range ahead of the front wheels [s], 0-5 (default: the whole horizon is known, "
        "the clairvoyant bound)",
    )
    mpc.add_argument(
        "--residual-range-bar",
        type=float,
        help="confine the commands to the passive optimum +- this [bar], 0.05-10, a residual-mode agent's range "
        "(default: the valve's whole range)",
    )
    ap.add_argument(
        "--bound",
        type=Path,
        help="a trained agent: a preview-mpc results.json on the same roads; the agent's gain is printed per cell "
        "as a fraction of the bound's (default: the shipped bound in agents/bound/ whose roads are this run's)",
    )
    ap.add_argument(
        "--ray",
        nargs="?",
        const=LOCAL_RAY,
        metavar="ADDRESS",
        help="run the simulations as Ray tasks (the [cluster] extra): on a local Ray started here (no ADDRESS), or "
        "a cluster's (auto, HOST:PORT, ray://HOST:PORT); the numbers are the serial run's, bit for bit",
    )
    ap.add_argument("--quick", action="store_true", help="smoke run: 12 s roads, one seed, 75 kg only")
    ap.add_argument("--no-figures", action="store_true", help="skip the PNG figures")
    ap.add_argument(
        "--allow-pickle",
        action="store_true",
        help="a trained agent of an older run: read its X_vecnormalize.pkl (a pickle runs code: only for files you "
        "made or trust)",
    )
    ap.add_argument(
        "--engine",
        choices=("env", "direct"),
        default="env",
        help="run the policy's seat through the env core (default) or the direct simulation (constant pressure)",
    )


def check_arguments(ap: argparse.ArgumentParser, args) -> None:
    """What the parser's types cannot say: which flags go with which policy, and the ranges."""
    if args.policy not in POLICIES and not is_model_path(args.policy):
        valid = ", ".join(sorted(POLICIES) + sorted(PRETRAINED))
        ap.error(
            f"unknown --policy {args.policy!r}; valid choices: {valid}, a model .zip, or a train.py or rl-zoo3 "
            "run folder"
        )
    if is_model_path(args.policy) and args.engine != "env":
        ap.error("a trained agent runs through the env core only (--engine env)")
    for flag in ("no_guard", "guard"):
        if getattr(args, flag) and not is_model_path(args.policy):
            ap.error(f"--{flag.replace('_', '-')} is for a trained agent (the baselines have no guard)")
    mpc_flags = [f"--{k.replace('_', '-')}" for k in MPC_DEFAULTS if getattr(args, k) is not None]
    if args.preview_s is not None:
        mpc_flags.append("--preview-s")
    if args.residual_range_bar is not None:
        mpc_flags.append("--residual-range-bar")
    if mpc_flags and args.policy != "preview-mpc":
        ap.error(f"{', '.join(mpc_flags)} set the preview MPC: they need --policy preview-mpc")
    if args.policy == "preview-mpc" and args.engine != "env":
        ap.error("preview-mpc plans in the env core: it runs through it only (--engine env)")
    if args.bound is not None and not is_model_path(args.policy):
        ap.error("--bound is for a trained agent (its gain as a fraction of the bound's)")
    if not 1 <= args.seeds <= 100:
        ap.error(f"--seeds must be within [1, 100], got {args.seeds}")
    if not (math.isfinite(args.duration) and 10.0 <= args.duration <= 3600.0):
        ap.error(f"--duration must be within [10, 3600] s, got {args.duration}")
    steps = args.duration * EnvConfig.control_hz  # the env core's control steps (eval.py runs at its default rate)
    if abs(steps - round(steps)) > 1e-6:
        dt = 1.0 / EnvConfig.control_hz
        ap.error(f"--duration must be a whole number of {dt:g} s control steps, got {args.duration} s")
    if args.seed_base < 0:
        ap.error(f"--seed-base must be an integer >= 0, got {args.seed_base}")
    if args.ray is not None:
        from nss_gym import cluster

        try:
            cluster.parse_address(None if args.ray == LOCAL_RAY else args.ray)
        except cluster.ClusterError as e:
            ap.error(str(e).replace("--address", "--ray"))


def default_out(policy: str, quick: bool, seed_base: int = EVAL_SEED_BASE) -> Path:
    """results/POLICY/ (POLICY-quick with --quick, so a smoke run leaves the main job's tables alone; POLICY-baseB
    on another seed base than the default, so that one base's results do not replace another's); for a model
    zip, its run folder's name and the zip's stem (runs/ppo/best_model.zip -> results/ppo-best_model/)."""
    name = policy
    if is_model_path(policy) and policy not in PRETRAINED:
        try:  # a run folder is named by the model it is evaluated by, as that model's zip would be
            p = model_file(policy)
        except ValueError:
            p = Path(policy)  # (the policy's own error comes when it is loaded)
        name = f"{p.parent.name}-{p.stem}" if p.parent.name else p.stem
    if seed_base != EVAL_SEED_BASE:
        name = f"{name}-base{seed_base}"
    return Path("results") / (f"{name}-quick" if quick else name)


def check_writable(out: Path, json_path: Path | None) -> None:
    """Before any simulation: --out must be (or become) a writable folder, --json a writable file path."""
    from nss_gym.io import check_output_file, check_output_folder

    check_output_folder(out, "--out")
    if json_path is not None:
        check_output_file(json_path, "--json")


def mpc_settings(args) -> dict:
    """preview-mpc's horizon, samples, rounds and knot spacing: eval.py's flags, else :data:`MPC_DEFAULTS`."""
    return {k: v if (v := getattr(args, k)) is not None else d for k, d in MPC_DEFAULTS.items()}


def mean_sd(x: np.ndarray) -> tuple[float, float]:
    return float(np.mean(x)), float(np.std(x, ddof=1)) if x.size > 1 else 0.0


def road_rows(r: dict, cfg: study.StudyConfig, masses) -> list[dict]:
    rows = []
    for c in "ABCD":
        for m in masses:
            sel = (r["class"] == c) & (r["mass_kg"] == m)
            conv, pol = r["rms"][sel & ~r["nss"]], r["rms"][sel & r["nss"]]
            change = 100 * (pol / conv - 1)  # per seed: same road for both seats
            pas, _, pch = study.PAPER_TABLE2[(c, int(m))]
            rows.append(
                {
                    "road_class": c,
                    "speed_kmh": cfg.speeds_kmh[c],
                    "mass_kg": float(m),
                    "conventional_rms": mean_sd(conv)[0],
                    "conventional_rms_sd": mean_sd(conv)[1],
                    "policy_rms": mean_sd(pol)[0],
                    "policy_rms_sd": mean_sd(pol)[1],
                    "change_pct": mean_sd(change)[0],
                    "change_pct_sd": mean_sd(change)[1],
                    "paper_conventional_rms": pas,
                    "paper_change_pct": pch,
                    "end_stop_hits": int(np.sum(r["end_stop_hits"][sel & r["nss"]])),
                    "conventional_end_stop_hits": int(np.sum(r["end_stop_hits"][sel & ~r["nss"]])),
                }
            )
    return rows


def bump_rows(b: dict, masses) -> list[dict]:
    rows = []
    for v in study.BUMP_SPEEDS_KMH:
        for m in masses:
            sel = (b["speed_kmh"] == v) & (b["mass_kg"] == m)
            conv, pol = float(b["peak"][sel & ~b["nss"]][0]), float(b["peak"][sel & b["nss"]][0])
            pas, _, pch = study.PAPER_TABLE3[(int(v), int(m))]
            rows.append(
                {
                    "speed_kmh": float(v),
                    "mass_kg": float(m),
                    "conventional_peak": conv,
                    "policy_peak": pol,
                    "change_pct": 100 * (pol / conv - 1),
                    "paper_conventional_peak": pas,
                    "paper_change_pct": pch,
                    "end_stop_hits": int(b["end_stop_hits"][sel & b["nss"]][0]),
                }
            )
    return rows


def provenance(seed_base: int) -> tuple[str, str]:
    """What Table 2's and Table 3's figures are: predictions on roads the fit never saw, or fit residuals."""
    fitted = set(ensemble.SEED_BASES) | {CALIBRATION_SEED_BASE}
    t2 = (
        f"roads of seed base {seed_base}, never used to fit the model: the % changes are PREDICTIONS; "
        "the road scales were fitted to the paper's conventional column on the calibration roads"
        if seed_base not in fitted
        else f"roads of seed base {seed_base}, used by the calibration: the % changes are FIT RESIDUALS (in sample)"
    )
    t3 = "the bump is deterministic and was part of the fit: its % changes are FIT RESIDUALS (in sample)"
    return t2, t3


#: the policy whose Table 2/3 figures are the paper's (its NSS seat at the fixed optimum pressure): the only one
#: for which a difference from the paper's numbers means anything
PAPER_POLICY = "passive-optimum"
#: why zero-stiffness rides worse than the passive seat (measured, docs/eval.md), printed with its figures
ZERO_STIFFNESS_NOTE = (
    "note: zero-stiffness rides worse than passive-optimum on classes B-D: holding the stiffness near zero at "
    "every travel takes the PLAs 1.4-1.8 bar above the optimum, the seat drifts 2.5-5x as far and on class D rides "
    "on its end stops (python benchmarks/zero_stiffness.py; docs/eval.md)"
)


def plural(n: int, word: str) -> str:
    return f"{n} {word}" if n == 1 else f"{n} {word}s"


def print_tables(policy: str, road: list[dict], bump: list[dict], seeds: int, seed_base: int) -> None:
    """Tables 2 and 3 beside the paper's; the difference from the paper's figures only for the paper's seat."""
    pm = " +- sd over seeds" if seeds > 1 else ""
    paper = policy == PAPER_POLICY
    t2, t3 = provenance(seed_base)
    print(f"\nTable 2: Wk rms seat acceleration [m/s^2], conventional seat vs NSS seat under '{policy}'{pm}")
    print(f"  ({t2})")
    print(
        f"{'road':>4} {'km/h':>5} {'kg':>4} {'conv':>7} {'paper':>6} {'policy':>7} {'change %':>16} "
        f"{'paper %':>8}" + (f" {'diff pts':>8}" if paper else "") + f" {'hits':>5}"
    )
    for r in road:
        sd = f" +-{r['change_pct_sd']:5.1f}" if seeds > 1 else ""
        diff = f" {r['change_pct'] - r['paper_change_pct']:+8.2f}" if paper else ""
        print(
            f"{r['road_class']:>4} {r['speed_kmh']:5.0f} {r['mass_kg']:4.0f} {r['conventional_rms']:7.3f} "
            f"{r['paper_conventional_rms']:6.3f} {r['policy_rms']:7.3f} {r['change_pct']:+8.2f}{sd:>8} "
            f"{r['paper_change_pct']:+8.2f}{diff} {r['end_stop_hits']:5d}"
        )
    print(f"\nTable 3: peak seat acceleration over the bump [m/s^2], conventional seat vs NSS seat under '{policy}'")
    print(f"  ({t3})")
    print(
        f"{'km/h':>5} {'kg':>4} {'conv':>7} {'paper':>6} {'policy':>7} {'change %':>9} {'paper %':>8}"
        + (f" {'diff pts':>8}" if paper else "")
    )
    for r in bump:
        diff = f" {r['change_pct'] - r['paper_change_pct']:+8.2f}" if paper else ""
        print(
            f"{r['speed_kmh']:5.0f} {r['mass_kg']:4.0f} {r['conventional_peak']:7.3f} "
            f"{r['paper_conventional_peak']:6.3f} "
            f"{r['policy_peak']:7.3f} {r['change_pct']:+9.2f} {r['paper_change_pct']:+8.2f}{diff}"
        )
    if paper:
        d2 = np.array([abs(r["change_pct"] - r["paper_change_pct"]) for r in road])
        d3 = np.array([abs(r["change_pct"] - r["paper_change_pct"]) for r in bump])
        print(
            f"\n|diff| Table 2: mean {d2.mean():.2f}, max {d2.max():.2f} points; "
            f"Table 3: mean {d3.mean():.2f}, max {d3.max():.2f} points"
        )
    else:
        print(f"\n('paper %' is the paper's NSS seat at the fixed optimum, for reference: '{policy}' is another seat)")
    if policy == "zero-stiffness":
        print(ZERO_STIFFNESS_NOTE)


def merge(a: dict, b: dict) -> dict:
    """Join the per-plant arrays of two study results (the conventional seats and the policy's), traces cut
    to the shorter run; whatever is not per plant (the roads) is taken from ``a``."""
    n = a["mass_kg"].shape[0]
    out = dict(a)
    for key, v in b.items():
        if key == "out":
            out["out"] = {}
            for k, tr in v.items():
                if k == "t_s":
                    continue
                if k in a["out"]:
                    m = min(a["out"][k].shape[1], tr.shape[1])
                    out["out"][k] = np.concatenate([a["out"][k][:, :m], tr[:, :m]])
            m = min(a["out"]["t_s"].shape[0], v["t_s"].shape[0])
            out["out"]["t_s"] = a["out"]["t_s"][:m]
        elif isinstance(v, np.ndarray) and key in a and a[key].shape[:1] == (n,):
            if v.ndim == 2:
                m = min(a[key].shape[1], v.shape[1])
                out[key] = np.concatenate([a[key][:, :m], v[:, :m]])
            else:
                out[key] = np.concatenate([a[key], v])
    return out


COMPARE_WITH = ("passive-optimum", "zero-stiffness")  #: baselines run beside a trained agent


def against_baselines(road: list[dict], bump: list[dict], others: dict) -> dict:
    """Per cell: the agent's rms / peak against each baseline's on the same road (%), and the means."""
    rows = []
    for i, r in enumerate(road):
        row = {k: r[k] for k in ("road_class", "speed_kmh", "mass_kg", "conventional_rms", "policy_rms")}
        for name, o in others.items():
            key = name.replace("-", "_")
            row[f"{key}_rms"] = o["road"][i]["policy_rms"]
            row[f"change_vs_{key}_pct"] = 100 * (r["policy_rms"] / o["road"][i]["policy_rms"] - 1)
            row[f"{key}_end_stop_hits"] = o["road"][i]["end_stop_hits"]
        row["end_stop_hits"] = r["end_stop_hits"]
        rows.append(row)
    brows = []
    for i, r in enumerate(bump):
        row = {k: r[k] for k in ("speed_kmh", "mass_kg", "conventional_peak", "policy_peak")}
        p = others["passive-optimum"]["bump"][i]["policy_peak"]
        row["passive_optimum_peak"] = p
        row["change_vs_passive_optimum_pct"] = 100 * (r["policy_peak"] / p - 1)
        brows.append(row)
    ch = np.array([row["change_vs_passive_optimum_pct"] for row in rows])
    return {
        "road": rows,
        "bump": brows,
        "mean_change_vs_passive_optimum_pct": float(ch.mean()),
        "end_stop_hits": int(sum(row["end_stop_hits"] for row in rows)),
        "passive_optimum_end_stop_hits": int(sum(row["passive_optimum_end_stop_hits"] for row in rows)),
        "max_bump_change_vs_passive_optimum_pct": float(max(row["change_vs_passive_optimum_pct"] for row in brows)),
    }


def per_seed_rows(r_pol: dict, r_passive: dict) -> list[dict]:
    """Per road realisation (class, mass, seed): the policy's and passive-optimum's Wk rms [m/s^2] on it."""
    rows = []
    for j in range(r_pol["rms"].shape[0]):
        assert (r_pol["class"][j], r_pol["mass_kg"][j], r_pol["seed"][j]) == (
            r_passive["class"][j], r_passive["mass_kg"][j], r_passive["seed"][j]
        )  # fmt: skip
        rows.append(
            {
                "road_class": str(r_pol["class"][j]),
                "mass_kg": float(r_pol["mass_kg"][j]),
                "seed": int(r_pol["seed"][j]),
                "policy_rms": float(r_pol["rms"][j]),
                "passive_optimum_rms": float(r_passive["rms"][j]),
            }
        )
    return rows


def add_worst_roads(vs: dict) -> None:
    """Beside each cell's mean (``vs["road"]``): its worst single road realisation, the change of the policy's Wk rms
    against passive-optimum's on that road [%] and its seed; and ``vs["worst_road"]``, the evaluation's worst.
    A cell's mean is of the rms over its roads; one road made worse can hide in it."""
    per: dict = {}
    for r in vs["per_seed"]:
        change = 100.0 * (r["policy_rms"] / r["passive_optimum_rms"] - 1.0)
        per.setdefault((r["road_class"], r["mass_kg"]), []).append((change, r["seed"]))
    worst = None
    for row in vs["road"]:
        change, seed = max(per[(row["road_class"], float(row["mass_kg"]))])
        row["worst_road_change_vs_passive_optimum_pct"], row["worst_road_seed"] = float(change), int(seed)
        if worst is None or change > worst["change_vs_passive_optimum_pct"]:
            worst = {"change_vs_passive_optimum_pct": float(change), "road_class": row["road_class"],
                     "mass_kg": float(row["mass_kg"]), "seed": int(seed)}  # fmt: skip
    vs["worst_road"] = worst


#: What a bound's run and an agent's must share for their gains to be on the same roads.
SAME_ROADS = ("seed_base", "duration_s", "discard_s", "road_scale", "fs_hz")


def shipped_bound(config: dict) -> tuple[Path | None, dict | None]:
    """The first shipped bound (:data:`BOUND_DIR`) on the roads of a run with ``config``, or (None, None)."""
    for path in sorted(BOUND_DIR.glob("*.json")):
        try:
            return path, load_bound(path, config)
        except ValueError:
            continue
    print(f"(no bound column: no shipped bound in {BOUND_DIR.name}/ ran these roads)", file=sys.stderr)
    return None, None


def load_bound(path: Path, config: dict) -> dict:
    """A preview-mpc results.json whose roads are those of a run with ``config``; ValueError otherwise."""
    try:
        bound = json.loads(Path(path).read_text())
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as e:
        raise ValueError(f"cannot be read as JSON ({e.__class__.__name__}: {e})") from None
    if not isinstance(bound, dict) or bound.get("policy") != "preview-mpc" or not isinstance(bound.get("config"), dict):
        raise ValueError("is not the results.json of an eval.py --policy preview-mpc run")
    diff = [k for k in SAME_ROADS if bound["config"].get(k) != config.get(k)]
    if diff:
        raise ValueError(f"ran other roads than this run ({', '.join(diff)} differ)")
    rows = (
        (bound.get("vs_passive_optimum") or {}).get("per_seed")
        if isinstance(bound.get("vs_passive_optimum"), dict)
        else None
    )
    if not isinstance(rows, list) or not rows:
        raise ValueError("has no per-seed results (vs_passive_optimum.per_seed)")
    for i, r in enumerate(rows):  # checked now, not after this run's whole simulation
        ok = isinstance(r, dict) and isinstance(r.get("road_class"), str) and isinstance(r.get("seed"), int)
        ok = ok and all(
            isinstance(r.get(k), int | float) and not isinstance(r.get(k), bool) and math.isfinite(r[k])
            for k in ("mass_kg", "passive_optimum_rms", "policy_rms")
        )
        if not ok:
            raise ValueError(
                f"vs_passive_optimum.per_seed[{i}] is not a row of road_class, mass_kg, seed, passive_optimum_rms "
                "and policy_rms"
            )
    return bound


def against_bound(bound: dict, per_seed: list[dict]) -> dict:
    """Per (class, mass) cell: the agent's gain against passive-optimum and the bound's on the realisations both
    ran, and the agent's as a fraction of the bound's. ValueError if the bound ran other roads or another plant
    (its passive-optimum rms on a shared realisation is not this run's)."""
    if "per_seed" not in bound.get("vs_passive_optimum", {}):
        raise ValueError("has no per-seed results")
    theirs = {(r["road_class"], r["mass_kg"], r["seed"]): r for r in bound["vs_passive_optimum"]["per_seed"]}
    cells: dict = {}
    for r in per_seed:
        b = theirs.get((r["road_class"], r["mass_kg"], r["seed"]))
        if b is None:
            continue
        if not math.isclose(b["passive_optimum_rms"], r["passive_optimum_rms"], rel_tol=1e-9):
            raise ValueError(f"has another passive-optimum rms on {r['road_class']} {r['mass_kg']:g} kg: another plant")
        cells.setdefault((r["road_class"], r["mass_kg"]), []).append((r, b))
    rows = []
    for (c, m), pairs in cells.items():
        passive = np.mean([r["passive_optimum_rms"] for r, _ in pairs])
        agent = 100.0 * (np.mean([r["policy_rms"] for r, _ in pairs]) / passive - 1.0)
        gain = 100.0 * (np.mean([b["policy_rms"] for _, b in pairs]) / passive - 1.0)
        rows.append(
            {
                "road_class": c,
                "mass_kg": m,
                "seeds": [r["seed"] for r, _ in pairs],
                "agent_change_vs_passive_optimum_pct": float(agent),
                "bound_change_vs_passive_optimum_pct": float(gain),
                "fraction_of_bound": float(agent / gain) if gain < 0 else None,
            }
        )
    if not rows:
        raise ValueError("shares no road realisation with this run")
    agent = float(np.mean([r["agent_change_vs_passive_optimum_pct"] for r in rows]))
    gain = float(np.mean([r["bound_change_vs_passive_optimum_pct"] for r in rows]))
    return {
        "cells": rows,
        "agent_mean_change_vs_passive_optimum_pct": agent,
        "bound_mean_change_vs_passive_optimum_pct": gain,
        "mean_fraction_of_bound": agent / gain if gain < 0 else None,
        "bound_settings": bound["config"].get("mpc"),
    }


def print_bound(b: dict, policy: str, source) -> None:
    print(f"\n'{policy}' against the preview-MPC bound ({source}), on the realisations both ran")
    print(f"{'road':>4} {'kg':>4} {'seeds':>5} {'agent %':>8} {'bound %':>8} {'fraction':>8}")
    for r in b["cells"]:
        f = f"{r['fraction_of_bound']:8.2f}" if r["fraction_of_bound"] is not None else f"{'-':>8}"
        print(
            f"{r['road_class']:>4} {r['mass_kg']:4.0f} {len(r['seeds']):5d} "
            f"{r['agent_change_vs_passive_optimum_pct']:+8.2f} {r['bound_change_vs_passive_optimum_pct']:+8.2f} {f}"
        )
    frac = b["mean_fraction_of_bound"]
    print(
        f"mean: agent {b['agent_mean_change_vs_passive_optimum_pct']:+.2f} %, bound "
        f"{b['bound_mean_change_vs_passive_optimum_pct']:+.2f} %"
        + (f": the agent has {frac:.2f} of the bound's gain" if frac is not None else "")
    )


def print_comparison(policy: str, vs: dict, seeds: int) -> None:
    print(f"\nWk rms [m/s^2] of '{policy}' beside the baselines on the same roads (mean of {plural(seeds, 'seed')})")
    print(
        f"{'road':>4} {'kg':>4} {'conv':>7} {'passive':>8} {'zero-k':>7} {'agent':>7} "
        f"{'vs passive %':>12} {'worst road %':>12} {'hits':>5} {'passive hits':>12}"
    )
    for r in vs["road"]:
        worst = r.get("worst_road_change_vs_passive_optimum_pct")
        print(
            f"{r['road_class']:>4} {r['mass_kg']:4.0f} {r['conventional_rms']:7.3f} {r['passive_optimum_rms']:8.3f} "
            f"{r['zero_stiffness_rms']:7.3f} {r['policy_rms']:7.3f} {r['change_vs_passive_optimum_pct']:+12.2f} "
            + (f"{worst:+12.2f}" if worst is not None else f"{'-':>12}")
            + f" {r['end_stop_hits']:5d} {r['passive_optimum_end_stop_hits']:12d}"
        )
    print(f"\n{'km/h':>5} {'kg':>4} {'passive peak':>12} {'agent peak':>10} {'vs passive %':>12}")
    for r in vs["bump"]:
        print(
            f"{r['speed_kmh']:5.0f} {r['mass_kg']:4.0f} {r['passive_optimum_peak']:12.3f} {r['policy_peak']:10.3f} "
            f"{r['change_vs_passive_optimum_pct']:+12.2f}"
        )
    print(
        f"\nagent vs passive-optimum: Table 2 mean {vs['mean_change_vs_passive_optimum_pct']:+.2f} %; "
        f"end-stop contacts {vs['end_stop_hits']} (passive {vs['passive_optimum_end_stop_hits']}); "
        f"worst bump peak {vs['max_bump_change_vs_passive_optimum_pct']:+.2f} %"
    )
    w = vs.get("worst_road")
    if w is not None:
        print(
            f"worst single road: {w['change_vs_passive_optimum_pct']:+.2f} % against passive-optimum on it "
            f"({w['road_class']}, {w['mass_kg']:g} kg, seed {w['seed']})"
        )
    print(ZERO_STIFFNESS_NOTE)


def write_csv(path: Path, rows: list[dict]) -> None:
    buf = io.StringIO(newline="")
    w = csv.DictWriter(buf, fieldnames=list(rows[0]))
    w.writeheader()
    w.writerows(rows)
    write_text(path, buf.getvalue())


def grid_calls(
    policy, params: PlantParams, cfg: study.StudyConfig, masses, engine: str, compare, split: bool = False
) -> dict:
    """The simulations of Tables 2-3 for ``policy`` on one plant, with the baselines beside it: name -> (function,
    args, kwargs), each call independent of the others (its own core, its own roads), so that they may run in any
    order or place (``--ray``) and give the same numbers. Each function takes ``progress=``. ``split``: a row-wise
    policy's road study (``policy.row_wise``) as one call per road class, ``NAME/CLASS``, that
    :func:`assemble_grid` joins into the whole study, bit for bit (more tasks for a cluster to spread)."""
    # the conventional seat ignores the PLA pressure: a constant controller keeps it on the compiled loop
    conv_factory = controller_factory(get_policy("passive-optimum", params.isolator))
    conv, kw = {"seats": ("conventional",)}, {"masses": masses}
    calls = {
        "conventional road": (study.run_road_study, (conv_factory, cfg, params), {**kw, **conv}),
        "conventional bump": (study.run_bump_study, (conv_factory, cfg, params), {**kw, **conv}),
    }

    def road(name: str, pol) -> None:
        if split and getattr(pol, "row_wise", False):
            for c in "ABCD":
                calls[f"{name}/{c}"] = (rollout.run_road_study, (pol, cfg, params), {**kw, "part": c})
        else:
            calls[name] = (rollout.run_road_study, (pol, cfg, params), kw)

    if engine == "env":
        road("policy road", policy)
        calls["policy bump"] = (rollout.run_bump_study, (policy, cfg, params), kw)
    else:
        nss, factory = {"seats": ("nss",)}, controller_factory(policy)
        calls["policy road"] = (study.run_road_study, (factory, cfg, params), {**kw, **nss})
        calls["policy bump"] = (study.run_bump_study, (factory, cfg, params), {**kw, **nss})
    for name in compare:
        base = get_policy(name, params.isolator)
        road(f"{name} road", base)
        calls[f"{name} bump"] = (rollout.run_bump_study, (base, cfg, params), kw)
    return calls


def assemble_grid(res: dict, cfg: study.StudyConfig, masses, engine: str, compare) -> dict:
    """One plant's tables from the results of its :func:`grid_calls` (name -> result): the policy's rows, the
    baselines' beside it, and the raw runs."""
    for name in {n.split("/")[0] for n in res if "/" in n}:  # a split study's parts, joined in class order
        res[name] = rollout.join_parts([res.pop(n) for n in sorted(res) if n.startswith(f"{name}/")])
    r0, b0 = res["conventional road"], res["conventional bump"]
    r, b = merge(r0, res["policy road"]), merge(b0, res["policy bump"])
    others = {}
    for name in compare:
        rb_pol = res[f"{name} road"]
        rb, bb = merge(r0, rb_pol), merge(b0, res[f"{name} bump"])
        others[name] = {"road": road_rows(rb, cfg, masses), "bump": bump_rows(bb, masses), "r": rb_pol}
    road, bump = road_rows(r, cfg, masses), bump_rows(b, masses)
    vs = against_baselines(road, bump, others) if compare else None
    r_pol = res["policy road"] if engine == "env" else None
    return {"road": road, "bump": bump, "others": others, "vs": vs, "r": r, "b": b, "r_pol": r_pol}


def run_calls(calls: list[tuple], bar, ray=None) -> list:
    """Run ``(function, args, kwargs)`` calls: here, one after another, or with ``ray`` each as a Ray task (the
    same calls, so the same numbers, bit for bit). ``bar`` counts plant samples here, finished calls on Ray."""
    if ray is None:
        return [fn(*a, **kw, progress=bar.update) for fn, a, kw in calls]
    from nss_gym import cluster

    return cluster.run_tasks(calls, ray, lambda: bar.update(1))


def grid_samples(cfg: study.StudyConfig, params: PlantParams, engine: str, n_compare: int) -> int:
    """Plant samples one plant's :func:`grid_calls` simulate (for the progress bar)."""
    n_road = round(cfg.duration_s * params.fs_hz) + 1
    n_bump = round(cfg.bump_duration_s * params.fs_hz) + 1
    n_bump_env = round(max(rollout.BUMP_EPISODE_S, cfg.bump_duration_s) * params.fs_hz)
    total = 2 * n_road + n_bump + (n_bump_env if engine == "env" else n_bump)
    return total + n_compare * (n_road + n_bump_env)


#: A trained agent's held-out conditions: passengers, a road class and valves it was never trained or judged on
#: (training draws 50-110 kg at random, classes A-D, the valve within +-50 %; these are the fixed edges and beyond).
HELD_OUT = (
    ("mass 55 kg", {"masses": (55.0,)}),
    ("mass 105 kg", {"masses": (105.0,)}),
    ("class E at 60 km/h", {"classes": "E", "speeds_kmh": {"E": 60.0}}),
    ("valve 25 ms (-50 %)", {"valve_time_constant_s": 0.025}),
    ("valve 75 ms (+50 %)", {"valve_time_constant_s": 0.075}),
)


def cell_changes(a: dict, b: dict) -> list[float]:
    """Per (class, mass) cell of two runs on the same cells: 100 (mean rms of ``a`` / mean rms of ``b`` - 1) [%]."""
    out = []
    for c, m in dict.fromkeys(zip(a["class"].tolist(), a["mass_kg"].tolist(), strict=True)):
        sel = (a["class"] == c) & (a["mass_kg"] == m)
        out.append(100.0 * (float(a["rms"][sel].mean()) / float(b["rms"][sel].mean()) - 1.0))
    return out


def held_out_calls(policy, params: PlantParams, cfg: study.StudyConfig, masses) -> list[tuple]:
    """The :data:`HELD_OUT` conditions' simulations (the nominal plant, the study's roads): per condition the agent's
    and passive-optimum's, as ``(function, args, kwargs)`` calls (see :func:`grid_calls`)."""
    passive = get_policy("passive-optimum", params.isolator)
    calls = []
    for _, kw in HELD_OUT:
        kw = {"masses": masses, **kw}
        calls += [(rollout.run_road_study, (pol, cfg, params), kw) for pol in (policy, passive)]
    return calls


def assemble_held_out(results: list) -> list[dict]:
    """Per held-out condition, from :func:`held_out_calls`' results: the mean and worst cell of the agent's change
    against passive-optimum, and both seats' end-stop contacts."""
    rows = []
    for (name, _), a, p in zip(HELD_OUT, results[::2], results[1::2], strict=True):
        ch = cell_changes(a, p)
        rows.append(
            {
                "condition": name,
                "cells": len(ch),
                "change_vs_passive_optimum_pct": float(np.mean(ch)),
                "worst_cell_change_vs_passive_optimum_pct": float(np.max(ch)),
                "end_stop_hits": int(np.sum(a["end_stop_hits"])),
                "passive_end_stop_hits": int(np.sum(p["end_stop_hits"])),
            }
        )
    return rows


def print_held_out(rows: list[dict], policy: str) -> None:
    print(f"\nHeld-out conditions (never trained on; the nominal plant): '{policy}' vs passive-optimum")
    print(f"{'condition':>22} {'cells':>5} {'mean %':>8} {'worst cell %':>12} {'hits':>5} {'passive hits':>12}")
    for r in rows:
        print(
            f"{r['condition']:>22} {r['cells']:5d} {r['change_vs_passive_optimum_pct']:+8.2f} "
            f"{r['worst_cell_change_vs_passive_optimum_pct']:+12.2f} {r['end_stop_hits']:5d} "
            f"{r['passive_end_stop_hits']:12d}"
        )


def ensemble_summary(grids: list[dict], seed_bases: list[int]) -> dict:
    """Per member, and per cell over the members: the tables' % changes (and an agent's gain, if any)."""
    out_members = []
    for k, (g, base) in enumerate(zip(grids, seed_bases, strict=True)):
        row = {
            "index": k,
            "calibration_seed_base": base,
            "table2_mean_change_pct": float(np.mean([r["change_pct"] for r in g["road"]])),
            "table3_mean_change_pct": float(np.mean([r["change_pct"] for r in g["bump"]])),
            "end_stop_hits": int(sum(r["end_stop_hits"] for r in g["road"])),
        }
        if g["vs"] is not None:
            row["mean_change_vs_passive_optimum_pct"] = g["vs"]["mean_change_vs_passive_optimum_pct"]
            row["passive_end_stop_hits"] = g["vs"]["passive_optimum_end_stop_hits"]
        out_members.append(row)

    def cells(key: str, fields: tuple) -> list[dict]:
        rows = []
        for i, first in enumerate(grids[0][key]):
            ch = np.array([g[key][i]["change_pct"] for g in grids])
            row = {f: first[f] for f in fields}
            row.update(
                {
                    "change_pct_mean": float(ch.mean()),
                    "change_pct_min": float(ch.min()),
                    "change_pct_max": float(ch.max()),
                    "paper_change_pct": first["paper_change_pct"],
                }
            )
            if grids[0]["vs"] is not None:  # an agent's gain over the members in this cell: mean and worst member
                gain = np.array([g["vs"][key][i]["change_vs_passive_optimum_pct"] for g in grids])
                row["change_vs_passive_optimum_pct_mean"] = float(gain.mean())
                row["change_vs_passive_optimum_pct_worst"] = float(gain.max())
            rows.append(row)
        return rows

    out = {
        "members": out_members,
        "table2": cells("road", ("road_class", "speed_kmh", "mass_kg")),
        "table3": cells("bump", ("speed_kmh", "mass_kg")),
    }
    if grids[0]["vs"] is not None:
        gains = np.array([m["mean_change_vs_passive_optimum_pct"] for m in out_members])
        out["mean_change_vs_passive_optimum_pct"] = float(gains.mean())
        out["worst_member_change_vs_passive_optimum_pct"] = float(gains.max())  # the least negative: the worst
    return out


def print_ensemble(summary: dict, policy: str) -> None:
    print(f"\nAcross the {len(summary['members'])} plausible plants (nss_gym.ensemble), '{policy}' vs conventional:")
    agent = "change_vs_passive_optimum_pct_mean" in summary["table2"][0]
    head = f" {'vs passive: mean %':>18} {'worst member %':>14}" if agent else ""
    print(f"{'cell':>14} {'mean %':>8} {'range %':>16} {'paper %':>8}{head}")
    for r in summary["table2"]:
        cell = f"{r['road_class']} {r['mass_kg']:.0f} kg"
        rng = f"{r['change_pct_min']:+.1f}..{r['change_pct_max']:+.1f}"
        gain = (
            f" {r['change_vs_passive_optimum_pct_mean']:+18.2f} {r['change_vs_passive_optimum_pct_worst']:+14.2f}"
            if agent
            else ""
        )
        print(f"{cell:>14} {r['change_pct_mean']:+8.2f} {rng:>16} {r['paper_change_pct']:+8.2f}{gain}")
    for r in summary["table3"]:
        cell = f"{r['speed_kmh']:.0f} km/h {r['mass_kg']:.0f} kg"
        rng = f"{r['change_pct_min']:+.1f}..{r['change_pct_max']:+.1f}"
        print(f"{cell:>14} {r['change_pct_mean']:+8.2f} {rng:>16} {r['paper_change_pct']:+8.2f}")
    for m in summary["members"]:
        extra = (
            f", vs passive-optimum {m['mean_change_vs_passive_optimum_pct']:+.2f} %"
            if "mean_change_vs_passive_optimum_pct" in m
            else ""
        )
        print(
            f"  member {m['index']} (fit on seed base {m['calibration_seed_base']}): Table 2 mean "
            f"{m['table2_mean_change_pct']:+.2f} %, Table 3 mean {m['table3_mean_change_pct']:+.2f} %, "
            f"end-stop contacts {m['end_stop_hits']}{extra}"
        )
    if "mean_change_vs_passive_optimum_pct" in summary:
        print(
            f"  agent vs passive-optimum over the members: mean {summary['mean_change_vs_passive_optimum_pct']:+.2f} %,"
            f" worst member {summary['worst_member_change_vs_passive_optimum_pct']:+.2f} %"
        )


def main(argv=None) -> int:
    args = parse_args(argv)
    args.written = []  # what write_outputs has put in place, for the message if interrupted
    try:
        return run(args)
    except KeyboardInterrupt:
        if args.written:
            print(
                "eval.py: interrupted while writing: written are " + ", ".join(map(str, args.written)) + "; "
                "the rest of this run's files were not",
                file=sys.stderr,
            )
        else:
            print("eval.py: interrupted: no file of this run was written", file=sys.stderr)
        return 130
    except OSError as e:  # a disk that filled, a folder that went away: one line, not a traceback
        print(f"eval.py: error: {e.strerror or e}: {e.filename or ''}", file=sys.stderr)
        return 1


def make_policy(args, params: PlantParams):
    """The policy --policy names: a trained agent, the preview MPC with its settings, or a baseline."""
    if is_model_path(args.policy):
        policy = trained_policy(args.policy, allow_pickle=args.allow_pickle)
    elif args.policy == "preview-mpc":
        policy = PreviewMPC(
            params.isolator,
            preview_s=args.preview_s,
            residual_range_bar=getattr(args, "residual_range_bar", None),
            **mpc_settings(args),
        )
    else:
        policy = get_policy(args.policy, params.isolator)
    if args.no_guard or args.guard:
        policy.env_kwargs["guard"] = bool(args.guard)
    return policy


def run_config(args, policy, params: PlantParams, cfg: study.StudyConfig) -> dict:
    """The JSON's ``config``: what ran (the roads, the plant's rate, the engine; an agent's guard, the MPC's)."""
    config = {
        "seeds": cfg.seeds,
        "seed_base": cfg.base_seed,
        "duration_s": cfg.duration_s,
        "discard_s": cfg.discard_s,
        "bump_form": cfg.bump_form,
        "road_scale": cfg.road_scale,
        "fs_hz": params.fs_hz,
        "engine": args.engine,
    }
    if is_model_path(args.policy):
        config["guard"] = bool(policy.env_kwargs.get("guard", False))
    if args.policy == "preview-mpc":
        config["mpc"] = policy.settings
    return config


#: Memory an evaluation keeps per plant per simulated second, and its fixed part [bytes]: measured with
#: ``/usr/bin/time -f %M`` on ``eval.py --policy passive-optimum --no-figures`` at --duration 30 and 120 (397 and
#: 716 MB: 3.54 MB per simulated second over its 72 road runs, ~49 bytes per 1 kHz sample)
BYTES_PER_PLANT_SECOND = 49_000
BASE_BYTES = 300 * 2**20


def memory_needed(cfg: study.StudyConfig, masses, compare, held_out: bool, n_plants: int) -> int:
    """What an evaluation will hold at its peak [bytes], about: every road run (the conventional seat, the policy,
    each baseline compared, the held-out conditions' agent and passive runs; per plant of the ensemble) of every
    cell and seed, at :data:`BYTES_PER_PLANT_SECOND`."""
    runs = (2 + len(compare)) * n_plants + (2 * len(HELD_OUT) if held_out else 0)
    plant_seconds = runs * 4 * len(masses) * cfg.seeds * cfg.duration_s
    return int(BASE_BYTES + BYTES_PER_PLANT_SECOND * plant_seconds)


def check_memory_needed(need: int, args) -> None:
    """ValueError, before any simulation, if ``need`` is more than the machine has available (Linux's
    MemAvailable): an evaluation that would die of a MemoryError at the end is refused at the start."""
    from nss_gym.envs.checks import available_memory_bytes

    avail = available_memory_bytes()
    if avail is not None and need > avail:
        raise ValueError(
            f"--seeds {args.seeds} and --duration {args.duration:g} s need about {need / 2**30:.1f} GB, more than "
            f"the {avail / 2**30:.1f} GB this machine has available: give fewer --seeds or a shorter --duration"
        )


def simulate_grids(args, policy, plants: list, masses, compare, held_out: bool, ray) -> tuple[list[dict], list | None]:
    """Every grid's simulations (here, or as Ray tasks), assembled per plant; and the held-out conditions'."""
    from tqdm import tqdm

    params, cfg = plants[0]

    def all_calls(split: bool) -> tuple[list[dict], list[tuple]]:
        sets = [grid_calls(policy, p, c, masses, args.engine, compare, split=split) for p, c in plants]
        held_calls = held_out_calls(policy, params, cfg, masses) if held_out else []
        return sets, [c for s in sets for c in s.values()] + held_calls

    call_sets, calls = all_calls(split=False)
    # more CPUs than tasks: a row-wise policy's road studies go by road class (the same numbers; on fewer CPUs the
    # smaller batches would only cost more per plant)
    if ray is not None and ray.cluster_resources().get("CPU", 0) > len(calls):
        call_sets, calls = all_calls(split=True)
    if ray is None:
        per_grid = grid_samples(cfg, params, args.engine, len(compare))
        n_held = 2 * len(HELD_OUT) * round(cfg.duration_s * params.fs_hz) if held_out else 0
        total, unit = per_grid * len(plants) + n_held, "sample"
    else:
        total, unit = len(calls), " task"
    with tqdm(total=total, unit=unit, unit_scale=ray is None, desc="simulating", file=sys.stderr) as bar:
        results = iter(run_calls(calls, bar, ray))
    grids = [
        assemble_grid({name: next(results) for name in s}, c, masses, args.engine, compare)
        for s, (_, c) in zip(call_sets, plants, strict=True)
    ]
    return grids, (assemble_held_out(list(results)) if held_out else None)


def write_outputs(
    args, result: dict, g: dict, params: PlantParams, cfg: study.StudyConfig, written: list | None = None
) -> list[Path]:
    """results.json (and --json), the CSVs and the figures, each to a temporary name renamed into place; each
    path goes into ``written`` once it is in place (so that an interruption can say what was written). A killed
    run's temporary files in --out are removed first."""
    from nss_gym.io import remove_temporaries

    written = [] if written is None else written
    args.out.mkdir(parents=True, exist_ok=True)
    remove_temporaries(args.out)  # writes a kill cut short: never a result
    vs = result.get("vs_passive_optimum")
    json_paths = [args.out / "results.json"] + ([args.json] if args.json else [])
    for p in json_paths:
        write_json(p, result)
        written.append(p)
    for name, rows in [("table2.csv", result["road"]), ("table3.csv", result["bump"])] + (
        [("table2_vs_passive.csv", vs["road"])] if vs is not None else []
    ):
        write_csv(args.out / name, rows)
        written.append(args.out / name)
    if not args.no_figures:
        from nss_gym.figures import pressure_figure, study_figures

        written += study_figures(g["r"], g["b"], params, cfg, args.out)
        if is_model_path(args.policy):
            passive = g["others"]["passive-optimum"]["r"]
            written.append(pressure_figure(g["r_pol"], passive, cfg, args.policy, args.out / "agent_pressure.png"))
    return written


def run(args) -> int:
    """The evaluation ``args`` (see :func:`parse_args`) asks for: simulate, print, write; the exit status."""
    t0 = time.perf_counter()
    params = PlantParams()
    cfg = study.StudyConfig(seeds=args.seeds, duration_s=args.duration, base_seed=args.seed_base)
    masses = study.MASSES_KG
    if args.quick:
        cfg, masses = replace(cfg, seeds=1, duration_s=12.0, discard_s=2.0), (75.0,)
    trained = is_model_path(args.policy)
    try:
        policy = make_policy(args, params)
    except ValueError as e:
        print(f"eval.py: error: {' '.join(str(e).split())}", file=sys.stderr)
        return 2
    compare = COMPARE_WITH if trained or args.policy == "preview-mpc" else ()
    config = run_config(args, policy, params, cfg)
    bound, bound_path = None, args.bound
    if trained and args.bound is not None:
        try:
            bound = load_bound(bound_path, config)
        except ValueError as e:
            print(f"eval.py: error: --bound {bound_path}: {e}", file=sys.stderr)
            return 2
    elif trained:
        bound_path, bound = shipped_bound(config)
    members = []
    if args.ensemble:
        for k, m in enumerate(ensemble.members()):
            p_k, c_k = ensemble.member(k)
            members.append((m["seed_base"], p_k, replace(cfg, road_scale=c_k.road_scale, bump_form=c_k.bump_form)))
    plants = [(params, cfg)] + [(p_k, c_k) for _, p_k, c_k in members]
    held_out = trained and not args.no_held_out
    try:
        check_memory_needed(memory_needed(cfg, masses, compare, held_out, len(plants)), args)
    except ValueError as e:
        print(f"eval.py: error: {e}", file=sys.stderr)
        return 2
    ray = None
    if args.ray is not None:
        from nss_gym import cluster

        try:
            ray = cluster.init(None if args.ray == LOCAL_RAY else args.ray, "eval.py --ray")
        except cluster.ClusterError as e:
            print(f"eval.py: error: {str(e).replace('--address', '--ray')}", file=sys.stderr)
            return 2
    grids, held = simulate_grids(args, policy, plants, masses, compare, held_out, ray)
    g = grids[0]
    result = report(args, g, grids[1:], members, held, cfg, config, bound, bound_path)
    written = write_outputs(args, result, g, params, cfg, getattr(args, "written", None))
    print("\nwrote " + ", ".join(str(p) for p in written))
    print(f"done in {time.perf_counter() - t0:.1f} s")
    return 0


def report(args, g: dict, member_grids: list, members: list, held, cfg, config: dict, bound, bound_path) -> dict:
    """Print the tables (and the comparisons, the ensemble's, the held-out conditions', the bound's); return the
    JSON's content."""
    road, bump, others, vs = g["road"], g["bump"], g["others"], g["vs"]
    print_tables(args.policy, road, bump, cfg.seeds, cfg.base_seed)
    if vs is not None:
        if g["r_pol"] is not None:
            vs["per_seed"] = per_seed_rows(g["r_pol"], others["passive-optimum"]["r"])
            add_worst_roads(vs)
        print_comparison(args.policy, vs, cfg.seeds)
    summary = ensemble_summary(member_grids, [b for b, _, _ in members]) if members else None
    if summary is not None:
        print_ensemble(summary, args.policy)
    if held is not None:
        print_held_out(held, args.policy)
    vs_bound = None
    if vs is not None and "per_seed" in vs:
        if bound is not None:
            try:
                vs_bound = against_bound(bound, vs["per_seed"])
                print_bound(vs_bound, args.policy, bound_path)
            except ValueError as e:
                print(f"(no bound column: {bound_path.name} {e})", file=sys.stderr)
    t2, t3 = provenance(cfg.base_seed)
    result = {"policy": args.policy, "road": road, "bump": bump, "provenance": {"table2": t2, "table3": t3},
              "config": config}  # fmt: skip
    if vs is not None:
        result["baselines"] = {k: {"road": v["road"], "bump": v["bump"]} for k, v in others.items()}
        result["vs_passive_optimum"] = vs
    if vs_bound is not None:
        vs["bound"] = {"source": str(bound_path), **vs_bound}
    if summary is not None:
        result["ensemble"] = summary
    if held is not None:
        result["held_out"] = held
    return result


if __name__ == "__main__":
    sys.exit(main())
