"""The agents' ablation (issue 29, item 2): each row a change to agents/hyperparams/ppo.yml (or another algorithm's
shipped yml: :data:`ALGO_ROWS`), trained from scratch with several seeds by train.py itself, and the table of
their held-out change against passive-optimum.

    python benchmarks/ablation.py --rows before,lr6e-4,history4 --seeds 3 --timesteps 1000000 --out runs/ablation
    python benchmarks/ablation.py --table-only --out runs/ablation      # the table of what has run

Each row is a change to ppo.yml as it stood before the ablation (:data:`BEFORE`). Each (row, seed) is ``python train.py
--algo ALGO --hyperparams-file OUT/ROW/hyperparams.yml --seed S`` in its own process, ``--jobs`` at a time (train.py's
default torch threads shared among them: 1 each at 2 jobs on 2 cores); a run whose ``final_model.zip`` exists is not run
again, so the same command after an interruption goes on where it stopped, and no finished run is touched. The judged
figure is train.py's held-out judge at the run's end (``heldout.csv``'s last row: Table 2's 12 cells on the validation
seeds (8608, class, mass), 20 s each, as deployed; the Wk rms against passive-optimum on the same road, mean over the
cells, %). Per row: every seed's figure, their interquartile mean with a 95 % bootstrap interval (agents.sweeping's, as
sweep.py reports), the best during the run, the steps to -5/-10/-15 % and the wall time. The table is printed and
written to OUT/table.md.
"""

from __future__ import annotations

import argparse
import csv
import subprocess
import sys
import time
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import numpy as np
import yaml

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from agents import sweeping, training, zoo  # noqa: E402
from nss_gym import io  # noqa: E402

