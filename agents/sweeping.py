"""Seeds x hyperparameters for train.py's training, on Ray Tune (the [cluster] extra: pip install -e ".[cluster]").

    python sweep.py --algo ppo --samples 8 --seeds 3 --timesteps 200000  # a local Ray started here
    python sweep.py --algo ppo --samples 32 --seeds 5 --address auto --storage /nfs/sweeps   # a cluster

Each trial is train.py's own training (``train.train``: the same run folder, held-out judge and files), with one
configuration drawn from the search space (``--space``, default ``agents/hyperparams/ALGO_search.yml``: the
hyperparameter files' format, each value fixed or a distribution) on top of ``--hyperparams-file`` (default the
shipped ``agents/hyperparams/ALGO.yml``), and one seed. Optuna's TPE sampler (through Tune) draws ``--samples``
configurations; each is trained ``--seeds`` times (seeds ``--seed`` .. ``--seed + K - 1``, Tune's Repeater), and
the sampler learns from their mean. Every held-out evaluation (every ``--eval-freq`` steps, and at the end) is
reported to Tune as ``heldout_change_pct`` -- the held-out Wk rms against passive-optimum's on the same roads,
mean over Table 2's cells [%], lower is better -- with a checkpoint of the run.

The sweep lives in ``--storage``/``--name`` (default ``runs/sweeps/ALGO``; a folder every machine of a cluster
sees): Tune's experiment, each trial's train.py run folder in ``runs/TRIAL_ID/``, and at the end ``table.csv``
(per configuration: the last held-out change of each seed, its interquartile mean over the seeds with a 95 %
bootstrap interval, as rliable reports, and the plain mean) and ``best_hyperparams.yml`` (the best configuration
as a hyperparameter file: ``python train.py --algo ppo --hyperparams-file .../best_hyperparams.yml``). Run the
same command again after the driver was killed and the sweep resumes (each unfinished trial from its last
checkpoint); a finished sweep prints its table again. ``--overwrite`` starts it afresh.
Resuming reads Tune's own state files (pickles) from the sweep folder: point --storage only at folders you own.
"""

from __future__ import annotations

import argparse
import json
import math
import shlex
import shutil
import signal
import sys
import tempfile
from pathlib import Path

import numpy as np

from agents import trained, zoo
from nss_gym import cluster, io

from . import training as train

#: where sweeps live unless --storage says
DEFAULT_STORAGE = Path("runs") / "sweeps"
#: the metric each trial reports at every held-out evaluation, and the one the sweep minimises [%]
METRIC = "heldout_change_pct"
#: the config key Tune's Repeater numbers a configuration's repeats by (its seeds)
TRIAL_INDEX = "__trial_index__"
#: the sweep's own record of what it runs, beside Tune's experiment: a resumed sweep must be the same sweep
SWEEP_FILE = "sweep.yml"
#: a trial's files that its Tune checkpoint carries (with the model), so that a restored trial goes on from there
RUN_FILES = ("run.yml", "heldout.csv", "evaluations.npz", "best_model.zip")
CHECKPOINT_MODEL = "model.zip"
#: what the checkpoint's evaluation reported: a trial restored from its final checkpoint reports it again, and ends
CHECKPOINT_METRICS = "metrics.json"
#: bootstrap resamples of the seeds for the 95 % interval of the interquartile mean (rliable uses 2,000 and more)
BOOTSTRAP_REPS = 2000
DISTRIBUTIONS = ("uniform", "loguniform", "randint", "choice")


#: a sweep that cannot run as asked: train.py's, one line, before any trial starts
UsageError = train.UsageError


