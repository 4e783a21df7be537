"""Train an agent on NSSSeat-v0 -- PPO or SAC (stable-baselines3), TQC, CrossQ or RecurrentPPO (``ppo_lstm``,
sb3-contrib) -- over the batched core with no subprocesses.

    python train.py --algo sac --out runs/sac                 # the defaults of agents/hyperparams/sac.yml
    python train.py --algo ppo --timesteps 200000 --n-envs 16 --seed 1 --out runs/ppo-short
    python train.py --algo sac --hyperparams learning_rate:1e-4 gamma:0.99 --out runs/sac-lr
    python train.py --resume runs/sac/checkpoints/rl_model_100000_steps.zip   # continue a run

The run folder (--out) gets: ``run.yml`` (what was trained, with which env arguments and hyperparameters),
TensorBoard logs in ``tb/``, checkpoints in ``checkpoints/`` every --checkpoint-freq steps, ``best_model.zip``
(kept by an EvalCallback on held-out roads every --eval-freq steps), ``final_model.zip``, each with its
VecNormalize statistics inside the zip (see agents/trained.py), ``evaluations.npz``, ``heldout.csv`` and
``learning_curve.png``. Every file is written to a temporary name and renamed, so a kill leaves the previous
version, never half a file. An existing run folder is refused unless ``--resume`` (continue it) or
``--overwrite`` (delete it and start again).
Ctrl-C (or SIGTERM) stops at the next step -- an evaluation under way finishes first -- saves a checkpoint
and prints the command that resumes from it; a second Ctrl-C while it saves is ignored.

The held-out roads: Table 2's 12 cells (classes A-D at the paper's speeds x 60/75/90 kg) on road realisations
seeded ``(VALIDATION_SEED, class, mass index)``; training draws its roads from the env's generator and
``eval.py`` uses the study's seeds (base 2020), so neither is seen in validation.
"""

from __future__ import annotations

import argparse
import inspect
import json
import math
import os
import re
import signal
import sys
import threading
import time
from pathlib import Path
from types import SimpleNamespace

import numpy as np

from agents import trained, zoo
from agents.critic_state import deployable
from nss_gym import io

#: the hyperparameter file of each algorithm, in rl-zoo3's format (agents/zoo.py)
HYPERPARAMS = {algo: zoo.hyperparams_file(algo) for algo in trained.ALGOS}
VALIDATION_SEED = 8608
#: env steps between held-out evaluations and between checkpoints, unless given (or kept by the resumed run)
EVAL_FREQ, CHECKPOINT_FREQ = 50_000, 100_000
#: train.py's default torch threads: the cores this process may use, at most this many. Chosen: ppo.yml's
#: 2,048-4,096-sample batches over 128 envs trained 1.13-1.41x faster on 2 threads than on 1 (three settings, on
#: 2 cores, with bench.training_rate); more than 2 was not measured (no larger machine here)
MAX_DEFAULT_THREADS = 2


def default_threads() -> int:
    """The cores this process may run on (its affinity where the OS tells it), at most MAX_DEFAULT_THREADS."""
    cores = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else (os.cpu_count() or 1)
    return max(1, min(cores, MAX_DEFAULT_THREADS))


MASSES_KG = (60.0, 75.0, 90.0)
#: keys of a hyperparameter section that are train.py's own, not the algorithm's constructor arguments
OWN_KEYS = ("n_envs", "n_timesteps", "policy", "normalize", "env_kwargs", "deploy_env_kwargs", "critic_state")


class UsageError(ValueError):
    """Bad arguments or files: reported in one line, exit status 2."""


def parse_args(argv):
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument(
        "--algo",
        choices=trained.ALGOS,
        help="the algorithm, by rl-zoo3's name (ppo_lstm: sb3-contrib's RecurrentPPO); required unless --resume",
    )
    ap.add_argument("--timesteps", type=int, help="total env steps of the run (default: n_timesteps in the yml)")
    ap.add_argument("--n-envs", type=int, help="plants stepped together, 1-4096 (default: n_envs in the yml)")
    ap.add_argument("--seed", type=int, default=0, help="seed of the env's generators and the networks (>= 0)")
    ap.add_argument("--out", type=Path, help="run folder (default runs/ALGO-seedS; with --resume the run's)")
    ap.add_argument("--resume", type=Path, help="continue from this saved model zip (its run.yml is reused)")
    ap.add_argument(
        "--init-from",
        type=Path,
        help="start a new run from this model zip's weights and VecNormalize statistics (fine-tuning: the yml's "
        "hyperparameters and env arguments, step count from 0)",
    )
    ap.add_argument(
        "--hyperparams",
        nargs="+",
        action="extend",
        default=[],
        metavar="KEY:VALUE",
        help="override the yml, values as YAML (the flag may be repeated; a key given twice is refused)",
    )
    ap.add_argument(
        "--hyperparams-file",
        type=Path,
        help="a hyperparameter yml in rl-zoo3's format (default: agents/hyperparams/ALGO.yml)",
    )
    ap.add_argument(
        "--eval-freq",
        type=int,
        help=f"env steps between evaluations on held-out roads (default: {EVAL_FREQ}; with --resume the run's); "
        "a run also ends with one",
    )
    ap.add_argument(
        "--checkpoint-freq",
        type=int,
        help=f"env steps between checkpoints (default: {CHECKPOINT_FREQ}; with --resume the run's)",
    )
    ap.add_argument("--eval-episode-s", type=float, default=20.0, help="length of each held-out episode [s], 6-600")
    ap.add_argument(
        "--threads",
        type=int,
        default=default_threads(),
        help=f"torch threads, 1-64 (default {default_threads()}: this machine's cores, at most {MAX_DEFAULT_THREADS})",
    )
    ap.add_argument("--no-progress", action="store_true", help="no progress bar")
    ap.add_argument("--verbose", type=int, default=0, choices=(0, 1, 2), help="SB3 verbosity")
    ap.add_argument(
        "--overwrite",
        action="store_true",
        help="--out holds a run: delete it and start again (with --resume: go on although the env arguments differ)",
    )
    ap.add_argument(
        "--allow-pickle",
        action="store_true",
        help="read an older run's pickles (X_vecnormalize.pkl, a .pkl replay buffer): a pickle runs code, "
        "so only for files you made or trust",
    )
    args = ap.parse_args(argv)
    if args.algo is None and args.resume is None:
        ap.error("--algo is required (or --resume PATH)")
    if args.init_from is not None and args.resume is not None:
        ap.error("--init-from starts a new run and --resume continues one: give one of them")
    for name, lo, hi in (("timesteps", 1, 10**10), ("n_envs", 1, 4096), ("threads", 1, 64)):
        v = getattr(args, name)
        if v is not None and not lo <= v <= hi:
            ap.error(f"--{name.replace('_', '-')} must be within [{lo}, {hi}], got {v}")
    if args.seed < 0:
        ap.error(f"--seed must be >= 0, got {args.seed}")
    for name in ("eval_freq", "checkpoint_freq"):
        if getattr(args, name) is not None and getattr(args, name) < 1:
            ap.error(f"--{name.replace('_', '-')} must be >= 1 env step, got {getattr(args, name)}")
    if not (math.isfinite(args.eval_episode_s) and 6.0 <= args.eval_episode_s <= 600.0):
        ap.error(f"--eval-episode-s must be within [6, 600] s, got {args.eval_episode_s}")
    return args


