"""Train a PPO or SAC agent on NSSSeat-v0 (stable-baselines3), over the batched core with no subprocesses.

    python train.py --algo sac --out runs/sac                 # the defaults of agents/hyperparams.yml
    python train.py --algo ppo --timesteps 200000 --n-envs 16 --seed 1 --out runs/ppo-short
    python train.py --algo sac --hyperparams learning_rate:1e-4 gamma:0.99 --out runs/sac-lr
    python train.py --resume runs/sac/checkpoints/rl_model_100000_steps.zip   # continue a run

The run folder (--out) gets: ``run.yml`` (what was trained, with which env arguments and hyperparameters),
TensorBoard logs in ``tb/``, checkpoints in ``checkpoints/`` every --checkpoint-freq steps, ``best_model.zip``
(kept by an EvalCallback on held-out roads every --eval-freq steps), ``final_model.zip``, each with its
VecNormalize statistics beside it (``*_vecnormalize.pkl``), ``evaluations.npz`` and ``learning_curve.png``.
Ctrl-C saves a checkpoint (and its statistics) and prints the command that resumes from it.

The held-out roads: Table 2's 12 cells (classes A-D at the paper's speeds x 60/75/90 kg) on road realisations
seeded ``(VALIDATION_SEED, class, mass index)``; training draws its roads from the env's generator and
``eval.py`` uses the study's seeds (base 2020), so neither is seen in validation.
"""

from __future__ import annotations

import argparse
import inspect
import math
import signal
import sys
import time
from pathlib import Path

import numpy as np

HYPERPARAMS = Path(__file__).resolve().parent / "agents" / "hyperparams.yml"
VALIDATION_SEED = 8608
MASSES_KG = (60.0, 75.0, 90.0)
ACTIVATIONS = ("relu", "tanh", "elu", "leaky_relu")
#: keys of a hyperparameter section that are train.py's own, not the algorithm's constructor arguments
OWN_KEYS = ("n_envs", "n_timesteps", "policy", "normalize", "env_kwargs", "deploy_env_kwargs")


class UsageError(ValueError):
    """Bad arguments or files: reported in one line, exit status 2."""


def parse_args(argv):
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--algo", choices=("ppo", "sac"), help="the algorithm (required unless --resume)")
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
        "--hyperparams", nargs="+", default=[], metavar="KEY:VALUE", help="override the yml, values as YAML"
    )
    ap.add_argument("--hyperparams-file", type=Path, default=HYPERPARAMS, help="the hyperparameter yml")
    ap.add_argument("--eval-freq", type=int, default=50_000, help="env steps between evaluations on held-out roads")
    ap.add_argument("--checkpoint-freq", type=int, default=100_000, help="env steps between checkpoints")
    ap.add_argument("--eval-episode-s", type=float, default=20.0, help="length of each held-out episode [s], 6-600")
    ap.add_argument("--threads", type=int, default=1, help="torch threads, 1-64 (1 is fastest for small MLPs)")
    ap.add_argument("--no-progress", action="store_true", help="no progress bar")
    ap.add_argument("--verbose", type=int, default=0, choices=(0, 1, 2), help="SB3 verbosity")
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
        if getattr(args, name) < 1:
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
        try:
            out[key] = yaml.safe_load(value)
        except yaml.YAMLError as e:
            raise UsageError(f"--hyperparams {key}: {value!r} is not a YAML value ({e})") from None
        if isinstance(out[key], str):  # YAML 1.1 reads 1e-4 (no dot) as a string
            try:
                out[key] = float(out[key])
            except ValueError:
                pass
    return out


def load_hyperparams(path: Path, algo: str, env_id: str) -> dict:
    import yaml

    if not path.is_file():
        raise UsageError(f"no hyperparameter file at {path}")
    doc = yaml.safe_load(path.read_text()) or {}
    try:
        return dict(doc[algo][env_id])
    except (KeyError, TypeError):
        raise UsageError(f"{path} has no section {algo}: {env_id}:") from None