def parse_args(argv):
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--algo", required=True, choices=trained.ALGOS, help="the algorithm")
    ap.add_argument("--samples", type=int, default=8, help="configurations the sampler draws, 1-10000 (default 8)")
    ap.add_argument("--seeds", type=int, default=3, help="seeds each configuration is trained with, 1-100 (default 3)")
    ap.add_argument("--seed", type=int, default=0, help="the first seed (and the sampler's), >= 0")
    ap.add_argument("--space", type=Path, help="the search space (default agents/hyperparams/ALGO_search.yml)")
    ap.add_argument(
        "--hyperparams-file", type=Path, help="what the space leaves alone (default agents/hyperparams/ALGO.yml)"
    )
    ap.add_argument("--timesteps", type=int, help="env steps of each trial (default: n_timesteps of the yml)")
    ap.add_argument("--n-envs", type=int, help="plants stepped together in each trial, 1-4096 (default: the yml's)")
    ap.add_argument(
        "--eval-freq",
        type=int,
        help=f"env steps between held-out evaluations (reports), >= 1 (default {train.EVAL_FREQ})",
    )
    ap.add_argument("--eval-episode-s", type=float, default=20.0, help="length of each held-out episode [s], 6-600")
    ap.add_argument(
        "--max-concurrent", type=int, help="trials at once, 1-10000 (default: as many as the cluster has CPUs)"
    )
    ap.add_argument(
        "--cpus-per-trial", type=float, default=1.0, help="CPUs Ray books for each trial, 0.1-64 (default 1)"
    )
    ap.add_argument(
        "--address",
        help="the Ray cluster: auto (the one this machine joined with `ray start`), HOST:PORT or ray://HOST:PORT "
        "(default: a local Ray started in this process)",
    )
    ap.add_argument(
        "--storage", type=Path, default=DEFAULT_STORAGE, help=f"where trials write (default {DEFAULT_STORAGE}/; on "
        "a cluster a folder every machine sees)",
    )  # fmt: skip
    ap.add_argument("--name", help="the sweep's folder in --storage (default: ALGO)")
    ap.add_argument(
        "--overwrite", action="store_true", help="--storage/--name holds a sweep: delete it and start again"
    )
    args = ap.parse_args(argv)
    ranges = (("samples", 1, 10_000), ("seeds", 1, 100), ("max_concurrent", 1, 10_000), ("timesteps", 1, 10**10),
              ("n_envs", 1, 4096), ("eval_freq", 1, 10**10))  # fmt: skip
    for name, lo, hi in ranges:
        v = getattr(args, name)
        if v is not None and not lo <= v <= hi:
            ap.error(f"--{name.replace('_', '-')} must be within [{lo}, {hi}], got {v}")
    if args.seed < 0:
        ap.error(f"--seed must be >= 0, got {args.seed}")
    if not (math.isfinite(args.cpus_per_trial) and 0.1 <= args.cpus_per_trial <= 64):
        ap.error(f"--cpus-per-trial must be within [0.1, 64], got {args.cpus_per_trial}")
    if not (math.isfinite(args.eval_episode_s) and 6.0 <= args.eval_episode_s <= 600.0):
        ap.error(f"--eval-episode-s must be within [6, 600] s, got {args.eval_episode_s}")
    try:
        cluster.parse_address(args.address)
    except cluster.ClusterError as e:
        ap.error(str(e))
    args.name = args.name or args.algo
    if not args.name or "/" in args.name or args.name in (".", ".."):
        ap.error(f"--name must be a folder name (no '/'), got {args.name!r}")
    return args


# --- the search space -------------------------------------------------------------------------------------------


def _number(value, what: str) -> float:
    if isinstance(value, bool) or not isinstance(value, int | float) or not math.isfinite(value):
        raise UsageError(f"{what} must be a finite number, got {value!r}")
    return float(value)


def parse_distribution(key: str, value, where: str):
    """One value of a search space: ``("fixed", value)`` or ``(kind, bounds-or-choices)`` for the forms
    :data:`DISTRIBUTIONS`; UsageError naming ``key`` and ``where`` if malformed."""
    if not (isinstance(value, dict) and len(value) == 1 and next(iter(value)) in DISTRIBUTIONS):
        return ("fixed", value)
    kind, arg = next(iter(value.items()))
    what = f"{where}: {key}: {{{kind}: ...}}"
    if kind == "choice":
        if not isinstance(arg, list) or not arg:
            raise UsageError(f"{what} takes a non-empty list of values, got {arg!r}")
        return ("choice", list(arg))
    if not isinstance(arg, list) or len(arg) != 2:
        raise UsageError(f"{what} takes [LOW, HIGH], got {arg!r}")
    lo, hi = (_number(v, what) for v in arg)
    if not lo < hi:
        raise UsageError(f"{what} needs LOW < HIGH, got [{arg[0]}, {arg[1]}]")
    if kind == "loguniform" and lo <= 0:
        raise UsageError(f"{what} needs 0 < LOW, got {arg[0]}")
    if kind == "randint" and not (lo == int(lo) and hi == int(hi)):
        raise UsageError(f"{what} takes whole numbers, got [{arg[0]}, {arg[1]}]")
    return (kind, (lo, hi))