#: The hyperparameters every row starts from, put over --base's: ppo.yml's before this ablation (the rows are
#: changes to it, whatever ppo.yml holds now)
BEFORE = {
    "n_envs": 32,
    "n_steps": 256,
    "gamma": 0.9,
    "batch_size": 2048,
    "n_epochs": 5,
    "learning_rate": "lin_2e-4",
    "policy_kwargs": "dict(net_arch=[64, 64], log_std_init=-1.5, activation_fn=nn.Tanh)",
}
#: ppo.yml's hyperparameters after the first rounds of this ablation but gamma (row "e10-b256-std0.6";
#: "yml-gamma0.97" was ppo.yml, then "g0.99-shock-off")
YML = {
    "learning_rate": "lin_6e-4",
    "n_epochs": 10,
    "batch_size": 256,
    "policy_kwargs": "dict(net_arch=[64, 64], log_std_init=-0.5, activation_fn=nn.Tanh)",
}
#: the rows "fast-...": the learner's work per sample cut to the env's (bench.training_rate's ratio >= 0.5)
FAST = {"gamma": 0.99, "n_envs": 128, "n_steps": 64, "batch_size": 2048, "n_epochs": 5, "learning_rate": "lin_1.5e-3"}
#: the rows "wide-...": more envs, shorter rollouts, fewer epochs (bench.training_rate's ratio after the faster kernel)
WIDE = {"n_envs": 512, "n_steps": 16, "batch_size": 4096, "n_epochs": 3}
#: the rows "narrow-...": more envs, shorter rollouts, a narrower net and fewer epochs (the ratio after the 2x kernel)
NARROW = {
    "n_envs": 256,
    "n_steps": 32,
    "n_epochs": 3,
    "policy_kwargs": "dict(net_arch=[32, 32], log_std_init=-0.5, activation_fn=nn.Tanh)",
}
#: NARROW over 512 envs in 4,096-sample batches (16,384 samples a rollout): ppo.yml's learner since narrow-e3-512
NARROW_512 = {**NARROW, "n_envs": 512, "batch_size": 4096}
#: the end stops learned, not guarded: the contact and soft-travel penalties 60, deployed and judged with no guard
STOPS60, NO_GUARD = {"end_stop_penalty": 60.0, "travel_penalty": 60.0}, {"guard": False}
#: STOPS60 charged against the passive twin's on the same road (ppo.yml's since row fast-stops60-noguard-pb)
STOPS60_PB = {**STOPS60, "penalty_baseline": "passive"}
#: each row: hyperparameters of the env id's section replaced (over BEFORE), env_kwargs entries set,
#: deploy_env_kwargs set; a row of :data:`ALGO_ROWS` is another algorithm's
ROWS = {
    "before": ({}, {}, {}),
    "lr6e-4": ({"learning_rate": "lin_6e-4"}, {}, {}),
    "lr6e-4-gamma0.97": ({"learning_rate": "lin_6e-4", "gamma": 0.97}, {}, {}),
    "history4": ({"learning_rate": "lin_6e-4"}, {"history_steps": 4}, {}),
    "history10": ({"learning_rate": "lin_6e-4"}, {"history_steps": 10}, {}),
    "history4-lr1e-3": ({"learning_rate": "lin_1e-3"}, {"history_steps": 4}, {}),
    "history4-gamma0.97": ({"learning_rate": "lin_6e-4", "gamma": 0.97}, {"history_steps": 4}, {}),
    # the unknowns left out (the nominal plant and valve, clean sensors, the grid's masses): what they cost
    "lr6e-4-nominal": (
        {"learning_rate": "lin_6e-4"},
        {"plant": "nominal", "valve_jitter": 0.0, "sensor_noise": False, "mass_range_kg": [60.0, 90.0]},
        {},
    ),
    # exploration: a narrower Gaussian, or SB3's state-dependent (gSDE) noise, smooth over steps
    "lr6e-4-std0.08": (
        {
            "learning_rate": "lin_6e-4",
            "policy_kwargs": "dict(net_arch=[64, 64], log_std_init=-2.5, activation_fn=nn.Tanh)",
        },
        {},
        {},
    ),
    "lr6e-4-sde": ({"learning_rate": "lin_6e-4", "use_sde": True, "sde_sample_freq": 8}, {}, {}),
    # more gradient steps per sample: 10 epochs of 512-sample batches (80 a rollout; the yml: 20)
    "lr6e-4-epochs10": ({"learning_rate": "lin_6e-4", "n_epochs": 10, "batch_size": 512}, {}, {}),
    # built on it: wider exploration noise (std 0.61 against 0.22), memory, smaller batches, a faster rate
    "e10-std0.6": (
        {
            "learning_rate": "lin_6e-4",
            "n_epochs": 10,
            "batch_size": 512,
            "policy_kwargs": "dict(net_arch=[64, 64], log_std_init=-0.5, activation_fn=nn.Tanh)",
        },
        {},
        {},
    ),
    "e10-history10": ({"learning_rate": "lin_6e-4", "n_epochs": 10, "batch_size": 512}, {"history_steps": 10}, {}),
    "e10-b256": ({"learning_rate": "lin_6e-4", "n_epochs": 10, "batch_size": 256}, {}, {}),
    "e10-lr1e-3": ({"learning_rate": "lin_1e-3", "n_epochs": 10, "batch_size": 512}, {}, {}),
    # ppo.yml now: the three that helped most, together; and on it, memory and a longer discount horizon
    "e10-b256-std0.6": (YML, {}, {}),
    "yml-history4": (YML, {"history_steps": 4}, {}),
    "yml-gamma0.97": ({**YML, "gamma": 0.97}, {}, {}),
    # the discount's horizon further (0.99: 2 s, the period of the Wk band's 0.5 Hz edge)
    "yml-gamma0.99": ({**YML, "gamma": 0.99}, {}, {}),
    # deployed with the guard's travel rule alone (bumps left to the policy): the judge, and so best_model.zip,
    # runs that way, so its figures are not the full guard's rows'
    "g0.99-shock-off": ({**YML, "gamma": 0.99}, {}, {"guard_shock": False}),
    # the end stops learned, not guarded: the contact and soft-travel penalties 100 (30 in ppo.yml), deployed and
    # judged with no guard at all
    "g0.99-stops100-noguard": (
        {**YML, "gamma": 0.99},
        {"end_stop_penalty": 100.0, "travel_penalty": 100.0},
        {"guard": False},
    ),
    # between the two: the penalties 60, no guard
    "g0.99-stops60-noguard": (
        {**YML, "gamma": 0.99},
        STOPS60,
        NO_GUARD,
    ),
    # fewer, larger gradient steps (the learner sets training's rate): 1,024-sample batches, 80 a rollout; as
    # g0.99-shock-off otherwise
    "g0.99-b1024-lr1e-3": (
        {**YML, "gamma": 0.99, "batch_size": 1024, "learning_rate": "lin_1e-3"},
        {},
        {"guard_shock": False},
    ),
    # training at the env's pace (issue 29 item 1): 128 envs, 64-step rollouts (8,192 samples, as before), 5 epochs
    # of 2,048-sample batches (20 gradient steps a rollout against 320) at a faster rate; run 3M steps
    # (--timesteps 3000000: at 3-4x the rate, less wall time than 1M of g0.99-shock-off); as g0.99-shock-off
    # otherwise
    "fast-b2048-lr1.5e-3": ({**YML, **FAST}, {}, {"guard_shock": False}),
    # the same with the end stops learned, not guarded: as g0.99-stops60-noguard
    "fast-stops60-noguard": (
        {**YML, **FAST},
        STOPS60,
        NO_GUARD,
    ),
    # the penalties 80: at 3M steps over 128 envs the penalties of 60 no longer kept every seed's end-stop contacts
    # within passive-optimum's at D 90 kg (where 60 did at 1M steps and 100 cost comfort at 1M)
    "fast-stops80-noguard": (
        {**YML, **FAST},
        {"end_stop_penalty": 80.0, "travel_penalty": 80.0},
        {"guard": False},
    ),
    # class E in the training roads (road_classes "ABCDE", E at 50 km/h +-20 %): the held-out conditions' masses
    # (55 / 105 kg) and valves (25 / 75 ms) lie inside what training draws, class E did not; and E's rougher road
    # meets the end stops more often than D, where ppo.yml's seeds exceeded passive-optimum's contacts (D 90 kg).
    # The run's judge then holds E's three cells too (heldout.csv's A-D columns give the other rows' figure).
    "fast-stops60-noguard-e": (
        {**YML, **FAST},
        {**STOPS60, "road_classes": "ABCDE"},
        NO_GUARD,
    ),
    # the end-stop and soft-travel penalties charged against the passive twin's on the same road
    # (penalty_baseline "passive"), as the comfort term is: the contacts the road forces on any seat (class D at
    # 110 kg: about 785 a 20 s episode at a = 0, against a comfort term of order 1 a step) no longer weigh in the
    # returns, only those the pressure adds or avoids; the best policy is the same
    "fast-stops60-noguard-pb": (
        {**YML, **FAST},
        STOPS60_PB,
        NO_GUARD,
    ),
    # ppo.yml's row with the episode-peak penalty five times as heavy: with penalty_baseline, 5 of 6 seeds (ppo.yml's
    # and ppo_preview.yml's) raised a Table 3 bump peak above passive's on base 2020, against 3 of 6 without it; at 30
    # an excess of 1 % of a 10 m/s^2 peak costs 0.7-2.7 an episode (a_ref 0.459-0.111 m/s^2), against a comfort gain
    # of about 350
    "fast-stops60-noguard-pb-peak150": (
        {**YML, **FAST},
        {**STOPS60_PB, "peak_penalty": 150.0},
        NO_GUARD,
    ),
    # ppo.yml with a quarter of the episodes Table 3's scenario (flat_bump_probability: a flat road, the bump at
    # 30-50 km/h 0.5-2 s after reset): the road episodes' bumps ride at the class's speed, 56-144 km/h, so the
    # speeds of Table 3's grid, where 2 of 3 seeds raise a peak above passive's, are never trained (peak150 did not
    # fix it)
    "fast-stops60-noguard-pb-flatbump": (
        {**YML, **FAST},
        {**STOPS60_PB, "flat_bump_probability": 0.25},
        NO_GUARD,
    ),
    # the learner's cost per sample cut again (issue 29 item 1: the env got 2x faster, and the fast- rows' ratio fell
    # to 0.28-0.38): 512 envs of 16-step rollouts (8,192 samples, as before) and fewer epochs of smaller batches,
    # so that the gradient steps a rollout stay near the fast- rows' 20 while each sample is seen less often: 3
    # epochs of 4,096 (6 a rollout), 3 of 1,024 (24), 2 of 1,024 (16); as fast-stops60-noguard otherwise
    "wide-e3-b4096": (
        {**YML, **FAST, **WIDE},
        STOPS60,
        NO_GUARD,
    ),
    "wide-e3-b1024": (
        {**YML, **FAST, **WIDE, "batch_size": 1024},
        STOPS60,
        NO_GUARD,
    ),
    "wide-e2-b1024": (
        {**YML, **FAST, **WIDE, "batch_size": 1024, "n_epochs": 2},
        STOPS60,
        NO_GUARD,
    ),
    # the learner's work per sample cut where it costs (issue 29 item 1; bench.training_rate): one gradient step of
    # a 2,048-sample batch costs 2.5 us a sample on [64, 64] and 1.6 on [32, 32] (two torch threads), and the policy's
    # forward pass while collecting about 0.4 ms a call whatever the rows, so 256 envs of 32 steps (8,192 samples a
    # rollout, as ppo.yml), [32, 32] and 3 epochs (12 gradient steps a rollout); ppo.yml's row otherwise
    "narrow-e3": (
        {**YML, **FAST, **NARROW},
        STOPS60_PB,
        NO_GUARD,
    ),
    # narrow-e3 over 512 envs of 32 steps (16,384 samples a rollout) in 4,096-sample batches (12 gradient steps a
    # rollout): the forward pass's fixed cost spread over twice the envs, a gradient step's over twice the samples
    "narrow-e3-512": (
        {**YML, **FAST, **NARROW_512},
        STOPS60_PB,
        NO_GUARD,
    ),
    # narrow-e3-512 with a quarter of the episodes Table 3's scenario (as fast-stops60-noguard-pb-flatbump): with the
    # look-ahead (--base agents/hyperparams/ppo_preview.yml) every seed of the narrower learner raised a bump peak
    # above passive's on base 2020, and the flat-road bumps kept 2 of 3 of the wider learner's within it
    "narrow-e3-512-flatbump": (
        {**YML, **FAST, **NARROW_512},
        {**STOPS60_PB, "flat_bump_probability": 0.25},
        NO_GUARD,
    ),
    # narrow-e3-512 (ppo.yml) with an asymmetric critic (agents.critic_state: the value net also reads the plant's
    # state and the passive twin's, the actor the observation alone), with and without the flat-road bumps; with
    # the look-ahead: --base agents/hyperparams/ppo_preview.yml
    "narrow-e3-512-cs": (
        {**YML, **FAST, **NARROW_512, "critic_state": True},
        STOPS60_PB,
        NO_GUARD,
    ),
    "narrow-e3-512-flatbump-cs": (
        {**YML, **FAST, **NARROW_512, "critic_state": True},
        {**STOPS60_PB, "flat_bump_probability": 0.25},
        NO_GUARD,
    ),
    # narrow-e3-512-cs with the episode-peak penalty five times as heavy (as fast-stops60-noguard-pb-peak150): with
    # the critic and the look-ahead every seed raised a Table 3 bump peak above passive's on base 2020, and the
    # critic, which reads the twin's state, may value the once-an-episode peak charge where the sensors alone did not
    "narrow-e3-512-cs-peak150": (
        {**YML, **FAST, **NARROW_512, "critic_state": True},
        {**STOPS60_PB, "peak_penalty": 150.0},
        NO_GUARD,
    ),
    # narrow-e3-512-cs with VecNormalize's clip at 100 standard deviations, not 10: on Table 3's bump the shipped
    # look-ahead agent's normalised readings reached the clip in 2-3 of its 5 entries, so the bump's size and
    # distance ahead were cut off in what the policy read (with --base agents/hyperparams/ppo_preview.yml)
    "narrow-e3-512-cs-clip100": (
        {
            **YML,
            **FAST,
            **NARROW_512,
            "critic_state": True,
            "normalize": {"norm_obs": True, "norm_reward": True, "clip_obs": 100.0},
        },
        STOPS60_PB,
        NO_GUARD,
    ),
    # narrow-e3-512 with the residual action's range +-4 bar about the optimum, not +-2 (residual_range_bar): the
    # 0.1 s look-ahead MPC (docs/bound.md) commands beyond +-2 bar at about 40 % of its steps, and confined to +-2
    # bar it gains -22.23 % against its -24.47 % on the bound's roads (+-3 bar -24.10 %, +-4 bar -24.87 %)
    "narrow-e3-512-r4": (
        {**YML, **FAST, **NARROW_512},
        {**STOPS60_PB, "residual_range_bar": 4.0},
        NO_GUARD,
    ),
    # CrossQ (an ALGO_ROWS row) with what made SAC learn: sac.yml's n-step critic targets, log_std_init -1.0
    "crossq-nstep": (
        {"n_steps": 10, "policy_kwargs": "dict(net_arch=[128, 128], log_std_init=-1.0)"},
        STOPS60,
        NO_GUARD,
    ),
}
#: rows of another algorithm than PPO: that algorithm's own shipped yml (agents/hyperparams/ALGO.yml, not --base
#: nor BEFORE) with the row's changes
ALGO_ROWS = {
    # memory of the past: sb3-contrib's RecurrentPPO, ppo.yml's settings with an LSTM of 64 cells
    "ppo_lstm-yml": "ppo_lstm",
    "tqc-yml": "tqc",
    "crossq-yml": "crossq",
    "crossq-nstep": "crossq",
}
ROWS.update({name: ({}, {}, {}) for name in ALGO_ROWS if name not in ROWS})  # the shipped yml as it is
MILESTONES_PCT = (-5.0, -10.0, -15.0)


