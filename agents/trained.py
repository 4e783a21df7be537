"""Trained agents: find, check and load an SB3 model with its VecNormalize statistics, as a :class:`Policy`.

A run folder written by ``train.py`` holds ``run.yml`` (algorithm, env arguments, hyperparameters) and, for
every saved model ``X.zip``, its observation statistics ``X_vecnormalize.pkl`` beside it (checkpoints:
``rl_model_N_steps.zip`` with ``rl_model_vecnormalize_N_steps.pkl``, SB3's CheckpointCallback naming).
Everything that can be wrong with such files -- missing, another algorithm, another env, another observation
size, statistics that do not fit the model -- is found here and reported as a ``ValueError`` that says what
was expected, before torch or pickle sees the file.
"""

from __future__ import annotations

import json
import re
import zipfile
from pathlib import Path

import numpy as np

from .base import Policy

ENV_ID = "NSSSeat-v0"
ALGOS = ("ppo", "sac")
RUN_FILE = "run.yml"
PRETRAINED_DIR = Path(__file__).resolve().parent / "pretrained"
#: ``eval.py --policy NAME`` for the agents shipped in ``agents/pretrained/NAME-without-suffix``.
PRETRAINED = {f"{a}-pretrained": PRETRAINED_DIR / a / "model.zip" for a in ALGOS}


def _beside(model_path: Path, kind: str) -> Path:
    """A file saved with a model: ``X.zip`` -> ``X_<kind>.pkl``; SB3's checkpoint ``P_N_steps.zip`` ->
    ``P_<kind>_N_steps.pkl`` (CheckpointCallback's naming)."""
    model_path = Path(model_path)
    m = re.fullmatch(r"(.*)_(\d+)_steps\.zip", model_path.name)
    if m:
        return model_path.with_name(f"{m.group(1)}_{kind}_{m.group(2)}_steps.pkl")
    return model_path.with_name(f"{model_path.stem}_{kind}.pkl")


def vecnormalize_path(model_path: Path) -> Path:
    """Where the VecNormalize statistics of a saved model lie (the naming of ``train.py`` and SB3's checkpoints)."""
    return _beside(model_path, "vecnormalize")


def replay_buffer_path(model_path: Path) -> Path:
    """SAC's replay buffer beside a checkpoint (SB3's CheckpointCallback naming); resuming SAC reloads it."""
    return _beside(model_path, "replay_buffer")


def find_run_file(model_path: Path) -> Path | None:
    """``run.yml`` of the run a model belongs to: beside it, or one folder up (checkpoints/)."""
    for d in (Path(model_path).parent, Path(model_path).parent.parent):
        if (d / RUN_FILE).is_file():
            return d / RUN_FILE
    return None


def read_run(model_path: Path) -> dict:
    import yaml

    f = find_run_file(model_path)
    if f is None:
        raise ValueError(
            f"no {RUN_FILE} beside {model_path} or one folder up: it records the env arguments the model was "
            "trained with (train.py writes it)"
        )
    run = yaml.safe_load(f.read_text()) or {}
    if run.get("env_id") != ENV_ID:
        raise ValueError(f"{f} is a run on env {run.get('env_id')!r}, not {ENV_ID}")
    if run.get("algo") not in ALGOS:
        raise ValueError(f"{f}: algo must be one of {ALGOS}, got {run.get('algo')!r}")
    return run


def model_algo(model_path: Path) -> str:
    """'ppo' or 'sac', read off the saved zip's metadata without unpickling anything; ValueError otherwise."""
    model_path = Path(model_path)
    if not model_path.is_file():
        raise ValueError(f"no model file at {model_path}")
    try:
        with zipfile.ZipFile(model_path) as z:
            data = json.loads(z.read("data"))
    except (zipfile.BadZipFile, KeyError, json.JSONDecodeError) as e:
        raise ValueError(f"{model_path} is not a stable-baselines3 model zip ({e})") from None
    if "n_epochs" in data and "gae_lambda" in data:
        return "ppo"
    if "tau" in data and "target_entropy" in data:
        return "sac"
    raise ValueError(f"{model_path} is an SB3 model of an algorithm other than {ALGOS}")


def check_spaces(model, env_obs_space, env_action_space, where: str) -> None:
    """The model's observation and action spaces must be the env's exactly (shape, then bounds)."""
    mo, ma = model.observation_space, model.action_space
    if mo.shape != env_obs_space.shape:
        raise ValueError(
            f"{where} was trained on observations of shape {mo.shape}, but {ENV_ID} with these arguments "
            f"gives {env_obs_space.shape}: another env, or another weighted_obs setting"
        )
    if not (np.array_equal(mo.low, env_obs_space.low) and np.array_equal(mo.high, env_obs_space.high)):
        raise ValueError(f"{where} was trained on an observation space with other bounds than {ENV_ID}'s")
    if ma.shape != env_action_space.shape or not np.array_equal(ma.low, env_action_space.low):
        raise ValueError(f"{where} acts in {ma}, but {ENV_ID}'s action space is {env_action_space}")