def read_space(path: Path, algo: str) -> dict:
    """The search space file's section of the env id: key -> :func:`parse_distribution`'s pair."""
    try:
        doc = zoo.read_hyperparams(path, trained.ENV_ID)
    except ValueError as e:
        raise UsageError(f"--space: {e}") from None
    if not doc:
        raise UsageError(f"--space {path}: its {trained.ENV_ID} section names no hyperparameter")
    return {k: parse_distribution(k, v, f"--space {path}") for k, v in doc.items()}


def check_space(space: dict, base: dict, algo: str, space_path: Path) -> None:
    """Every name of the space is a hyperparameter of ``algo`` (train.py's own check, on the base file's section
    with each searched name set to one of its values); UsageError in one line before any trial starts."""
    sample = {k: v if kind == "fixed" else v[0] for k, (kind, v) in space.items()}  # a value each, to name-check
    try:
        train.resolve({**base, **sample}, trained.algo_class(algo))
    except UsageError as e:
        raise UsageError(f"--space {space_path}: {e}") from None


def tune_space(space: dict) -> dict:
    """The searched names as Ray Tune's sampling objects (Optuna's distributions through Tune's OptunaSearch)."""
    from ray import tune

    make = {
        "uniform": lambda b: tune.uniform(*b),
        "loguniform": lambda b: tune.loguniform(*b),
        "randint": lambda b: tune.randint(int(b[0]), int(b[1]) + 1),  # Tune's upper end is left out
        "choice": tune.choice,
    }
    return {k: make[kind](v) for k, (kind, v) in space.items() if kind != "fixed"}


# --- the table --------------------------------------------------------------------------------------------------


def _iqm_rows(x: np.ndarray) -> np.ndarray:
    """:func:`iqm` of each row of ``x``: sorted, ``int(n / 4)`` values cut from each end (scipy's trim_mean)."""
    n = x.shape[-1]
    cut = int(0.25 * n)
    return np.sort(x, axis=-1)[..., cut : n - cut].mean(axis=-1)


def iqm(x) -> float:
    """The interquartile mean: the mean of the middle 50 % (rliable's ``IQM``; scipy's ``trim_mean(x, 0.25)``)."""
    return float(_iqm_rows(np.asarray(x, dtype=float)))


def bootstrap_iqm(x, reps: int = BOOTSTRAP_REPS, seed: int = 0) -> tuple[float, float]:
    """95 % percentile-bootstrap interval of :func:`iqm` over the seeds ``x`` (resampled with replacement)."""
    x = np.asarray(x, dtype=float)
    rng = np.random.default_rng(seed)
    stats = _iqm_rows(x[rng.integers(0, x.size, (reps, x.size))])
    lo, hi = np.percentile(stats, [2.5, 97.5])
    return float(lo), float(hi)


def config_key(config: dict) -> str:
    """A configuration without its repeat index, as a canonical string (its seeds share it)."""
    return json.dumps({k: v for k, v in sorted(config.items()) if k != TRIAL_INDEX}, default=str)


def summarise(trials: list[dict], seed0: int) -> list[dict]:
    """Per configuration, best first: its seeds' last held-out change [%], their IQM with its 95 % bootstrap
    interval, and their mean. ``trials``: dicts with ``config``, ``change_pct`` (None if the trial failed)."""
    groups: dict[str, list[dict]] = {}
    for t in trials:
        groups.setdefault(config_key(t["config"]), []).append(t)
    rows = []
    for key, ts in groups.items():
        ts = sorted(ts, key=lambda t: t["config"].get(TRIAL_INDEX, 0))
        done = [t["change_pct"] for t in ts if t["change_pct"] is not None]
        row = {
            "config": json.loads(key),
            "seeds": [seed0 + t["config"].get(TRIAL_INDEX, 0) for t in ts],
            "change_pct": [t["change_pct"] for t in ts],
            "finished": len(done),
        }
        if done:
            lo, hi = bootstrap_iqm(done)
            row.update({"iqm_pct": iqm(done), "ci95_pct": [lo, hi], "mean_pct": float(np.mean(done))})
        rows.append(row)
    return sorted(rows, key=lambda r: r.get("iqm_pct", math.inf))