def row_algo(name: str) -> str:
    return ALGO_ROWS.get(name, "ppo")


def row_file(name: str, base: Path, out: Path) -> Path:
    """The row's hyperparameter file: ``base`` with :data:`BEFORE` and the row's changes, in rl-zoo3's format.
    A row's folder from before keeps its file while it asks for the same training (``n_timesteps`` aside)."""
    hp_changes, env_changes, deploy_changes = ROWS[name]
    if name in ALGO_ROWS:
        base = zoo.hyperparams_file(ALGO_ROWS[name])
    doc = yaml.safe_load(base.read_text())
    section = doc[zoo.ENV_ID]
    section.update({**({} if name in ALGO_ROWS else BEFORE), **hp_changes})
    section["env_kwargs"] = {**section.get("env_kwargs", {}), **env_changes}
    own = doc.setdefault(zoo.OWN_SECTION, {}).setdefault(zoo.ENV_ID, {})
    own["deploy_env_kwargs"] = {**own.get("deploy_env_kwargs", {}), **deploy_changes}
    path = out / name / "hyperparams.yml"
    path.parent.mkdir(parents=True, exist_ok=True)
    text = f"# ablation row {name!r}: {base.name} with {ROWS[name]}\n" + yaml.safe_dump(doc, sort_keys=False)
    if path.is_file():
        if training_of(yaml.safe_load(path.read_text())) != training_of(doc):
            raise SystemExit(f"{path} holds another row's file: use another --out")
        return path
    io.write_text(path, text)
    return path