def parse_overrides(items: list[str]) -> dict:
    import yaml

    out = {}
    for item in items:
        key, sep, value = item.partition(":")
        if not sep or not key:
            raise UsageError(f"--hyperparams takes KEY:VALUE pairs, got {item!r}")
        if key in out:
            raise UsageError(f"--hyperparams {key} is given twice: give it once")
        try:
            out[key] = yaml.safe_load(value)
        except yaml.YAMLError as e:
            first = str(e).splitlines()[0] if str(e) else type(e).__name__
            raise UsageError(f"--hyperparams {key}: {value!r} is not a YAML value ({first})") from None
        if isinstance(out[key], str):  # YAML 1.1 reads 1e-4 (no dot) as a string
            try:
                out[key] = float(out[key])
            except ValueError:
                pass
    return out


def load_hyperparams(path: Path, algo: str, env_id: str) -> dict:
    """The env id's section of a hyperparameter file (agents.zoo.read_hyperparams), a usage error if bad."""
    try:
        return zoo.read_hyperparams(path, env_id, algo)
    except ValueError as e:
        raise UsageError(str(e)) from None


def resolve(hp: dict, algo_cls) -> dict:
    """The hyperparameters (yml section with the overrides applied), checked against the algorithm's constructor."""
    valid = {k for k in inspect.signature(algo_cls.__init__).parameters if not k.startswith("_")}  # SB3's private
    valid -= {"self", "env", "policy", "device", "seed"}
    unknown = set(hp) - valid - set(OWN_KEYS)
    if unknown:
        raise UsageError(
            f"unknown hyperparameters for {algo_cls.__name__}: {sorted(unknown)}; "
            f"valid: {', '.join(sorted(valid | set(OWN_KEYS)))}"
        )
    for key in ("env_kwargs", "deploy_env_kwargs"):
        if not isinstance(hp.get(key, {}), dict):
            raise UsageError(f"{key} must be a mapping of NSSSeat-v0 arguments")
    try:
        return {**hp, "normalize": zoo.normalize_setting(hp.get("normalize", True), "the hyperparameters")}
    except ValueError as e:
        raise UsageError(str(e)) from None


#: What each numeric hyperparameter means, as the range it must lie in: (low, high, low open, high open, whole).
#: SB3 takes most of these unchecked and fails mid-run (gamma 2.5 or nan: NaN actions after the first rollout;
#: n_epochs 0: an UnboundLocalError) or trains nonsense (clip_range -1); train.py refuses them first.
MEANINGS = {
    "gamma": (0.0, 1.0, True, False, False),
    "gae_lambda": (0.0, 1.0, False, False, False),
    "tau": (0.0, 1.0, True, False, False),
    "learning_rate": (0.0, 1.0, False, False, False),  # 0 freezes the weights (a check, a fine-tune's head start)
    "clip_range": (0.0, 1.0, True, False, False),
    "clip_range_vf": (0.0, math.inf, True, True, False),
    "vf_coef": (0.0, 1e3, False, False, False),
    "max_grad_norm": (0.0, 1e6, True, False, False),
    "target_kl": (0.0, 10.0, True, False, False),
    "n_steps": (1, 10**7, False, False, True),
    "n_epochs": (1, 10**4, False, False, True),
    "batch_size": (2, 10**7, False, False, True),
    "buffer_size": (1, 10**9, False, False, True),
    "learning_starts": (0, 10**10, False, False, True),
    "train_freq": (1, 10**7, False, False, True),
    "target_update_interval": (1, 10**7, False, False, True),
    "policy_delay": (1, 10**4, False, False, True),
    "top_quantiles_to_drop_per_net": (0, 10**3, False, False, True),
    "sde_sample_freq": (-1, 10**7, False, False, True),
}


def check_meanings(hp: dict) -> None:
    """Every hyperparameter of :data:`MEANINGS` within its range (``lin_X``'s X for a schedule), the entropy
    coefficient a number >= 0 (or SAC's ``auto``/``auto_X``) and gradient_steps >= 1 or -1; UsageError naming the
    first that is not, before any env, model or folder is made."""

    def bad(name, value, why):
        raise UsageError(f"hyperparameter {name} must be {why}, got {value!r}")

    for name, (lo, hi, lo_open, hi_open, whole) in MEANINGS.items():
        if name not in hp or (hp[name] is None and name in ("clip_range_vf", "target_kl")):
            continue
        value = x = hp[name]
        if isinstance(value, str) and value.startswith("lin_") and name in ("learning_rate", "clip_range"):
            x = value[4:]  # a schedule: its start
        elif name == "train_freq" and isinstance(value, list | tuple) and len(value) == 2:
            x = value[0]  # (N, "step")
        v = _number(x)
        left, right = "(" if lo_open else "[", ")" if hi_open else "]"
        why = f"{'a whole number' if whole else 'a number'} within {left}{lo:g}, {hi:g}{right}"
        inside = (v > lo if lo_open else v >= lo) and (v < hi if hi_open else v <= hi)  # False for nan
        if not inside or (whole and v != int(v)):
            bad(name, value, why)
    if "ent_coef" in hp:
        e = hp["ent_coef"]
        auto = isinstance(e, str) and (e == "auto" or (e.startswith("auto_") and _number(e[5:]) > 0))
        if not (auto or (not isinstance(e, str) and _number(e) >= 0)):
            bad("ent_coef", e, "a number >= 0 (or auto / auto_X for an off-policy learner)")
    if "gradient_steps" in hp:
        g = hp["gradient_steps"]
        if isinstance(g, bool) or not isinstance(g, int) or not (g >= 1 or g == -1):
            bad("gradient_steps", g, "a whole number >= 1, or -1 (as many as env steps collected)")


def _number(x) -> float:
    """``x`` as a finite float, else nan (a bool, a string that is no number, inf)."""
    try:
        v = float(x) if not isinstance(x, bool) else math.nan
    except (TypeError, ValueError):
        return math.nan
    return v if math.isfinite(v) else math.nan


def count(value, name: str, most: int) -> int:
    """A positive whole number from the yml or --hyperparams (``2e6`` is read as 2000000); UsageError otherwise."""
    try:
        v = float(value) if not isinstance(value, bool) else math.nan
    except (TypeError, ValueError):
        v = math.nan
    if not (math.isfinite(v) and v == int(v) and 1 <= v <= most):
        raise UsageError(f"{name} must be a whole number within [1, {most}], got {value!r}")
    return int(v)


def schedule(value, name: str):
    """rl-zoo3's ``lin_X`` (agents.trained.schedule), with a bad X a usage error."""

    try:
        return trained.schedule(value, name)
    except ValueError as e:
        raise UsageError(str(e)) from None


def policy_kwargs(pk: dict | str | None) -> dict:
    """The yml's policy_kwargs -- a mapping, or rl-zoo3's "dict(...)" string -- with activation_fn turned into
    its class (agents.trained.policy_kwargs), a usage error if bad."""

    try:
        return trained.policy_kwargs(pk)
    except ValueError as e:
        raise UsageError(str(e)) from None


#: What the held-out judge (the EvalCallback that picks best_model.zip, and heldout.csv) fixes whatever the
#: training randomises (agents.trained.JUDGED_ON: the nominal plant and valve, clean sensors).
JUDGED_ON = trained.JUDGED_ON