def write_table(rows: list[dict], path: Path) -> Path:
    import csv
    import io as _io

    names = sorted({k for r in rows for k in r["config"]})
    buf = _io.StringIO(newline="")
    w = csv.writer(buf)
    w.writerow([*names, "seeds", "finished", "heldout_change_pct_per_seed", "iqm_pct", "ci95_low_pct", "ci95_high_pct",
                "mean_pct"])  # fmt: skip
    for r in rows:
        ci = r.get("ci95_pct", [None, None])
        per_seed = " ".join("failed" if c is None else f"{c:.3f}" for c in r["change_pct"])
        w.writerow([*(r["config"].get(n) for n in names), " ".join(map(str, r["seeds"])), r["finished"], per_seed,
                    r.get("iqm_pct"), ci[0], ci[1], r.get("mean_pct")])  # fmt: skip
    return io.write_text(path, buf.getvalue())


def print_table(rows: list[dict], metric_note: str) -> None:
    print(f"\n{metric_note}")
    print(f"{'rank':>4} {'IQM %':>8} {'95 % CI %':>17} {'mean %':>8} {'seeds':>5}  configuration")
    for i, r in enumerate(rows, 1):
        if "iqm_pct" in r:
            ci = f"[{r['ci95_pct'][0]:+.2f}, {r['ci95_pct'][1]:+.2f}]"
            print(f"{i:4d} {r['iqm_pct']:+8.2f} {ci:>17} {r['mean_pct']:+8.2f} {r['finished']:5d}  {r['config']}")
        else:
            print(f"{i:4d} {'-':>8} {'-':>17} {'-':>8} {0:5d}  {r['config']} (every seed failed)")


def best_hyperparams(base_path: Path, config: dict, path: Path) -> Path:
    """``best_hyperparams.yml``: the base file's section with ``config`` applied, in rl-zoo3's format (with the
    base file's ``nss-gym:`` section), for ``train.py --hyperparams-file``."""
    import yaml

    hp = zoo.read_hyperparams(base_path, trained.ENV_ID)
    own = {k: hp.pop(k) for k in zoo.OWN_SECTION_KEYS if k in hp}
    doc = {trained.ENV_ID: {**hp, **config}}
    if own:
        doc[zoo.OWN_SECTION] = {trained.ENV_ID: own}
    head = f"# sweep.py's best configuration (lowest IQM of the held-out change over seeds) on top of {base_path}\n"
    return io.write_text(path, head + yaml.safe_dump(doc, sort_keys=False))


# --- the trials -------------------------------------------------------------------------------------------------


def trial_argv(settings: dict, config: dict) -> list[str]:
    """train.py's command line for a fresh trial of ``config`` (its seed from the repeat index)."""
    seed = settings["seed"] + int(config.get(TRIAL_INDEX, 0))
    argv = ["--algo", settings["algo"], "--seed", str(seed), "--hyperparams-file", settings["hyperparams_file"]]
    overrides = [f"{k}:{json.dumps(v, default=lambda x: x.item())}" for k, v in config.items() if k != TRIAL_INDEX]
    argv += ["--hyperparams", *overrides] if overrides else []
    return argv + common_argv(settings)


def common_argv(settings: dict) -> list[str]:
    # one torch thread a trial: Ray books --cpus-per-trial for it, and train.py's default would take every core
    argv = ["--eval-episode-s", str(settings["eval_episode_s"]), "--checkpoint-freq", str(10**10), "--no-progress",
            "--threads", "1"]  # fmt: skip
    for flag, key in (("--timesteps", "timesteps"), ("--n-envs", "n_envs"), ("--eval-freq", "eval_freq")):
        if settings[key] is not None:
            argv += [flag, str(settings[key])]
    return argv