def resolve(hp: dict, algo_cls) -> dict:
    """The hyperparameters (yml section with the overrides applied), checked against the algorithm's constructor."""
    valid = set(inspect.signature(algo_cls.__init__).parameters) - {"self", "env", "policy", "device", "seed"}
    unknown = set(hp) - valid - set(OWN_KEYS)
    if unknown:
        raise UsageError(
            f"unknown hyperparameters for {algo_cls.__name__}: {sorted(unknown)}; "
            f"valid: {', '.join(sorted(valid | set(OWN_KEYS)))}"
        )
    for key in ("env_kwargs", "deploy_env_kwargs"):
        if not isinstance(hp.get(key, {}), dict):
            raise UsageError(f"{key} must be a mapping of NSSSeat-v0 arguments")
    if not isinstance(hp.get("normalize", True), bool | dict):
        raise UsageError("normalize must be true, false or a mapping of VecNormalize arguments")
    return hp


def schedule(value, name: str):
    """rl-zoo3's ``lin_X``: a rate decaying linearly from X to 0 over the run; a number stays constant."""
    if isinstance(value, str) and value.startswith("lin_"):
        try:
            start = float(value[4:])
        except ValueError:
            raise UsageError(f"{name}: lin_X needs a number X, got {value!r}") from None
        return lambda progress_remaining: progress_remaining * start
    return value


def policy_kwargs(pk: dict | None) -> dict:
    import torch

    pk = dict(pk or {})
    act = pk.get("activation_fn")
    if act is not None:
        if act not in ACTIVATIONS:
            raise UsageError(f"policy_kwargs.activation_fn must be one of {ACTIVATIONS}, got {act!r}")
        pk["activation_fn"] = {"relu": torch.nn.ReLU, "tanh": torch.nn.Tanh, "elu": torch.nn.ELU}.get(
            act, torch.nn.LeakyReLU
        )
    return pk


#: What the held-out judge (the EvalCallback that picks best_model.zip, and heldout.csv) fixes whatever the
#: training randomises: the nominal plant, the nominal valve, clean sensors, so that every evaluation of a run
#: is on the same plants and its figures compare across evaluations.
JUDGED_ON = {"plant": "nominal", "valve_jitter": 0.0, "sensor_noise": False}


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
    n_envs: int, env_kwargs: dict, normalize, seed: int, gamma: float, eval_episode_s: float, deploy: dict | None = None
):
    """The training VecEnv (VecMonitor, VecNormalize) and the held-out one (statistics frozen, raw reward).

    The held-out env runs the agent as it is deployed: ``env_kwargs`` updated with ``deploy`` (the
    ``deploy_env_kwargs`` of the yml, e.g. the guard on and the training-only penalties off)."""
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

    def run(self, act, core=None) -> tuple[np.ndarray, float]:
        """One held-out episode per plant under ``act(obs) -> action``: (Wk rms per plant, mean return)."""
        core = core or self.core
        obs = restart(core, self.scenarios)
        k0 = round(self.DISCARD_S * core.cfg.control_hz)
        sq, ret = np.zeros(core.n), np.zeros(core.n)
        for k in range(core.cfg.max_episode_steps):
            obs, r, _, _, info = core.step(act(obs))
            ret += r
            if k >= k0:
                sq += info["aw_rms_step_m_s2"] ** 2
        return np.sqrt(sq / (core.cfg.max_episode_steps - k0)), float(ret.mean())

    def change_pct(self, model, vecnorm) -> np.ndarray:
        def act(obs):
            x = vecnorm.normalize_obs(obs) if vecnorm is not None else obs
            return model.predict(x, deterministic=True)[0]

        return 100.0 * (self.run(act)[0] / self.passive - 1.0)