def validation_scenarios(road_classes: str = "ABCD") -> list[dict]:
    """The held-out evaluation set: Table 2's cells on roads no training episode and no eval.py run uses."""
    from nss_gym.envs.core import CLASS_SPEEDS_KMH

    return [
        {
            "road_class": c,
            "speed_kmh": CLASS_SPEEDS_KMH[c],
            "mass_kg": m,
            "bump": False,
            "road_seed": (VALIDATION_SEED, "ABCDEFGH".index(c), j),
        }
        for c in road_classes
        for j, m in enumerate(MASSES_KG)
    ]


def make_envs(
    n_envs: int,
    env_kwargs: dict,
    normalize,
    seed: int,
    gamma: float,
    eval_episode_s: float,
    deploy: dict | None = None,
    critic: bool = False,
):
    """The training VecEnv (VecMonitor, VecNormalize) and the held-out one (statistics frozen, raw reward).

    The held-out env runs the agent as it is deployed: ``env_kwargs`` updated with ``deploy`` (the
    ``deploy_env_kwargs`` of the yml, e.g. the guard on and the training-only penalties off). ``critic``: both
    observations end with the plant's state (:func:`agents.critic_state.with_critic_state`), for the critic."""
    from stable_baselines3.common.vec_env import VecMonitor, VecNormalize

    from nss_gym.envs import NSSSeatSB3VecEnv

    try:
        venv = NSSSeatSB3VecEnv(n_envs, **env_kwargs)
        kw = {**env_kwargs, **(deploy or {}), "episode_s": eval_episode_s, **JUDGED_ON}
        scen = validation_scenarios(kw.get("road_classes", "ABCD"))
        eval_env = NSSSeatSB3VecEnv(len(scen), scenarios=scen, **kw)
    except (TypeError, ValueError) as e:
        raise UsageError(f"env_kwargs: {e}") from None
    venv.seed(seed)
    eval_env.seed(seed + 10**6)  # draws nothing the scenarios pin; seeded for completeness
    if critic:
        from agents.critic_state import with_critic_state

        venv, eval_env = with_critic_state(venv), with_critic_state(eval_env)
    venv, eval_env = VecMonitor(venv), VecMonitor(eval_env)
    if normalize is not False:
        nk = {"norm_obs": True, "norm_reward": True, **(normalize if isinstance(normalize, dict) else {})}
        try:
            venv = VecNormalize(venv, gamma=gamma, **nk)
        except TypeError as e:
            raise UsageError(f"normalize: {e}") from None
        eval_env = VecNormalize(eval_env, training=False, norm_obs=nk["norm_obs"], norm_reward=False)
    return venv, eval_env


def validation_core(env_kwargs: dict, episode_s: float):
    """An env core of train.py's held-out scenarios (one plant each), with ``env_kwargs`` and clean sensors."""
    from nss_gym.envs.core import EnvConfig, SeatCore

    kw = {**env_kwargs, "episode_s": episode_s, **JUDGED_ON}
    scenarios = validation_scenarios(kw.get("road_classes", "ABCD"))
    return SeatCore(len(scenarios), EnvConfig(**kw)), scenarios


def restart(core, scenarios: list[dict]) -> np.ndarray:
    """Start every plant of ``core`` on its held-out scenario; return the first observation."""
    for i, sc in enumerate(scenarios):
        core.rngs[i] = np.random.default_rng(i)  # draws nothing: the scenario pins everything
        core.reset_plants([i], sc)
    return core.observe()


class HeldOutComfort:
    """The result the agent is judged by, on the held-out roads: Wk rms per cell (after ``DISCARD_S``) against
    the passive optimum's on the same road [%], and their mean over the cells. The passive optimum (the paper's
    seat, unguarded) runs once, in the constructor; its mean episode return is ``passive_return``."""

    DISCARD_S = 5.0

    def __init__(self, env_kwargs: dict, episode_s: float):
        from agents import get_policy

        self.core, self.scenarios = validation_core(env_kwargs, episode_s)
        passive, _ = validation_core({**env_kwargs, "guard": False}, episode_s)
        pol = get_policy("passive-optimum", passive.cfg.plant.isolator)
        self.passive, self.passive_return = self.run(lambda obs: passive.action_from_pressure(pol.act(obs)), passive)

    @classmethod
    def discard_steps(cls, core) -> int:
        """Control steps at the start of each held-out episode that the Wk rms leaves out (``DISCARD_S``)."""
        return round(cls.DISCARD_S * core.cfg.control_hz)

    def run(self, act, core=None) -> tuple[np.ndarray, float]:
        """One held-out episode per plant under ``act(obs) -> action``: (Wk rms per plant, mean return)."""
        core = core or self.core
        obs = restart(core, self.scenarios)
        k0 = self.discard_steps(core)
        sq, ret = np.zeros(core.n), np.zeros(core.n)
        for k in range(core.cfg.max_episode_steps):
            obs, r, _, _, info = core.step(act(obs))
            ret += r
            if k >= k0:
                sq += info["aw_rms_step_m_s2"] ** 2
        return np.sqrt(sq / (core.cfg.max_episode_steps - k0)), float(ret.mean())

    def change_pct(self, model, vecnorm) -> np.ndarray:
        """The judge's own pass of ``model`` over the held-out roads: Wk change per cell [%]."""
        actor = trained.Actor(model)  # a recurrent model's memory starts empty, as every plant's episode does

        def act(obs):
            return actor(vecnorm.normalize_obs(obs) if vecnorm is not None else obs)

        return self.change_from(self.run(act)[0])

    def change_from(self, wk_rms: np.ndarray) -> np.ndarray:
        """Wk change per cell against the passive optimum [%] of the agent's Wk rms per cell [m/s^2] (after
        ``DISCARD_S``), measured on the judge's roads (:meth:`run`, or train.py's EvalCallback pass)."""
        return 100.0 * (np.asarray(wk_rms, dtype=float) / self.passive - 1.0)


def comfort_callback(judge: HeldOutComfort, out: Path, wk_rms):
    """After every evaluation: log the held-out Wk change to TensorBoard and append it to ``heldout.csv``.
    ``wk_rms()``: the Wk rms per cell of the evaluation that has just run [m/s^2]."""
    from stable_baselines3.common.callbacks import BaseCallback

    class LogComfort(BaseCallback):
        def _on_step(self) -> bool:
            ch = self.last = judge.change_from(wk_rms())
            self.logger.record("eval/wk_change_vs_passive_pct", float(ch.mean()))
            f = out / "heldout.csv"
            text = f.read_text() if f.is_file() else "timesteps,wall_s,mean_change_pct," + ",".join(self.cells()) + "\n"
            wall = time.perf_counter() - T0[0]
            row = f"{self.num_timesteps},{wall:.1f},{ch.mean():.3f}," + ",".join(f"{c:.3f}" for c in ch) + "\n"
            io.write_text(f, text + row)  # the whole file, renamed into place: a kill never leaves half a row
            return True

        def cells(self):
            return [f"{sc['road_class']}{sc['mass_kg']:g}" for sc in judge.scenarios]

    return LogComfort()


T0 = [time.perf_counter()]
#: issue 29's nominal target (eval.py's 12-cell mean): 0.9 of what the MPC that knows the plant's state but not the
#: road ahead gains (-18.35 %, docs/bound.md); the held-out judge's curve is drawn against it
TARGET_PCT = -16.5