def restore_run(checkpoint_dir: Path, out: Path) -> Path:
    """Put a trial's checkpoint back in its run folder ``out``: the run's files as they were then, the model in
    ``checkpoints/``; returns that model's path (for ``train.py --resume``)."""
    out.mkdir(parents=True, exist_ok=True)
    for name in RUN_FILES:
        src = checkpoint_dir / name
        if src.is_file():
            io.write_bytes(out / name, src.read_bytes())
        else:
            (out / name).unlink(missing_ok=True)  # written after the checkpoint: not part of the run it goes on
    steps = trained.model_meta(checkpoint_dir / CHECKPOINT_MODEL)["num_timesteps"]
    model = out / "checkpoints" / f"sweep_{steps}_steps.zip"
    io.write_bytes(model, (checkpoint_dir / CHECKPOINT_MODEL).read_bytes())
    buffer = trained.replay_buffer_path(checkpoint_dir / CHECKPOINT_MODEL)
    if buffer.is_file():
        io.write_bytes(trained.replay_buffer_path(model), buffer.read_bytes())
    return model


def run_trial(config: dict, settings: dict) -> None:
    """One Tune trial: train.py's training of ``config``, reporting every held-out evaluation with a checkpoint;
    restored by Tune, it resumes from its last checkpoint (``train.py --resume``)."""
    from ray import tune

    out = Path(settings["storage"]) / "runs" / tune.get_context().get_trial_id()
    checkpoint = tune.get_checkpoint()
    if checkpoint is not None:
        with checkpoint.as_directory() as d:
            model = restore_run(Path(d), out)
            metrics = json.loads((Path(d) / CHECKPOINT_METRICS).read_text())
        total = settings["timesteps"] or trained.read_run_file(out / "run.yml")["total_timesteps"]
        if metrics["timesteps"] >= total:  # its last evaluation was checkpointed before the driver died: it is done
            tune.report(metrics)
            return
        argv = ["--resume", str(model), *common_argv(settings)]
    else:
        if out.exists():  # a trial that failed before its first report: its folder holds nothing to keep
            shutil.rmtree(out)
        argv = [*trial_argv(settings, config), "--out", str(out)]

    def report(model, change_pct) -> None:
        run = trained.read_run_file(out / "run.yml")
        replay = hasattr(model, "replay_buffer")
        with tempfile.TemporaryDirectory(prefix="nss-sweep-") as d:
            trained.save_model(model, Path(d) / CHECKPOINT_MODEL, env_kwargs=run["env_kwargs"], replay_buffer=replay)
            for name in RUN_FILES:
                if (out / name).is_file():
                    shutil.copy2(out / name, Path(d) / name)
            metrics = {METRIC: float(np.mean(change_pct)), "timesteps": int(model.num_timesteps)}
            (Path(d) / CHECKPOINT_METRICS).write_text(json.dumps(metrics))
            tune.report(metrics, checkpoint=tune.Checkpoint.from_directory(d))

    train.train(train.parse_args(argv), on_evaluation=report)


# --- the driver -------------------------------------------------------------------------------------------------


def settings_of(args, space_path: Path, base_path: Path, space: dict) -> dict:
    """What the sweep is (written to sweep.yml): a resumed sweep must be this one."""
    return {
        "algo": args.algo,
        "samples": args.samples,
        "seeds": args.seeds,
        "seed": args.seed,
        "space_file": str(space_path),
        "space": {k: [kind, v if not isinstance(v, tuple) else list(v)] for k, (kind, v) in space.items()},
        "hyperparams_file": str(base_path),
        "timesteps": args.timesteps,
        "n_envs": args.n_envs,
        "eval_freq": args.eval_freq,
        "eval_episode_s": args.eval_episode_s,
        "storage": str(args.storage.resolve() / args.name),
    }


#: What sweep.py writes in a sweep's folder: its record and tables at the top, Ray Tune's experiment folder, and
#: the trials' train.py run folders under runs/ (each holding train.py's own files alone)
SWEEP_OWN_FILES = (SWEEP_FILE, "table.csv", "table.json", "best_hyperparams.yml")
SWEEP_OWN_DIRS = ("experiment",)


def sweep_files(folder: Path) -> tuple[list[Path], list[Path]]:
    """(sweep.py's own top-level entries in ``folder``, every file in it sweep.py and train.py did not write)."""
    own, foreign = [], []
    for p in sorted(folder.iterdir()):
        if (p.is_file() and p.name in SWEEP_OWN_FILES) or (p.is_dir() and p.name in SWEEP_OWN_DIRS):
            own.append(p)
        elif p.is_dir() and p.name == "runs":
            own.append(p)
            for trial in sorted(p.iterdir()):
                if trial.is_dir():
                    foreign += train.run_files(trial)[1]
                else:
                    foreign.append(trial)
        else:
            foreign += [p] if p.is_file() else [q for q in sorted(p.rglob("*")) if q.is_file()] or [p]
    return own, foreign