def comfort_callback(judge: HeldOutComfort, out: Path):
    """After every evaluation: log the held-out Wk change to TensorBoard and append it to ``heldout.csv``."""
    from stable_baselines3.common.callbacks import BaseCallback

    class LogComfort(BaseCallback):
        def _on_step(self) -> bool:
            ch = judge.change_pct(self.model, self.model.get_vec_normalize_env())
            self.logger.record("eval/wk_change_vs_passive_pct", float(ch.mean()))
            f = out / "heldout.csv"
            new = not f.is_file()
            with f.open("a") as fh:
                if new:
                    fh.write("timesteps,wall_s,mean_change_pct," + ",".join(self.cells()) + "\n")
                wall = time.perf_counter() - T0[0]
                fh.write(f"{self.num_timesteps},{wall:.1f},{ch.mean():.3f}," + ",".join(f"{c:.3f}" for c in ch) + "\n")
            return True

        def cells(self):
            return [f"{sc['road_class']}{sc['mass_kg']:g}" for sc in judge.scenarios]

    return LogComfort()


T0 = [time.perf_counter()]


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
        axes[1].axhline(-15.0, color="g", ls=":", label="target -15 %")
        axes[1].set(xlabel="env steps", ylabel="Wk rms vs passive [%]", title="held-out Table 2 cells, mean")
        axes[1].grid(alpha=0.3)
        axes[1].legend()
    fig.tight_layout()
    path = out / "learning_curve.png"
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def continue_evaluations(evaluator, npz: Path) -> None:
    """On --resume: the EvalCallback carries on the run's evaluations.npz, and its best model stays the best
    unless beaten (a fresh callback would overwrite both with its first evaluation)."""
    if not npz.is_file():
        return
    d = np.load(npz)
    evaluator.evaluations_timesteps = d["timesteps"].tolist()
    evaluator.evaluations_results = d["results"].tolist()
    evaluator.evaluations_length = d["ep_lengths"].tolist()
    if len(d["results"]):
        evaluator.best_mean_reward = float(np.max(np.mean(d["results"], axis=1)))


def write_run(out: Path, run: dict) -> None:
    import yaml

    class Plain(yaml.SafeDumper):  # no &id anchors for values that appear twice
        def ignore_aliases(self, data):
            return True

    (out / "run.yml").write_text(yaml.dump(run, Dumper=Plain, sort_keys=False))


def save_with_stats(model, path_zip: Path) -> None:
    """The model and, beside it, the VecNormalize statistics it needs (agents.trained naming)."""
    from agents.trained import vecnormalize_path

    model.save(path_zip)
    vn = model.get_vec_normalize_env()
    if vn is not None:
        vn.save(vecnormalize_path(path_zip))


def continued_stats(model_path: Path, venv):
    """The VecNormalize statistics saved beside ``model_path``, over the training env ``venv`` (a VecNormalize)
    in its place: they go on updating, with the run's reward normalisation and discount (--resume, --init-from)."""
    from agents import trained

    stats = trained.load_vecnormalize(trained.vecnormalize_path(model_path), venv.venv)
    stats.training, stats.norm_reward, stats.gamma = True, venv.norm_reward, venv.gamma
    return stats


def init_from(model, venv, path: Path, algo: str, normalize):
    """Load the weights (policy and optimiser) of the model zip ``path`` into ``model``, and its VecNormalize
    statistics into the training env (they go on updating); returns the training env. The spaces must match."""
    import torch

    from agents import trained

    if trained.model_algo(path) != algo:
        raise UsageError(f"--init-from {path} is a {trained.model_algo(path).upper()} model, not {algo.upper()}")
    src = model.__class__.load(path, device="cpu")
    trained.check_spaces(src, venv.observation_space, venv.action_space, str(path))
    try:
        model.set_parameters(src.get_parameters(), exact_match=True, device="cpu")
    except ValueError as e:
        raise UsageError(f"--init-from {path}: its networks differ from the yml's policy_kwargs ({e})") from None
    if getattr(src, "log_ent_coef", None) is not None and getattr(model, "log_ent_coef", None) is not None:
        with torch.no_grad():  # SAC's learned entropy coefficient is a tensor of its own, not in the state dicts
            model.log_ent_coef.copy_(src.log_ent_coef)
    if normalize is not False:
        stats = continued_stats(path, venv)
        model.set_env(stats)
        return stats
    return venv