def learning_curve(out: Path, reference: float | None) -> Path | None:
    """learning_curve.png from the EvalCallback's evaluations.npz (mean +- sd of held-out returns)."""
    f = out / "evaluations.npz"
    if not f.is_file():
        return None
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    d = np.load(f)
    t, r = d["timesteps"], d["results"]
    mean, sd = r.mean(axis=1), r.std(axis=1)
    heldout = out / "heldout.csv"
    fig, axes = plt.subplots(2 if heldout.is_file() else 1, 1, figsize=(7, 7 if heldout.is_file() else 4))
    axes = np.atleast_1d(axes)
    ax = axes[0]
    ax.plot(t, mean, "o-", label="agent (deterministic), held-out roads")
    ax.fill_between(t, mean - sd, mean + sd, alpha=0.2)
    if reference is not None:
        ax.axhline(reference, color="k", ls="--", label="passive optimum (paper), same roads")
    ax.set_xlabel("env steps")
    ax.set_ylabel("episode return [-]")
    ax.set_title(f"{out.name}: learning curve")
    ax.grid(alpha=0.3)
    ax.legend()
    if heldout.is_file():
        h = np.genfromtxt(heldout, delimiter=",", names=True)
        h = np.atleast_1d(h)
        axes[1].plot(h["timesteps"], h["mean_change_pct"], "o-", color="C1")
        axes[1].axhline(0.0, color="k", ls="--", label="passive optimum")
        axes[1].axhline(TARGET_PCT, color="g", ls=":", label=f"{TARGET_PCT:g} %: 0.9 of the MPC without look-ahead")
        axes[1].set(xlabel="env steps", ylabel="Wk rms vs passive [%]", title="held-out Table 2 cells, mean")
        axes[1].grid(alpha=0.3)
        axes[1].legend()
    fig.tight_layout()
    path = out / "learning_curve.png"
    with io.atomic_path(path) as tmp:
        fig.savefig(tmp, dpi=110, format="png")
    plt.close(fig)
    return path


def cut_history(out: Path, steps: int) -> list[str]:
    """On --resume from a checkpoint at ``steps``: the run's history (evaluations.npz, heldout.csv) cut back to
    it, so that the branch after the checkpoint that is abandoned leaves no evaluation in the resumed run's
    (they read 768, 1024, 768, 1024 steps); a best_model.zip of that branch is kept under checkpoints/ as
    ``abandoned_best_model_N_steps.zip``, not lost, and the resumed run keeps its own best. What it did, in
    words (nothing for a resume from the run's newest point)."""
    done = []
    f = out / "evaluations.npz"
    if f.is_file():
        with np.load(f) as d:
            keep = d["timesteps"] <= steps
            if not keep.all():
                kept = {k: d[k][keep] for k in d.files}
                with io.atomic_path(f) as tmp, tmp.open("wb") as fh:
                    np.savez(fh, **kept)
                done.append(f"evaluations.npz cut to {int(keep.sum())} evaluations")
    h = out / "heldout.csv"
    if h.is_file():
        lines = h.read_text().splitlines(keepends=True)
        kept = lines[:1] + [ln for ln in lines[1:] if ln.strip() and float(ln.split(",")[0]) <= steps]
        if len(kept) < len(lines):
            io.write_text(h, "".join(kept))
            done.append(f"heldout.csv cut to {len(kept) - 1} rows")
    best = out / "best_model.zip"
    if best.is_file():
        meta = trained.model_meta(best) or {}
        at = int(meta.get("num_timesteps", 0))
        if at > steps:
            moved = out / "checkpoints" / f"abandoned_best_model_{at}_steps.zip"
            moved.parent.mkdir(exist_ok=True)
            os.replace(best, moved)
            done.append(f"best_model.zip (of {at} steps, after the checkpoint) moved to {moved}")
    return done


def continue_evaluations(evaluator, npz: Path) -> None:
    """On --resume: the EvalCallback carries on the run's evaluations.npz, and its best model stays the best
    unless beaten (a fresh callback would overwrite both with its first evaluation)."""
    if not npz.is_file():
        return
    d = np.load(npz)
    evaluator.evaluations_timesteps = d["timesteps"].tolist()
    evaluator.evaluations_results = d["results"].tolist()
    evaluator.evaluations_length = d["ep_lengths"].tolist()
    if len(d["results"]) and (npz.parent / "best_model.zip").is_file():  # else the resumed run's first is its best
        evaluator.best_mean_reward = float(np.max(np.mean(d["results"], axis=1)))


def final_evaluation(evaluator) -> None:
    """One more held-out evaluation of the model as it ends, through the run's EvalCallback (so evaluations.npz,
    best_model.zip and heldout.csv get it, as at every --eval-freq steps)."""
    freq = evaluator.eval_freq
    evaluator.eval_freq = 1  # its next on_step evaluates
    try:
        evaluator.on_step()
    finally:
        evaluator.eval_freq = freq


def write_run(out: Path, run: dict) -> None:
    import yaml

    class Plain(yaml.SafeDumper):  # no &id anchors for values that appear twice
        def ignore_aliases(self, data):
            return True

    io.write_text(out / "run.yml", yaml.dump(run, Dumper=Plain, sort_keys=False))


def continued_stats(model_path: Path, venv, allow_pickle: bool = False):
    """The VecNormalize statistics saved with ``model_path``, over the training env ``venv`` (a VecNormalize)
    in its place: they go on updating, with the run's reward normalisation and discount (--resume, --init-from)."""

    stats = trained.load_vecnormalize(model_path, venv.venv, allow_pickle=allow_pickle)
    stats.training, stats.norm_reward, stats.gamma = True, venv.norm_reward, venv.gamma
    return stats


def _plain(x):
    """``x`` as JSON would give it back (tuples as lists): YAML- and JSON-read settings compare equal."""
    return json.loads(json.dumps(x, default=str))


def check_out(out: Path, *, continuing: bool, overwrite: bool) -> bool:
    """Refuse an ``--out`` that cannot be written, is a file, or (for a new run) already holds something, unless
    ``overwrite`` and it is a train.py run folder. Checked before any simulation. True: clear it before writing."""
    out = Path(out)
    try:
        io.check_output_folder(out, "--out")
    except ValueError as e:
        raise UsageError(str(e)) from None
    if continuing or not out.is_dir() or not any(out.iterdir()):
        return False
    if not overwrite:
        raise UsageError(
            f"--out {out} already holds a run: give --resume CHECKPOINT to continue it, --overwrite to delete it "
            "and start again, or another --out"
        )
    if not (out / "run.yml").is_file():
        raise UsageError(f"--out {out} is not empty and holds no run.yml: --overwrite deletes only a train.py run")
    _, foreign = run_files(out)
    if foreign:
        shown = ", ".join(str(p.relative_to(out)) for p in foreign[:5]) + (" ..." if len(foreign) > 5 else "")
        raise UsageError(
            f"--out {out} holds {len(foreign)} file(s) train.py did not write ({shown}): --overwrite deletes only a "
            "run's own files, so move them or give another --out"
        )
    return True


#: What a train.py run folder holds that train.py itself writes (``--overwrite`` deletes these and nothing else):
#: files at its top, TensorBoard's folder, and the checkpoints' names
RUN_OWN_FILES = ("run.yml", "heldout.csv", "evaluations.npz", "best_model.zip", "final_model.zip", "learning_curve.png")
RUN_OWN_DIRS = ("tb",)
LOCK_FILE = ".train.lock"
CHECKPOINT_NAMES = re.compile(r"(rl_model|interrupted|abandoned_best_model)(_replay_buffer)?_\d+_steps\.(zip|npz|pkl)")