def prepare(args) -> tuple[dict, dict, Path, str]:
    """Every check before Ray starts: the files, the space's names, the folder. Returns (settings, the space, the
    sweep's folder, what to do with it: "new", "resume" or "overwrite" -- deleted only once Ray is up)."""
    import yaml

    space_path = (args.space or zoo.HYPERPARAMS_DIR / f"{args.algo}_search.yml").resolve()
    base_path = (args.hyperparams_file or train.HYPERPARAMS[args.algo]).resolve()
    space = read_space(space_path, args.algo)
    try:
        base = train.load_hyperparams(base_path, args.algo, trained.ENV_ID)
    except UsageError as e:
        raise UsageError(f"--hyperparams-file: {e}") from None
    check_space(space, base, args.algo, space_path)
    if all(kind == "fixed" for kind, _ in space.values()):
        raise UsageError(f"--space {space_path}: every value is fixed: give at least one distribution to search")
    settings = settings_of(args, space_path, base_path, space)
    folder = Path(settings["storage"])
    try:
        io.check_output_folder(folder, "--storage")
    except ValueError as e:
        raise UsageError(str(e)) from None
    record = folder / SWEEP_FILE
    action = "new"
    if folder.is_dir() and any(folder.iterdir()):
        if not record.is_file():
            raise UsageError(f"{folder} is not empty and holds no {SWEEP_FILE}: give another --name or --storage")
        if args.overwrite:
            _, foreign = sweep_files(folder)
            if foreign:
                shown = ", ".join(str(p.relative_to(folder)) for p in foreign[:5]) + (
                    " ..." if len(foreign) > 5 else ""
                )
                raise UsageError(
                    f"{folder} holds {len(foreign)} file(s) sweep.py did not write ({shown}): --overwrite deletes "
                    "only a sweep's own files, so move them or give another --name or --storage"
                )
            action = "overwrite"
        else:
            before = yaml.safe_load(record.read_text())
            diffs = [k for k in settings if json.dumps(before.get(k)) != json.dumps(settings[k])]
            if diffs:
                raise UsageError(
                    f"{folder} holds another sweep (it differs in {', '.join(diffs)}): give --overwrite to delete it "
                    "and start again, or another --name"
                )
            action = "resume"
    return settings, space, folder, action


def fit(tuner) -> tuple:
    """``tuner.fit()``'s ResultGrid, and whether Ctrl-C (SIGINT) stopped it. Tune catches the first SIGINT in a
    handler of its own that ends the sweep and puts back the handler it found, which it otherwise leaves in place:
    so a sentinel handler put there before is back exactly when the sweep was interrupted. (With
    TUNE_DISABLE_SIGINT_HANDLER set, Ctrl-C is a KeyboardInterrupt here, once Tune has saved its state as it goes.)"""
    import threading

    if threading.current_thread() is not threading.main_thread():  # no handler can be set: Tune sets none either
        return tuner.fit(), False

    def sentinel(signum, frame):  # a second Ctrl-C, after Tune's handler is gone: Python's own behaviour
        raise KeyboardInterrupt

    previous = signal.signal(signal.SIGINT, sentinel)
    try:
        grid = tuner.fit()
        return grid, signal.getsignal(signal.SIGINT) is sentinel
    except KeyboardInterrupt:
        return None, True
    finally:
        signal.signal(signal.SIGINT, previous)