def load_vecnormalize(path: Path, venv):
    """VecNormalize statistics for ``venv``; ValueError if missing or of another observation size."""
    import pickle

    from stable_baselines3.common.vec_env import VecNormalize

    path = Path(path)
    if not path.is_file():
        raise ValueError(f"no VecNormalize statistics at {path} (train.py saves them beside every model)")
    try:
        with path.open("rb") as fh:
            vn = pickle.load(fh)
    except Exception as e:  # a truncated or foreign pickle
        raise ValueError(f"{path} is not a VecNormalize file ({type(e).__name__}: {e})") from None
    if not isinstance(vn, VecNormalize):
        raise ValueError(f"{path} holds a {type(vn).__name__}, not VecNormalize statistics")
    shape = np.shape(vn.obs_rms.mean) if vn.norm_obs else venv.observation_space.shape
    if shape != venv.observation_space.shape:
        raise ValueError(
            f"the VecNormalize statistics in {path} are for observations of shape {shape}, "
            f"but the env gives {venv.observation_space.shape}"
        )
    vn.set_venv(venv)
    return vn


def load_agent(model_path: Path, venv=None):
    """Load a trained agent: (model, VecNormalize or None, run dict). ``venv`` defaults to one env of the run."""
    import stable_baselines3 as sb3

    from nss_gym.envs import NSSSeatSB3VecEnv

    model_path = Path(model_path)
    algo = model_algo(model_path)
    run = read_run(model_path)
    if run["algo"] != algo:
        raise ValueError(f"{model_path} is a {algo.upper()} model but its {RUN_FILE} says {run['algo']!r}")
    if venv is None:
        venv = NSSSeatSB3VecEnv(1, **run.get("env_kwargs", {}))
    model = getattr(sb3, algo.upper()).load(model_path, device="cpu")
    check_spaces(model, venv.observation_space, venv.action_space, str(model_path))
    vn = load_vecnormalize(vecnormalize_path(model_path), venv) if run.get("normalize", True) else None
    if vn is not None:
        vn.training, vn.norm_reward = False, False
    return model, vn, run


class TrainedPolicy(Policy):
    """A trained SB3 agent as a :class:`Policy`: observations normalised by its frozen VecNormalize
    statistics, the deterministic action mapped to a PLA pressure [Pa abs] as the env maps it.

    ``env_kwargs`` are the env arguments the agent was trained with (from ``run.yml``), updated with the run's
    ``deploy_env_kwargs`` (the guard, say); evaluation builds its env core with them, so the observation and
    the action mapping are the ones the agent knows, and the deployed rules apply.
    """

    def __init__(self, model_path: Path | str, name: str | None = None):
        self.path = Path(model_path)
        self.model, self.vecnorm, self.run = load_agent(self.path)
        self.name = name or str(self.path)
        self.env_kwargs = {**self.run.get("env_kwargs", {}), **(self.run.get("deploy_env_kwargs") or {})}
        self.core = None  # set by bind(): the env core whose action mapping turns actions into pressures

    def bind(self, core) -> None:
        """Use ``core``'s action mapping (its per-plant optimum in residual mode) for the pressures."""
        self.core = core

    def act(self, obs: np.ndarray) -> np.ndarray:
        if self.core is None:
            raise RuntimeError("TrainedPolicy.act needs bind(core) first: the action mapping is the env's")
        obs = np.asarray(obs, dtype=np.float32)
        x = self.vecnorm.normalize_obs(obs) if self.vecnorm is not None else obs
        action, _ = self.model.predict(x, deterministic=True)
        return self.core.command_pa(np.clip(action, -1.0, 1.0))


def is_model_path(name: str) -> bool:
    return name in PRETRAINED or name.endswith(".zip")


def trained_policy(name: str) -> TrainedPolicy:
    """``sac-pretrained`` / ``ppo-pretrained`` (shipped in agents/pretrained/) or a path to a model zip."""
    path = PRETRAINED.get(name, Path(name))
    if name in PRETRAINED and not path.is_file():
        raise ValueError(f"{name}: no shipped agent at {path}")
    return TrainedPolicy(path, name=name)


def export(model_path: Path, dest: Path) -> list[Path]:
    """Copy a trained agent (model, its VecNormalize statistics, run.yml) into ``dest`` as ``model.zip``,
    ``model_vecnormalize.pkl`` and ``run.yml``: the layout of ``agents/pretrained/<algo>/``."""
    import shutil

    model_path = Path(model_path)
    load_agent(model_path)  # refuse to export what would not load
    dest = Path(dest)
    dest.mkdir(parents=True, exist_ok=True)
    pairs = [(model_path, dest / "model.zip"), (find_run_file(model_path), dest / RUN_FILE)]
    stats = vecnormalize_path(model_path)
    if stats.is_file():
        pairs.append((stats, dest / "model_vecnormalize.pkl"))
    for src, dst in pairs:
        shutil.copyfile(src, dst)
    return [dst for _, dst in pairs]


def main(argv=None) -> int:
    import argparse
    import sys

    ap = argparse.ArgumentParser(description="Ship a trained agent: python -m agents.trained MODEL.zip DEST_DIR")
    ap.add_argument("model", type=Path, help="a model zip of a train.py run (best_model.zip, say)")
    ap.add_argument("dest", type=Path, help="folder to write model.zip, model_vecnormalize.pkl, run.yml into")
    args = ap.parse_args(argv)
    try:
        for p in export(args.model, args.dest):
            print(f"wrote {p}")
    except ValueError as e:
        print(f"agents.trained: error: {e}", file=sys.stderr)
        return 2
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