def train(args, extra_callbacks=()) -> dict:
    import stable_baselines3 as sb3
    import torch
    import yaml
    from stable_baselines3.common.callbacks import BaseCallback, CallbackList, CheckpointCallback, EvalCallback

    from agents import trained

    torch.set_num_threads(args.threads)
    overrides = parse_overrides(args.hyperparams)
    if args.resume is not None:
        algo = trained.model_algo(args.resume)
        if args.algo is not None and args.algo != algo:
            raise UsageError(f"--algo {args.algo} but {args.resume} is a {algo.upper()} model")
        prev = trained.read_run(args.resume)
        if prev["algo"] != algo:
            raise UsageError(f"{args.resume} is a {algo.upper()} model but its run.yml says {prev['algo']!r}")
        hp = {**prev["hyperparams"], **overrides}
        out = args.out or trained.find_run_file(args.resume).parent
        seed = prev.get("seed", args.seed)
    else:
        algo = args.algo
        hp = load_hyperparams(args.hyperparams_file, algo, trained.ENV_ID)
        hp = {**hp, **overrides}
        out = args.out or Path("runs") / f"{algo}-seed{args.seed}"
        seed = args.seed
    algo_cls = getattr(sb3, algo.upper())
    hp = resolve(hp, algo_cls)
    n_envs = args.n_envs or int(hp.get("n_envs", 8))
    total = args.timesteps or int(float(hp.get("n_timesteps", 100_000)))
    env_kwargs = dict(hp.get("env_kwargs", {}))
    deploy = dict(hp.get("deploy_env_kwargs", {}))
    normalize = hp.get("normalize", True)
    algo_kw = {k: v for k, v in hp.items() if k not in OWN_KEYS}
    algo_kw["policy_kwargs"] = policy_kwargs(algo_kw.get("policy_kwargs"))
    for key in ("learning_rate", "clip_range"):
        if key in algo_kw:
            algo_kw[key] = schedule(algo_kw[key], key)
    gamma = float(algo_kw.get("gamma", 0.99))

    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    venv, eval_env = make_envs(n_envs, env_kwargs, normalize, seed, gamma, args.eval_episode_s, deploy)
    judge = HeldOutComfort({**env_kwargs, **deploy}, args.eval_episode_s)
    reference = judge.passive_return  # the line the agent's held-out return must pass

    if args.resume is not None:
        model = algo_cls.load(args.resume, device="cpu")
        trained.check_spaces(model, venv.observation_space, venv.action_space, str(args.resume))
        if normalize is not False:
            venv = continued_stats(args.resume, venv)
        model = algo_cls.load(args.resume, env=venv, device="cpu", tensorboard_log=str(out / "tb"))
        buffer = trained.replay_buffer_path(args.resume)
        if hasattr(model, "load_replay_buffer") and buffer.is_file():
            model.load_replay_buffer(buffer)
        if total <= model.num_timesteps:
            raise UsageError(f"{args.resume} already has {model.num_timesteps} steps; give --timesteps above that")
    else:
        try:
            model = algo_cls(
                hp.get("policy", "MlpPolicy"),
                venv,
                seed=seed,
                device="cpu",
                verbose=args.verbose,
                tensorboard_log=str(out / "tb"),
                **algo_kw,
            )
        except (TypeError, ValueError, AssertionError) as e:
            raise UsageError(f"{algo.upper()} rejected the hyperparameters: {e}") from None
        if args.init_from is not None:
            venv = init_from(model, venv, args.init_from, algo, normalize)

    run = {
        "env_id": trained.ENV_ID,
        "algo": algo,
        "seed": seed,
        "n_envs": n_envs,
        "total_timesteps": total,
        "env_kwargs": env_kwargs,
        "deploy_env_kwargs": deploy,
        "normalize": normalize,
        "hyperparams": {**hp, "n_envs": n_envs, "n_timesteps": total},
        "init_from": str(args.init_from) if args.init_from is not None else None,
        "validation": {"seed": VALIDATION_SEED, "episode_s": args.eval_episode_s, "passive_return": reference},
        "versions": {"stable_baselines3": str(sb3.__version__), "torch": str(torch.__version__)},
    }
    write_run(out, run)

    class SaveStatsOnBest(BaseCallback):
        def _on_step(self) -> bool:
            vn = self.model.get_vec_normalize_env()
            if vn is not None:
                vn.save(trained.vecnormalize_path(out / "best_model.zip"))
            return True

    per = max(1, n_envs)
    evaluator = EvalCallback(
        eval_env,
        n_eval_episodes=eval_env.num_envs,
        eval_freq=max(1, args.eval_freq // per),
        best_model_save_path=str(out),
        log_path=str(out),
        deterministic=True,
        callback_on_new_best=SaveStatsOnBest(),
        callback_after_eval=comfort_callback(judge, out),
        verbose=args.verbose,
    )
    if args.resume is not None:
        continue_evaluations(evaluator, out / "evaluations.npz")
    callbacks = [
        CheckpointCallback(
            save_freq=max(1, args.checkpoint_freq // per),
            save_path=str(out / "checkpoints"),
            save_vecnormalize=True,
            save_replay_buffer=hasattr(model, "replay_buffer"),
        ),
        evaluator,
        *extra_callbacks,
    ]
    t0 = T0[0] = time.perf_counter()
    interrupted = False
    previous = signal.getsignal(signal.SIGINT)
    signal.signal(signal.SIGINT, signal.default_int_handler)  # Ctrl-C raises KeyboardInterrupt, even if ignored
    try:
        model.learn(
            total_timesteps=total - model.num_timesteps if args.resume is not None else total,
            callback=CallbackList(callbacks),
            progress_bar=not args.no_progress,
            reset_num_timesteps=args.resume is None,
            tb_log_name=algo,
        )
    except KeyboardInterrupt:
        interrupted = True
    finally:
        signal.signal(signal.SIGINT, previous)
    wall = time.perf_counter() - t0
    if interrupted:
        saved = out / "checkpoints" / f"interrupted_{model.num_timesteps}_steps.zip"
        saved.parent.mkdir(parents=True, exist_ok=True)
        save_with_stats(model, saved)
        if hasattr(model, "save_replay_buffer"):  # SAC: what --resume needs to go on learning off-policy
            model.save_replay_buffer(trained.replay_buffer_path(saved))
        print(f"\ninterrupted at {model.num_timesteps} steps: saved {saved} (+ its VecNormalize statistics)")
        print(f"resume with: python train.py --resume {saved} --timesteps {total}")
    else:
        saved = out / "final_model.zip"
        save_with_stats(model, saved)
    curve = learning_curve(out, reference)
    summary = {
        "steps": int(model.num_timesteps),
        "wall_s": round(wall, 1),
        "steps_per_s": round(model.num_timesteps / wall, 1) if wall > 0 else None,
        "interrupted": interrupted,
        "saved": str(saved),
        "passive_return": reference,
    }
    ev = out / "evaluations.npz"
    if ev.is_file():
        d = np.load(ev)
        best = int(np.argmax(d["results"].mean(axis=1)))
        summary["best_return"] = float(d["results"].mean(axis=1)[best])
        summary["best_at_steps"] = int(d["timesteps"][best])
    run["result"] = summary
    write_run(out, run)
    print(yaml.safe_dump({"result": summary}, sort_keys=False), end="")
    if curve:
        print(f"wrote {curve}")
    return summary


def main(argv=None) -> int:
    args = parse_args(argv)
    try:
        summary = train(args)
    except ValueError as e:  # UsageError and agents.trained's checks on files
        print(f"train.py: error: {e}", file=sys.stderr)
        return 2
    return 130 if summary["interrupted"] else 0


if __name__ == "__main__":
    sys.exit(main())