def make_tuner(args, settings: dict, space: dict, folder: Path, exp: Path, resume: bool, ray):
    """Ray Tune's Tuner of the sweep: restored from ``exp`` when resuming one Tune can restore, else a new one (its
    record, sweep.yml, written first) over ``space``, seeds repeated per configuration."""
    import yaml
    from ray import tune
    from ray.tune.search import Repeater
    from ray.tune.search.optuna import OptunaSearch

    # the trials run in Ray's workers, which import neither this script nor train.py: both go by value
    for module in (train, sys.modules[__name__]):
        if module.__name__ != "__main__":
            ray.cloudpickle.register_pickle_by_value(module)
    trainable = tune.with_resources(tune.with_parameters(run_trial, settings=settings), {"cpu": args.cpus_per_trial})
    if resume and tune.Tuner.can_restore(str(exp)):
        print(f"resuming the sweep in {folder}", file=sys.stderr)
        return tune.Tuner.restore(str(exp), trainable, resume_unfinished=True, resume_errored=True)
    folder.mkdir(parents=True, exist_ok=True)
    io.write_text(folder / SWEEP_FILE, yaml.safe_dump(settings, sort_keys=False))
    fixed = {k: v for k, (kind, v) in space.items() if kind == "fixed"}
    searcher = Repeater(OptunaSearch(metric=METRIC, mode="min", seed=args.seed), repeat=args.seeds)
    return tune.Tuner(
        trainable,
        param_space={**fixed, **tune_space(space)},
        tune_config=tune.TuneConfig(
            search_alg=searcher,
            num_samples=args.samples * args.seeds,
            max_concurrent_trials=args.max_concurrent,
            reuse_actors=True,  # a trial's worker goes on to the next: torch, SB3 and the compiled core loaded
        ),
        run_config=tune.RunConfig(
            name=exp.name,
            storage_path=str(folder),
            checkpoint_config=tune.CheckpointConfig(num_to_keep=1),
            failure_config=tune.FailureConfig(max_failures=1),
            verbose=1,
        ),
    )


def report(grid, seed: int, settings: dict, folder: Path, exp: Path) -> int:
    """The finished sweep's table (printed, and table.csv, table.json, best_hyperparams.yml in ``folder``); the
    exit code: 1 if every trial failed."""
    trials = []
    for r in grid:
        change = r.metrics.get(METRIC) if r.error is None and r.metrics else None
        config = {k: v.item() if isinstance(v, np.generic) else v for k, v in r.config.items()}  # numpy's to Python's
        trials.append({"config": config, "change_pct": None if change is None else float(change)})
    rows = summarise(trials, seed)
    print_table(rows, f"held-out Wk change vs passive-optimum [%], last evaluation, over seeds: {folder}")
    written = [write_table(rows, folder / "table.csv")]
    if rows and "iqm_pct" in rows[0]:
        best = folder / "best_hyperparams.yml"
        written.append(best_hyperparams(Path(settings["hyperparams_file"]), rows[0]["config"], best))
    io.write_json(folder / "table.json", rows)
    print("wrote " + ", ".join(str(p) for p in [*written, folder / "table.json"]))
    failed = sum(t["change_pct"] is None for t in trials)
    if failed:
        print(f"sweep.py: {failed} of {len(trials)} trials failed (see {exp})", file=sys.stderr)
    return 1 if failed == len(trials) else 0


def main(argv=None) -> int:
    args = parse_args(argv)
    try:
        cluster.require_ray("sweep.py")
        settings, space, folder, action = prepare(args)
        ray = cluster.init(args.address, "sweep.py")
    except (UsageError, cluster.ClusterError) as e:
        print(f"sweep.py: error: {' '.join(str(e).split())}", file=sys.stderr)
        return 2
    if action == "overwrite":  # every check has passed and Ray is up: the old sweep's own files go only now
        own, foreign = sweep_files(folder)
        if foreign:
            print(
                f"sweep.py: error: {folder} now holds files sweep.py did not write: {foreign[0]} ...", file=sys.stderr
            )
            return 2
        for p in own:
            if p.is_dir():
                shutil.rmtree(p)
            else:
                p.unlink()
        print(
            f"--overwrite: deleted the sweep that was in {folder} ({', '.join(p.name for p in own)})", file=sys.stderr
        )
    exp = folder / "experiment"
    tuner = make_tuner(args, settings, space, folder, exp, action == "resume", ray)
    grid, interrupted = fit(tuner)
    if interrupted:
        again = shlex.join(["python", "sweep.py", *(sys.argv[1:] if argv is None else argv)])
        print(
            f"sweep.py: interrupted; Ray Tune saved the sweep's state in {exp}: the same command resumes it "
            f"({again}). No table is written until every trial has ended.",
            file=sys.stderr,
        )
        return 130
    return report(grid, args.seed, settings, folder, exp)


if __name__ == "__main__":
    sys.exit(main())