def training_of(doc: dict) -> dict:
    section = {k: v for k, v in doc[zoo.ENV_ID].items() if k != "n_timesteps"}
    return {"section": section, "own": doc.get(zoo.OWN_SECTION)}


def run_one(name: str, seed: int, args) -> Path:
    run = args.out / name / f"seed{seed}"
    if (run / "final_model.zip").is_file():
        return run
    hp = row_file(name, args.base, args.out)
    cmd = [sys.executable, str(ROOT / "train.py"), "--algo", row_algo(name), "--hyperparams-file", str(hp), "--seed",
           str(seed), "--out", str(run), "--timesteps", str(args.timesteps), "--no-progress",
           "--threads", str(max(1, training.default_threads() // args.jobs))]  # fmt: skip
    if run.exists():  # an interrupted run: train.py refuses the folder; start it again from nothing
        cmd.append("--overwrite")
    with open(args.out / name / f"seed{seed}.log", "w") as log:
        subprocess.run(cmd, check=True, stdout=log, stderr=subprocess.STDOUT, cwd=ROOT)
    return run


def read_curve(run: Path) -> dict:
    with open(run / "heldout.csv") as f:
        rows = list(csv.DictReader(f))
    steps = np.array([float(r["timesteps"]) for r in rows])
    wall = np.array([float(r["wall_s"]) for r in rows])
    change = np.array([float(r["mean_change_pct"]) for r in rows])
    reach = {}
    for m in MILESTONES_PCT:
        hit = np.flatnonzero(change <= m)
        reach[m] = (int(steps[hit[0]]), float(wall[hit[0]])) if hit.size else None
    return {"last": float(change[-1]), "best": float(change.min()), "steps": int(steps[-1]),
            "wall_s": float(wall[-1]), "reach": reach}  # fmt: skip


def finished(name: str, seeds: list[int], args) -> list[int]:
    return [s for s in seeds if (args.out / name / f"seed{s}" / "final_model.zip").is_file()]


def table(names: list[str], seeds: list[int], args) -> str:
    """The rows' table, each over its finished seeds among ``seeds`` (a row with none is left out)."""
    head = "| row | each seed's last held-out change | IQM [95 % CI] | best during run | steps to -5/-10/-15 % | wall |"
    lines = [head, "|---|---|---|---|---|---|"]
    for name in names:
        done = finished(name, seeds, args)
        if not done:
            continue
        curves = [read_curve(args.out / name / f"seed{s}") for s in done]
        last = [c["last"] for c in curves]
        lo, hi = sweeping.bootstrap_iqm(last)
        reach = "; ".join(
            "/".join("--" if c["reach"][m] is None else f"{c['reach'][m][0] / 1e6:.2f}M" for m in MILESTONES_PCT)
            for c in curves
        )
        best = ", ".join(f"{c['best']:+.2f}" for c in curves)
        wall = ", ".join(f"{c['wall_s'] / 60:.1f}" for c in curves)
        lines.append(
            f"| {name} | {', '.join(f'{x:+.2f}' for x in last)} % | {sweeping.iqm(last):+.2f} [{lo:+.2f}, {hi:+.2f}] % "
            f"| {best} % | {reach} | {wall} min |"
        )
    return "\n".join(lines) + "\n"


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--rows", default=",".join(ROWS), help=f"comma-separated rows, of {', '.join(ROWS)}")
    ap.add_argument("--seeds", type=int, default=3, help="training seeds per row, 0 .. K-1 (default 3)")
    ap.add_argument("--timesteps", type=int, default=1_000_000, help="env steps of each run (default 1,000,000)")
    ap.add_argument("--jobs", type=int, default=2, help="runs at a time (default 2: this machine's cores)")
    ap.add_argument("--base", type=Path, default=zoo.hyperparams_file("ppo"), help="the file the rows change")
    ap.add_argument("--out", type=Path, default=Path("runs/ablation"), help="the ablation's folder")
    ap.add_argument("--table-only", action="store_true", help="train nothing: the table of the finished runs")
    args = ap.parse_args(argv)
    names = [r for r in args.rows.split(",") if r]
    unknown = sorted(set(names) - set(ROWS))
    if unknown or not 1 <= args.seeds <= 20 or not 1 <= args.jobs <= 16 or args.timesteps < 1:
        ap.error(f"--rows of {', '.join(ROWS)} (unknown: {unknown}), --seeds 1-20, --jobs 1-16, --timesteps >= 1")
    args.out = args.out.resolve()
    seeds = list(range(args.seeds))
    t0 = time.perf_counter()
    with ThreadPoolExecutor(args.jobs) as pool:
        for f in [pool.submit(run_one, n, s, args) for n in names for s in seeds if not args.table_only]:
            f.result()
    text = table(names, seeds, args)
    io.write_text(args.out / "table.md", text)
    print(text + f"({time.perf_counter() - t0:.0f} s; {args.out / 'table.md'})")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