def run_files(out: Path) -> tuple[list[Path], list[Path]]:
    """(train.py's own files in the run folder ``out``, every other file in it), each sorted."""
    own, foreign = [], []
    for p in sorted(out.rglob("*")):
        if p.is_dir():
            continue
        rel = p.relative_to(out).parts
        mine = (
            (len(rel) == 1 and (rel[0] in RUN_OWN_FILES or rel[0] == LOCK_FILE))
            or rel[0] in RUN_OWN_DIRS
            or (len(rel) == 2 and rel[0] == "checkpoints" and CHECKPOINT_NAMES.fullmatch(rel[1]) is not None)
            or io.is_temporary(p)  # writes a kill cut short
        )
        (own if mine else foreign).append(p)
    return own, foreign


def lock_folder(out: Path):
    """An OS lock on the run folder (``.train.lock``, flock: a killed process releases it), held while the run
    writes there; a second train.py on the same folder -- a run, a --resume or an --overwrite -- is refused,
    naming the holder. Returns the open lock file (closing it releases the lock)."""
    import fcntl

    f = (out / LOCK_FILE).open("a+")
    try:
        fcntl.flock(f, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except OSError:
        f.seek(0)
        holder = f.read().strip() or "another process"
        f.close()
        raise UsageError(
            f"--out {out} is in use by a running train.py ({holder}): wait for it, or give another --out"
        ) from None
    f.seek(0)
    f.truncate()
    f.write(f"pid {os.getpid()}\n")
    f.flush()
    return f


def resume_differences(args, prev: dict, overrides: dict, out: Path) -> list[str]:
    """What would make a resumed run another run than the checkpoint's: env arguments or normalisation changed
    by --hyperparams, a checkpoint whose own env arguments are not its run.yml's (moved from another run), or an
    --out whose run.yml trained another env."""

    diffs = []
    for key in ("env_kwargs", "deploy_env_kwargs", "normalize"):
        if key in overrides and _plain(overrides[key]) != _plain(prev["hyperparams"].get(key)):
            diffs.append(f"--hyperparams {key} {overrides[key]} (the run's: {prev['hyperparams'].get(key)})")
    meta = trained.model_meta(args.resume)
    if meta is not None and _plain(meta["env_kwargs"]) != _plain(prev.get("env_kwargs", {})):
        diffs.append(
            f"{args.resume} was trained with env_kwargs {meta['env_kwargs']}, its run.yml says {prev.get('env_kwargs')}"
        )
    other = out / trained.RUN_FILE
    mine = trained.find_run_file(args.resume)
    if other.is_file() and other.resolve() != mine.resolve():
        theirs = trained.read_run_file(other)
        for key in ("algo", "env_kwargs", "deploy_env_kwargs", "normalize"):
            if _plain(theirs.get(key)) != _plain(prev.get(key)):
                diffs.append(f"{other} has {key} {theirs.get(key)}, the checkpoint's run {prev.get(key)}")
    return diffs


class Interrupt:
    """SIGINT / SIGTERM during training: the first sets ``count`` (the :func:`stop_callback` stops the run at the
    next step, after an evaluation under way); later ones only say the run is being saved."""

    def __init__(self):
        self.count = 0

    def __call__(self, signum, frame) -> None:
        self.count += 1
        if self.count == 1:
            print("\nstopping at the next step (an evaluation under way finishes first), then saving", file=sys.stderr)
        else:
            print("\nstill saving the run: wait (a kill would lose only what is not yet saved)", file=sys.stderr)


def stop_callback(interrupt: Interrupt):
    from stable_baselines3.common.callbacks import BaseCallback

    class StopOnInterrupt(BaseCallback):
        def _on_step(self) -> bool:
            return interrupt.count == 0

    return StopOnInterrupt()


def checkpoint_callback(save_freq: int, folder: Path, env_kwargs: dict, replay_buffer: bool):
    """SB3's CheckpointCallback's files (``rl_model_N_steps.zip``, an off-policy learner's buffer beside),
    written atomically with the statistics in the zip (agents.trained.save_model)."""
    from stable_baselines3.common.callbacks import BaseCallback

    class Checkpoint(BaseCallback):
        def _on_step(self) -> bool:
            if self.n_calls % save_freq == 0:
                path = folder / f"rl_model_{self.num_timesteps}_steps.zip"
                saved = deployable(self.model, env_kwargs)
                trained.save_model(saved, path, env_kwargs=env_kwargs, replay_buffer=replay_buffer)
                if replay_buffer:
                    keep_newest_buffer(path)
            return True

    return Checkpoint()


def keep_newest_buffer(checkpoint: Path) -> list[Path]:
    """Delete the replay buffers of the checkpoints beside ``checkpoint`` other than its own (SAC's default run
    would keep ~70 MB a checkpoint); the older checkpoints stay, and resume with an empty buffer."""
    newest = trained.replay_buffer_path(checkpoint)
    if not newest.is_file():
        return []
    gone = [p for p in checkpoint.parent.glob("*_replay_buffer_*_steps.npz") if p != newest]
    for p in gone:
        p.unlink()
    return gone


def thread_phases(threads: int):
    """Torch's threads by phase: one while the envs are stepped (the policy's forward pass on one observation per
    env, the held-out judge's on 12: ops far too small to share, whose threads' hand-offs then cost more than the
    op), ``threads`` for the gradient steps on the learner's batches. SB3 calls ``on_rollout_start`` before each
    collection and ``on_rollout_end`` before the update that follows it, for on- and off-policy learners alike."""
    import torch
    from stable_baselines3.common.callbacks import BaseCallback

    class ThreadPhases(BaseCallback):
        def _on_rollout_start(self) -> None:
            torch.set_num_threads(1)

        def _on_rollout_end(self) -> None:
            torch.set_num_threads(threads)

        def _on_training_end(self) -> None:
            torch.set_num_threads(threads)

        def _on_step(self) -> bool:
            return True

    return ThreadPhases()


def progress_callback(total: int):
    """A progress bar over the whole run: its total is the run's steps, and a resumed run starts where it was."""
    from stable_baselines3.common.callbacks import BaseCallback

    class Progress(BaseCallback):
        def _on_training_start(self) -> None:
            from tqdm.rich import tqdm

            self.pbar = tqdm(total=total, initial=self.model.num_timesteps, unit="step")

        def _on_step(self) -> bool:
            self.pbar.update(self.training_env.num_envs)
            return True

        def _on_training_end(self) -> None:
            self.pbar.refresh()
            self.pbar.close()

    return Progress()


def previous_wall_s(out: Path) -> float:
    """The wall time a resumed run had already spent [s]: its heldout.csv's last row (0 if none)."""
    f = out / "heldout.csv"
    try:
        rows = [line.split(",") for line in f.read_text().splitlines()[1:] if line.strip()]
        return float(rows[-1][1]) if rows else 0.0
    except (OSError, IndexError, ValueError):
        return 0.0


def init_from(model, venv, path: Path, algo: str, normalize, allow_pickle: bool = False):
    """Load the weights (policy and optimiser) of the model zip ``path`` into ``model``, and its VecNormalize
    statistics into the training env (they go on updating); returns the training env. The spaces must match."""
    import torch

    if trained.model_algo(path) != algo:
        raise UsageError(f"--init-from {path} is a {trained.model_algo(path).upper()} model, not {algo.upper()}")
    src = trained.load_model(path, trained.read_run(path))
    trained.check_spaces(src, venv.observation_space, venv.action_space, str(path))
    try:
        model.set_parameters(src.get_parameters(), exact_match=True, device="cpu")
    except ValueError as e:
        raise UsageError(f"--init-from {path}: its networks differ from the yml's policy_kwargs ({e})") from None
    if getattr(src, "log_ent_coef", None) is not None and getattr(model, "log_ent_coef", None) is not None:
        with torch.no_grad():  # SAC's learned entropy coefficient is a tensor of its own, not in the state dicts
            model.log_ent_coef.copy_(src.log_ent_coef)
    if normalize is not False:
        stats = continued_stats(path, venv, allow_pickle)
        model.set_env(stats)
        return stats
    return venv


def plan_run(args) -> SimpleNamespace:
    """What run ``args`` asks for, a new one or a resumed one: its algorithm, hyperparameters (with --hyperparams
    on top), folder, seed, the resumed run's record (``prev``) and whether --overwrite clears the folder first."""
    overrides = parse_overrides(args.hyperparams)
    if args.resume is None:
        algo = args.algo
        hp = load_hyperparams(args.hyperparams_file or HYPERPARAMS[algo], algo, trained.ENV_ID)
        out = Path(args.out or Path("runs") / f"{algo}-seed{args.seed}")
        clear = check_out(out, continuing=False, overwrite=args.overwrite)
        return SimpleNamespace(algo=algo, hp={**hp, **overrides}, out=out, seed=args.seed, prev={}, clear=clear)
    algo = trained.model_algo(args.resume)
    if args.algo is not None and args.algo != algo:
        raise UsageError(f"--algo {args.algo} but {args.resume} is a {algo.upper()} model")
    prev = trained.read_run(args.resume)
    if prev["algo"] != algo:
        raise UsageError(f"{args.resume} is a {algo.upper()} model but its run.yml says {prev['algo']!r}")
    if not isinstance(prev.get("hyperparams"), dict):
        raise UsageError(f"{trained.find_run_file(args.resume)} has no hyperparams section")
    out = Path(args.out or trained.find_run_file(args.resume).parent)
    same_run = out.resolve() == trained.find_run_file(args.resume).parent.resolve()
    diffs = resume_differences(args, prev, overrides, out)
    if diffs and not args.overwrite:
        raise UsageError(
            "--resume would continue another run than the checkpoint's: " + "; ".join(diffs) + "; "
            "give --overwrite to go on anyway"
        )
    for d in diffs:
        print(f"--overwrite: resuming although {d}", file=sys.stderr)
    clear = check_out(out, continuing=same_run, overwrite=args.overwrite)
    hp = {**prev["hyperparams"], **overrides}
    return SimpleNamespace(algo=algo, hp=hp, out=out, seed=prev.get("seed", args.seed), prev=prev, clear=clear)


def run_settings(args, plan: SimpleNamespace, algo_cls) -> SimpleNamespace:
    """The run's numbers from its hyperparameters and flags: frequencies, envs, steps, env arguments and the
    algorithm's own arguments (schedules and policy_kwargs built); warns when SAC would never start learning."""
    hp = resolve(plan.hp, algo_cls)
    kept = (plan.prev.get("freqs") or {}) if args.resume is not None else {}
    eval_freq = args.eval_freq or count(kept.get("eval_freq", EVAL_FREQ), "the run's eval_freq", 10**10)
    checkpoint_freq = args.checkpoint_freq or count(
        kept.get("checkpoint_freq", CHECKPOINT_FREQ), "the run's checkpoint_freq", 10**10
    )
    n_envs = args.n_envs or count(hp.get("n_envs", 8), "n_envs", 4096)
    total = args.timesteps or count(hp.get("n_timesteps", 100_000), "n_timesteps", 10**10)
    algo_kw = {k: v for k, v in hp.items() if k not in OWN_KEYS}
    check_meanings(algo_kw)
    algo_kw["policy_kwargs"] = policy_kwargs(algo_kw.get("policy_kwargs"))
    for key in ("learning_rate", "clip_range"):
        if key in algo_kw:
            algo_kw[key] = schedule(algo_kw[key], key)
    learning_starts = inspect.signature(algo_cls.__init__).parameters.get("learning_starts")  # off-policy learners'
    starts = algo_kw.get("learning_starts", learning_starts.default if learning_starts is not None else None)
    if isinstance(starts, int | float) and total <= starts:
        print(
            f"train.py: warning: {plan.algo.upper()} starts learning after learning_starts={int(starts)} steps and "
            f"this run ends at {total}: nothing will be learned (give --timesteps above it, or --hyperparams "
            "learning_starts:N)",
            file=sys.stderr,
        )
    critic = critic_setting(hp, plan.algo, args)
    return SimpleNamespace(
        hp=hp, eval_freq=eval_freq, checkpoint_freq=checkpoint_freq, n_envs=n_envs, total=total,
        env_kwargs=dict(hp.get("env_kwargs", {})), deploy=dict(hp.get("deploy_env_kwargs", {})),
        normalize=hp.get("normalize", True), algo_kw=algo_kw, gamma=float(algo_kw.get("gamma", 0.99)),
        critic=critic,
    )  # fmt: skip


def critic_setting(hp: dict, algo: str, args) -> bool:
    """The yml's ``critic_state`` (nss-gym section): True trains PPO's value network on the plant's state as well
    (agents.critic_state). UsageError for a value that is not true/false, another algorithm or policy, and for
    --resume / --init-from (the models such a run writes hold the actor alone)."""
    value = hp.get("critic_state", False)
    if not isinstance(value, bool):
        raise UsageError(f"critic_state must be true or false, got {value!r}")
    if not value:
        return False
    if algo != "ppo":
        raise UsageError(f"critic_state is for PPO (an actor-critic with a value network), not {algo.upper()}")
    if hp.get("policy", "MlpPolicy") != "MlpPolicy":
        raise UsageError(f"critic_state needs policy MlpPolicy, got {hp.get('policy')!r}")
    if args.resume is not None or args.init_from is not None:
        flag = "--resume" if args.resume is not None else "--init-from"
        raise UsageError(
            f"{flag} with critic_state: the models a critic_state run writes hold the actor alone (its critic is "
            "not kept), so it can be evaluated and exported but not continued; start a new run"
        )
    return True


def build_model(args, plan: SimpleNamespace, s: SimpleNamespace, algo_cls, venv):
    """The model to train: the resumed checkpoint's (its statistics and replay buffer with it), or a new one
    (from --init-from's weights if given). Returns (model, venv): the venv carries the statistics it goes on from."""
    if args.resume is not None:
        model = trained.load_model(args.resume, plan.prev)
        trained.check_spaces(model, venv.observation_space, venv.action_space, str(args.resume))
        if s.normalize is not False:
            venv = continued_stats(args.resume, venv, args.allow_pickle)
        model = trained.load_model(args.resume, plan.prev, env=venv, tensorboard_log=str(plan.out / "tb"))
        if hasattr(model, "replay_buffer"):
            trained.load_replay_buffer(model, trained.replay_buffer_path(args.resume), allow_pickle=args.allow_pickle)
        if s.total <= model.num_timesteps:
            raise UsageError(f"{args.resume} already has {model.num_timesteps} steps; give --timesteps above that")
        return model, venv
    policy, algo_kw = s.hp.get("policy", "MlpPolicy"), s.algo_kw
    if s.critic:
        from agents.critic_state import policy_class

        actor_inputs = venv.unwrapped.observation_space.shape[0]  # the env's own; venv's ends with the state
        policy = policy_class()
        algo_kw = {**algo_kw, "policy_kwargs": {**algo_kw["policy_kwargs"], "actor_inputs": actor_inputs}}
    try:
        model = algo_cls(
            policy,
            venv,
            seed=plan.seed,
            device="cpu",
            verbose=args.verbose,
            tensorboard_log=str(plan.out / "tb"),
            **algo_kw,
        )
    except (TypeError, ValueError, AssertionError) as e:
        raise UsageError(f"{plan.algo.upper()} rejected the hyperparameters: {e}") from None
    if args.init_from is not None:
        venv = init_from(model, venv, args.init_from, plan.algo, s.normalize, args.allow_pickle)
    return model, venv


def start_folder(args, plan: SimpleNamespace, s: SimpleNamespace, reference: float) -> dict:
    """The run folder, once every check has passed (--overwrite's old run deleted only now, a killed write's
    temporary files removed), and its run.yml; returns the run record."""
    import sb3_contrib
    import stable_baselines3 as sb3
    import torch

    out = plan.out
    out.mkdir(parents=True, exist_ok=True)
    plan.lock = lock_folder(out)  # before anything in the folder is touched
    if plan.clear:
        own, foreign = run_files(out)
        if foreign:  # appeared since the check
            plan.lock.close()
            raise UsageError(f"--out {out} now holds files train.py did not write: {foreign[0]} ...")
        gone = [p for p in own if p.name != LOCK_FILE]
        for p in gone:
            p.unlink()
        for d in sorted((d for d in out.rglob("*") if d.is_dir()), key=lambda d: len(d.parts), reverse=True):
            if not any(d.iterdir()):
                d.rmdir()
        print(f"--overwrite: deleted the run that was in {out} ({len(gone)} files of train.py's)", file=sys.stderr)
    io.remove_temporaries(out, recursive=True)  # writes a kill cut short: never a result
    run = {
        "env_id": trained.ENV_ID,
        "algo": plan.algo,
        "seed": plan.seed,
        "n_envs": s.n_envs,
        "total_timesteps": s.total,
        "env_kwargs": s.env_kwargs,
        "deploy_env_kwargs": s.deploy,
        "normalize": s.normalize,
        "hyperparams": {**s.hp, "n_envs": s.n_envs, "n_timesteps": s.total},
        "init_from": str(args.init_from) if args.init_from is not None else None,
        "validation": {"seed": VALIDATION_SEED, "episode_s": args.eval_episode_s, "passive_return": reference},
        "freqs": {"eval_freq": s.eval_freq, "checkpoint_freq": s.checkpoint_freq},
        "versions": {
            "stable_baselines3": str(sb3.__version__),
            "sb3_contrib": str(sb3_contrib.__version__),
            "torch": str(torch.__version__),
        },
    }
    write_run(out, run)
    return run


def held_out_evaluator(args, out: Path, s: SimpleNamespace, eval_env, judge, on_evaluation):
    """SB3's EvalCallback on the held-out roads, keeping best_model.zip (with its statistics) and evaluations.npz
    (each written to a temporary name and renamed), then the comfort judge and ``on_evaluation``."""
    from stable_baselines3.common.callbacks import BaseCallback, EvalCallback

    evaluations = out / "evaluations.npz"
    partial = out / f".evaluations{io.TMP_SUFFIX}"  # np.savez adds .npz

    class SaveBest(BaseCallback):
        def _on_step(self) -> bool:
            trained.save_model(deployable(self.model, s.env_kwargs), out / "best_model.zip", env_kwargs=s.env_kwargs)
            return True

    class JudgedEval(EvalCallback):
        """SB3's EvalCallback, which also sums the judge's Wk rms from the same episodes' infos: one pass over the
        held-out roads gives the return (which keeps best_model.zip) and heldout.csv's Wk change alike. The
        judge's roads and settings are the eval env's (make_envs, validation_core), so the figure is the one
        HeldOutComfort.change_pct gives in a pass of its own (tests/test_train.py)."""

        k0 = HeldOutComfort.discard_steps(judge.core)

        def _log_success_callback(self, locals_, globals_) -> None:  # evaluate_policy's per-env, per-step hook
            super()._log_success_callback(locals_, globals_)
            i = locals_["i"]
            n = int(locals_["current_lengths"][i])  # this env's steps into its episode, this one included
            if n == 1:
                self.sq[i] = self.counted[i] = 0
            if n > self.k0:
                self.sq[i] += locals_["info"]["aw_rms_step_m_s2"] ** 2
                self.counted[i] += 1

        def _init_callback(self) -> None:
            super()._init_callback()
            self.sq, self.counted = np.zeros(self.eval_env.num_envs), np.zeros(self.eval_env.num_envs)

        def wk_rms(self) -> np.ndarray:
            return np.sqrt(self.sq / np.maximum(self.counted, 1))

    class AfterEval(BaseCallback):
        """The EvalCallback's evaluations.npz, written to a temporary name, renamed; then the comfort judge."""

        def __init__(self):
            super().__init__()
            self.comfort = comfort_callback(judge, out, lambda: evaluator.wk_rms())

        def _init_callback(self) -> None:
            self.comfort.init_callback(self.model)

        def _on_step(self) -> bool:
            done = Path(f"{partial}.npz")
            if done.is_file():
                os.replace(done, evaluations)
            ok = self.comfort.on_step()
            if on_evaluation is not None:
                on_evaluation(self.model, self.comfort.last)
            return ok

    evaluator = JudgedEval(
        eval_env,
        n_eval_episodes=eval_env.num_envs,
        eval_freq=max(1, s.eval_freq // max(1, s.n_envs)),
        best_model_save_path=None,  # SaveBest writes it, atomically, with its statistics inside
        log_path=str(out),
        deterministic=True,
        callback_on_new_best=SaveBest(),
        callback_after_eval=AfterEval(),
        verbose=args.verbose,
    )
    evaluator.log_path = str(partial)
    if args.resume is not None:
        continue_evaluations(evaluator, evaluations)
    return evaluator


def learn(args, plan: SimpleNamespace, s: SimpleNamespace, model, callbacks: list, evaluator, interrupt):
    """model.learn with Ctrl-C and SIGTERM caught (a checkpoint saved), the final evaluation if the last one was
    not at the end; returns (saved model path, interrupted, wall [s])."""
    from stable_baselines3.common.callbacks import CallbackList

    t0 = time.perf_counter()
    T0[0] = t0 - (previous_wall_s(plan.out) if args.resume is not None else 0.0)  # heldout.csv's wall time goes on
    interrupted = False
    try:
        model.learn(
            total_timesteps=s.total - model.num_timesteps if args.resume is not None else s.total,
            callback=CallbackList(callbacks),
            progress_bar=False,
            reset_num_timesteps=args.resume is None,
            tb_log_name=plan.algo,
        )
    except KeyboardInterrupt:
        interrupted = True
    interrupted = interrupted or interrupt.count > 0
    if not interrupted and evaluator.evaluations_timesteps[-1:] != [model.num_timesteps]:
        final_evaluation(evaluator)  # a run shorter than --eval-freq, or one that ends between evaluations
    wall = time.perf_counter() - t0
    if interrupted:
        saved = plan.out / "checkpoints" / f"interrupted_{model.num_timesteps}_steps.zip"
        buffer = hasattr(model, "replay_buffer")
        trained.save_model(deployable(model, s.env_kwargs), saved, env_kwargs=s.env_kwargs, replay_buffer=buffer)
        print(f"\ninterrupted at {model.num_timesteps} steps: saved {saved} (its statistics inside)")
        if s.critic:
            print("a critic_state run cannot be resumed (the checkpoint holds the actor alone): start it again")
        else:
            print(f"resume with: python train.py --resume {saved} --timesteps {s.total}")
    else:
        saved = plan.out / "final_model.zip"
        trained.save_model(deployable(model, s.env_kwargs), saved, env_kwargs=s.env_kwargs)
    return saved, interrupted, wall


def run_summary(out: Path, model, start_steps: int, saved: Path, interrupted: bool, wall: float, reference) -> dict:
    """The result of a run (or of this segment of a resumed one) for run.yml and the caller. ``saved`` is the
    model's path within the run folder, so that a run folder moved or shipped still says which file it is."""
    segment = int(model.num_timesteps) - start_steps
    summary = {
        "steps": int(model.num_timesteps),
        "steps_this_segment": segment,
        "wall_s": round(wall, 1),
        "steps_per_s": round(segment / wall, 1) if wall > 0 else None,  # this segment's (a resumed run's own)
        "interrupted": interrupted,
        "saved": saved.relative_to(out).as_posix() if saved.is_relative_to(out) else str(saved),
        "passive_return": reference,
    }
    evaluations = out / "evaluations.npz"
    if evaluations.is_file():
        d = np.load(evaluations)
        best = int(np.argmax(d["results"].mean(axis=1)))
        summary["best_return"] = float(d["results"].mean(axis=1)[best])
        summary["best_at_steps"] = int(d["timesteps"][best])
    summary.update(judged_change(out))
    return summary


def judged_change(out: Path) -> dict:
    """What the held-out judge said (heldout.csv): the Wk change against passive-optimum, mean over the held-out
    cells [%], at the run's last evaluation and at best_model.zip's (the best return); {} without evaluations."""
    f = out / "heldout.csv"
    if not f.is_file():
        return {}
    h = np.atleast_1d(np.genfromtxt(f, delimiter=",", names=True))
    if not h.size:
        return {}
    found = {"judged_change_pct": round(float(h["mean_change_pct"][-1]), 2)}
    evaluations = out / "evaluations.npz"
    if evaluations.is_file():
        d = np.load(evaluations)
        at = int(d["timesteps"][int(np.argmax(d["results"].mean(axis=1)))])
        rows = np.flatnonzero(h["timesteps"] == at)
        if rows.size:
            found["best_model_judged_change_pct"] = round(float(h["mean_change_pct"][rows[-1]]), 2)
    return found


def steps_it_will_run(model, total: int) -> int:
    """The env steps SB3 ends a run asked for ``total`` at: it stops only between whole collections (PPO's
    rollouts of n_envs x n_steps, an off-policy learner's n_envs x train_freq steps), so at ``total`` rounded up
    to one."""
    n = model.get_env().num_envs if model.get_env() is not None else 1
    if hasattr(model, "n_steps") and hasattr(model, "rollout_buffer"):
        chunk = n * int(model.n_steps)
    else:
        freq = getattr(model, "train_freq", None)
        unit = getattr(getattr(freq, "unit", None), "value", "step")
        if freq is None or unit != "step":
            return total  # collections of whole episodes: not known ahead
        chunk = n * int(freq.frequency)
    start = int(model.num_timesteps)
    return start + math.ceil(max(total - start, 0) / chunk) * chunk


def train(args, extra_callbacks=(), on_evaluation=None) -> dict:
    """The run ``args`` asks for (see :func:`parse_args`); its result summary. ``extra_callbacks`` go into SB3's
    callback list; ``on_evaluation(model, change_pct)`` is called after every held-out evaluation, with the
    held-out Wk change per cell against passive-optimum [%], once that evaluation's files are written
    (``sweep.py`` reports it to Ray Tune and checkpoints the run there)."""
    import torch
    import yaml

    torch.set_num_threads(args.threads)
    plan = plan_run(args)
    algo_cls = trained.algo_class(plan.algo)
    s = run_settings(args, plan, algo_cls)
    venv, eval_env = make_envs(
        s.n_envs, s.env_kwargs, s.normalize, plan.seed, s.gamma, args.eval_episode_s, s.deploy, s.critic
    )
    judge = HeldOutComfort({**s.env_kwargs, **s.deploy}, args.eval_episode_s)
    reference = judge.passive_return  # the line the agent's held-out return must pass
    model, venv = build_model(args, plan, s, algo_cls, venv)
    ends_at = steps_it_will_run(model, s.total)
    if ends_at != s.total:
        print(
            f"train.py: {plan.algo.upper()} stops only between whole collections of env steps: asked for "
            f"{s.total:,}, it runs to {ends_at:,}",
            file=sys.stderr,
        )
    run = start_folder(args, plan, s, reference)
    if args.resume is not None:
        for what in cut_history(plan.out, int(model.num_timesteps)):
            print(f"train.py: resuming from {model.num_timesteps} steps: {what}", file=sys.stderr)
    evaluator = held_out_evaluator(args, plan.out, s, eval_env, judge, on_evaluation)
    interrupt = Interrupt()
    per = max(1, s.n_envs)
    checkpoints = checkpoint_callback(
        max(1, s.checkpoint_freq // per), plan.out / "checkpoints", s.env_kwargs, hasattr(model, "replay_buffer")
    )
    callbacks = [thread_phases(args.threads), checkpoints, evaluator, *extra_callbacks, stop_callback(interrupt)]
    if not args.no_progress:
        callbacks.append(progress_callback(ends_at))
    start_steps = int(model.num_timesteps)
    previous = {}
    if threading.current_thread() is threading.main_thread():  # a Ray Tune trial runs in a thread of its own
        previous = {sig: signal.signal(sig, interrupt) for sig in (signal.SIGINT, signal.SIGTERM)}
    try:
        saved, interrupted, wall = learn(args, plan, s, model, callbacks, evaluator, interrupt)
        curve = learning_curve(plan.out, reference)
        summary = run_summary(plan.out, model, start_steps, saved, interrupted, wall, reference)
        run["result"] = summary
        write_run(plan.out, run)
    finally:
        for sig, handler in previous.items():
            signal.signal(sig, handler)
        plan.lock.close()  # the folder is free for the next train.py
    print(yaml.safe_dump({"result": summary}, sort_keys=False), end="")
    if curve:
        print(f"wrote {curve}")
    return summary


def main(argv=None) -> int:
    args = parse_args(argv)
    try:
        summary = train(args)
    except ValueError as e:  # UsageError and agents.trained's checks on files
        print(f"train.py: error: {' '.join(str(e).split())}", file=sys.stderr)  # one line, whatever raised it
        return 2
    except KeyboardInterrupt:
        print("train.py: interrupted before training began: nothing saved", file=sys.stderr)
        return 130
    except OSError as e:  # a disk that filled, a folder that went away
        print(f"train.py: error: {e.strerror or e}: {e.filename or ''}", file=sys.stderr)
        return 1
    return 130 if summary["interrupted"] else 0


if __name__ == "__main__":
    sys.exit(main())
