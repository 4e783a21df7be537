"""Trained agents: save, find, check and load an SB3 model with its VecNormalize statistics, as a :class:`Policy`.

A run folder written by ``train.py`` holds ``run.yml`` (algorithm, env arguments, hyperparameters) and the
saved models ``X.zip`` (checkpoints: ``checkpoints/rl_model_N_steps.zip``, SB3's CheckpointCallback naming).

**Nothing is unpickled.** Every model zip the project writes carries, as the entry ``nss_gym.json``, its
VecNormalize statistics (plain numbers), the env arguments it was trained with and its step count, so that a
model and its statistics are one file, renamed into place in one step (:func:`save_model`). Loading
(:func:`load_model`) reads the zip's ``data`` as JSON and replaces every entry SB3 would unpickle
(``:serialized:``: the spaces, the policy class, its keyword arguments, the schedules, buffers of the last
rollout) with objects rebuilt from the readable part of the zip and from ``run.yml``; an entry it cannot
rebuild is refused. The network weights are read by ``torch.load(weights_only=True)``. SAC's replay buffer is
saved beside a checkpoint as plain arrays (``*_replay_buffer_N_steps.npz``, loaded with
``allow_pickle=False``).

Files of older runs -- ``X_vecnormalize.pkl`` statistics and ``*_replay_buffer*.pkl`` buffers beside a model --
are pickles, which run whatever code they were made to run; they are read only when asked (``allow_pickle``,
``--allow-pickle`` on the command lines). ``python -m agents.trained OLD.zip DEST --allow-pickle`` converts
such a model once, into the form above.

Everything that can be wrong with such files -- missing, another algorithm, another env, another observation
size, statistics that do not fit the model -- is found here and reported as a ``ValueError`` that says what
was expected.
"""

from __future__ import annotations

import inspect
import io
import json
import re
import zipfile
from pathlib import Path

import numpy as np

from nss_gym.io import atomic_path, write_bytes

from .base import Policy
from .conventions import ALGO_CLASSES, ALGOS, ENV_ID, JUDGED_ON, SHIPPED  # noqa: F401  (re-exported: the scripts read them here)

RUN_FILE = "run.yml"
#: the zip entry with what nss-gym saves beside SB3's: VecNormalize statistics, env arguments, step count
META = "nss_gym.json"
META_FORMAT = 1
PRETRAINED_DIR = Path(__file__).resolve().parent / "pretrained"
#: ``eval.py --policy NAME`` for the agents shipped in ``agents/pretrained/NAME-without-suffix``.
PRETRAINED = {f"{a}-pretrained": PRETRAINED_DIR / a / "model.zip" for a in SHIPPED}
#: the agent with the road look-ahead sensor (agents/hyperparams/ppo_preview.yml: preview_s 0.1)
PRETRAINED["ppo-preview"] = PRETRAINED_DIR / "ppo-preview" / "model.zip"
ACTIVATIONS = ("relu", "tanh", "elu", "leaky_relu")
#: entries of a model zip SB3 pickles that loading does without (None: SB3 rebuilds them on the next learn())
NOT_NEEDED = (
    "_last_obs",
    "_last_episode_starts",
    "_last_original_obs",
    "ep_info_buffer",
    "ep_success_buffer",
    "rollout_buffer_class",
    "replay_buffer_class",
)
ALLOW_PICKLE_HINT = (
    "a pickle can run any code it was made to run: pass --allow-pickle (allow_pickle=True) only for files you "
    "made or trust, or convert the model once with python -m agents.trained MODEL.zip DEST --allow-pickle"
)


def _beside(model_path: Path, kind: str, suffix: str) -> Path:
    """A file saved with a model: ``X.zip`` -> ``X_<kind><suffix>``; SB3's checkpoint ``P_N_steps.zip`` ->
    ``P_<kind>_N_steps<suffix>`` (CheckpointCallback's naming)."""
    model_path = Path(model_path)
    m = re.fullmatch(r"(.*)_(\d+)_steps\.zip", model_path.name)
    if m:
        return model_path.with_name(f"{m.group(1)}_{kind}_{m.group(2)}_steps{suffix}")
    return model_path.with_name(f"{model_path.stem}_{kind}{suffix}")


def vecnormalize_path(model_path: Path) -> Path:
    """Where an older run kept a model's VecNormalize statistics (a pickle; nss-gym now keeps them in the zip)."""
    return _beside(model_path, "vecnormalize", ".pkl")


def replay_buffer_path(model_path: Path) -> Path:
    """SAC's replay buffer beside a checkpoint, as plain arrays; resuming SAC reloads it."""
    return _beside(model_path, "replay_buffer", ".npz")


def legacy_replay_buffer_path(model_path: Path) -> Path:
    """Where an older run (SB3's CheckpointCallback) pickled the replay buffer."""
    return _beside(model_path, "replay_buffer", ".pkl")


def find_run_file(model_path: Path) -> Path | None:
    """``run.yml`` of the run a model belongs to: beside it, or one folder up (checkpoints/)."""
    for d in (Path(model_path).parent, Path(model_path).parent.parent):
        if (d / RUN_FILE).is_file():
            return d / RUN_FILE
    return None


def read_run_file(f: Path) -> dict:
    """A ``run.yml``: YAML (never unsafe tags), of this env and a known algorithm; ValueError otherwise."""
    import yaml

    try:
        run = yaml.safe_load(Path(f).read_text())
    except (OSError, UnicodeDecodeError, yaml.YAMLError) as e:
        first = str(e).splitlines()[0] if str(e) else type(e).__name__
        raise ValueError(f"{f} is not a readable YAML file ({first})") from None
    if not isinstance(run, dict):
        raise ValueError(f"{f} is not a train.py run file (a mapping with env_id, algo, hyperparams, ...)")
    if run.get("env_id") != ENV_ID:
        raise ValueError(f"{f} is a run on env {run.get('env_id')!r}, not {ENV_ID}")
    if run.get("algo") not in ALGOS:
        raise ValueError(f"{f}: algo must be one of {ALGOS}, got {run.get('algo')!r}")
    for key in ("hyperparams", "env_kwargs", "deploy_env_kwargs", "freqs", "validation"):
        if not isinstance(run.get(key) if run.get(key) is not None else {}, dict):
            raise ValueError(f"{f}: {key} must be a mapping, got {type(run[key]).__name__}")
    for key in ("seed", "n_envs", "total_timesteps"):
        v = run.get(key)
        if v is not None and (isinstance(v, bool) or not isinstance(v, int) or v < (0 if key == "seed" else 1)):
            raise ValueError(f"{f}: {key} must be a whole number >= {0 if key == 'seed' else 1}, got {v!r}")
    if "normalize" in run:
        from . import zoo

        zoo.normalize_setting(run["normalize"], str(f))
    return run


def read_run(model_path: Path) -> dict:
    """The run a model belongs to: train.py's ``run.yml`` beside it (or one folder up), else the rl-zoo3 run
    folder it is in (:func:`agents.zoo.find_run`); ValueError if neither."""
    from . import zoo

    f = find_run_file(model_path)
    if f is not None:
        return read_run_file(f)
    run = zoo.find_run(model_path)
    if run is None:
        raise ValueError(
            f"no {RUN_FILE} beside {model_path} or one folder up, and no rl-zoo3 run folder around it: they record "
            "the env arguments the model was trained with (train.py and rl-zoo3 write them)"
        )
    return run


#: The most a model zip's entry may inflate to [bytes] (read before inflating, from the zip's directory): its
#: JSON entries (SB3's data, nss-gym's statistics: kB here), and any other (the networks: ~100 kB here). A crafted
#: zip whose data entry inflated to 1.5 GB took 3.3 GB of memory before it was refused.
MAX_JSON_ENTRY_BYTES = 16 * 2**20
MAX_ENTRY_BYTES = 512 * 2**20


def check_entry_sizes(z: zipfile.ZipFile, where) -> None:
    """ValueError if an entry of ``z`` would inflate past :data:`MAX_JSON_ENTRY_BYTES` (a JSON one) or
    :data:`MAX_ENTRY_BYTES`, before any is read."""
    for info in z.infolist():
        cap = MAX_JSON_ENTRY_BYTES if info.filename in ("data", META) else MAX_ENTRY_BYTES
        if info.file_size > cap:
            raise ValueError(
                f"{where}: its entry {info.filename!r} would inflate to {info.file_size:,} bytes, past the "
                f"{cap:,} a model's entry may hold: not a model nss-gym wrote"
            )


def _zip_json(model_path: Path, entry: str):
    """One JSON entry of a model zip (None if absent); ValueError if the file is no zip, the entry no JSON, or an
    entry too large (:func:`check_entry_sizes`)."""
    model_path = Path(model_path)
    if not model_path.is_file():
        raise ValueError(f"no model file at {model_path}")
    try:
        with zipfile.ZipFile(model_path) as z:
            check_entry_sizes(z, model_path)
            if entry not in z.namelist():
                return None
            return json.loads(z.read(entry))
    except (zipfile.BadZipFile, json.JSONDecodeError, UnicodeDecodeError, OSError, EOFError) as e:
        raise ValueError(f"{model_path} is not a stable-baselines3 model zip ({e})") from None


def model_data(model_path: Path) -> dict:
    """The zip's ``data`` entry as plain JSON (nothing unpickled); ValueError if it is not an SB3 model zip."""
    data = _zip_json(model_path, "data")
    if not isinstance(data, dict):
        raise ValueError(f"{model_path} is not a stable-baselines3 model zip (no 'data' entry)")
    return data


def model_meta(model_path: Path) -> dict | None:
    """What :func:`save_model` stored in the zip (statistics, env arguments), or None for a zip without it."""
    meta = _zip_json(model_path, META)
    if meta is not None and not (isinstance(meta, dict) and meta.get("format") == META_FORMAT):
        raise ValueError(f"{model_path}: its {META} is not of format {META_FORMAT}")
    return meta


#: the module of each algorithm's policy class, as SB3 writes it in a zip's readable ``policy_class`` entry
POLICY_MODULES = {
    "stable_baselines3.common.policies": "ppo",  # ActorCriticPolicy: PPO's (A2C's too, told apart below)
    "stable_baselines3.sac.policies": "sac",
    "sb3_contrib.tqc.policies": "tqc",
    "sb3_contrib.crossq.policies": "crossq",
    "sb3_contrib.common.recurrent.policies": "ppo_lstm",
}


def model_algo(model_path: Path) -> str:
    """The algorithm of a saved zip (one of :data:`ALGOS`), read off its readable metadata -- the policy class's
    module, and for PPO its own hyperparameters -- without unpickling anything; ValueError otherwise."""
    data = model_data(model_path)
    pc = data.get("policy_class")
    algo = POLICY_MODULES.get(pc.get("__module__")) if isinstance(pc, dict) else None
    if algo is None:  # a zip whose policy class is not described: SB3's own keys of PPO and SAC
        if "n_epochs" in data and "gae_lambda" in data:
            algo = "ppo"
        elif "tau" in data and "target_entropy" in data and "top_quantiles_to_drop_per_net" not in data:
            algo = "sac"
    if algo in ("ppo", "ppo_lstm") and not ("n_epochs" in data and "gae_lambda" in data):
        algo = None  # A2C's policy is PPO's class
    if algo is None:
        raise ValueError(f"{model_path} is an SB3 model of an algorithm other than {ALGOS}")
    return algo


def algo_class(algo: str):
    """The class of algorithm ``algo`` (one of :data:`ALGOS`): SB3's, or sb3-contrib's."""
    import importlib

    if algo not in ALGO_CLASSES:
        raise ValueError(f"algo must be one of {ALGOS}, got {algo!r}")
    package, name = ALGO_CLASSES[algo]
    return getattr(importlib.import_module(package), name)


def is_recurrent(model) -> bool:
    """Whether ``model`` keeps a state between steps (RecurrentPPO's LSTM): its predict takes and returns it."""
    return hasattr(model.policy, "lstm_actor")


class Actor:
    """``model.predict`` over a batch of plants, deterministic, carrying a recurrent model's state from step to
    step (a memoryless one has none); :meth:`reset` starts every plant's episode again."""

    def __init__(self, model):
        self.model = model
        self.recurrent = is_recurrent(model)
        self.reset()

    def reset(self) -> None:
        self.state, self.starts = None, None

    def __call__(self, obs: np.ndarray) -> np.ndarray:
        if not self.recurrent:
            return self.model.predict(obs, deterministic=True)[0]
        n = len(obs)
        if self.starts is None or len(self.starts) != n:
            self.state, self.starts = None, np.ones(n, dtype=bool)
        action, self.state = self.model.predict(obs, state=self.state, episode_start=self.starts, deterministic=True)
        self.starts = np.zeros(n, dtype=bool)
        return action


def schedule(value, name: str):
    """rl-zoo3's ``lin_X``: a rate decaying linearly from X to 0 over the run; a number stays constant."""
    if isinstance(value, str) and value.startswith("lin_"):
        try:
            start = float(value[4:])
        except ValueError:
            raise ValueError(f"{name}: lin_X needs a number X, got {value!r}") from None
        return lambda progress_remaining: progress_remaining * start
    return value


#: rl-zoo3's names of the activations (``nn.Tanh`` in its "dict(...)" strings) -> nss-gym's
ZOO_ACTIVATIONS = {"nn.ReLU": "relu", "nn.Tanh": "tanh", "nn.ELU": "elu", "nn.LeakyReLU": "leaky_relu"}


def _zoo_value(node, text: str):
    """One value of rl-zoo3's ``dict(...)`` string, read without eval: a literal, a nested ``dict(...)`` or an
    activation ``nn.X`` (returned by nss-gym's name)."""
    import ast

    if isinstance(node, ast.Call) and isinstance(node.func, ast.Name) and node.func.id == "dict" and not node.args:
        return {kw.arg: _zoo_value(kw.value, text) for kw in node.keywords if kw.arg is not None}
    if isinstance(node, ast.Attribute):
        name = ast.unparse(node)
        if name in ZOO_ACTIVATIONS:
            return ZOO_ACTIVATIONS[name]
        raise ValueError(f"policy_kwargs {text!r}: {name} is not one of {sorted(ZOO_ACTIVATIONS)}")
    try:
        return ast.literal_eval(node)
    except ValueError:
        raise ValueError(
            f"policy_kwargs {text!r}: {ast.unparse(node)!r} is not a literal, dict(...) or nn.<Activation> "
            "(nss-gym reads rl-zoo3's string without running it)"
        ) from None


def parse_zoo_kwargs(text: str) -> dict:
    """rl-zoo3's ``"dict(net_arch=[64, 64], activation_fn=nn.Tanh)"`` (or ``{...}``) as a mapping, without
    eval: literals, nested ``dict(...)`` and ``nn.<Activation>`` only; ValueError for anything else."""
    import ast

    try:
        tree = ast.parse(text.strip(), mode="eval").body
    except SyntaxError:
        raise ValueError(f"policy_kwargs {text!r} is not a dict(...) expression") from None
    if isinstance(tree, ast.Dict):
        keys = [ast.literal_eval(k) if k is not None else None for k in tree.keys]
        if not all(isinstance(k, str) for k in keys):
            raise ValueError(f"policy_kwargs {text!r}: keys must be names")
        return {k: _zoo_value(v, text) for k, v in zip(keys, tree.values, strict=True)}
    value = _zoo_value(tree, text)
    if not isinstance(value, dict):
        raise ValueError(f"policy_kwargs {text!r} is not a dict(...) expression")
    return value


def policy_kwargs(pk: dict | str | None) -> dict:
    """``policy_kwargs`` of a hyperparameter section -- a mapping (``activation_fn`` by name) or rl-zoo3's
    ``"dict(...)"`` string (:func:`parse_zoo_kwargs`) -- with ``activation_fn`` turned into its torch class."""
    import torch

    if isinstance(pk, str):
        pk = parse_zoo_kwargs(pk)
    if pk is not None and not isinstance(pk, dict):
        raise ValueError(f"policy_kwargs must be a mapping or rl-zoo3's dict(...) string, got {pk!r}")
    pk = dict(pk or {})
    act = pk.get("activation_fn")
    if act is not None:
        if act not in ACTIVATIONS:
            raise ValueError(f"policy_kwargs.activation_fn must be one of {ACTIVATIONS}, got {act!r}")
        pk["activation_fn"] = {"relu": torch.nn.ReLU, "tanh": torch.nn.Tanh, "elu": torch.nn.ELU}.get(
            act, torch.nn.LeakyReLU
        )
    return pk


def _numbers(text: str, where: str) -> np.ndarray:
    """The numbers of numpy's printed array (``'[ -200. 20.]'``); ValueError if elided or not numbers."""
    if "..." in text:
        raise ValueError(f"{where}: the array is printed elided")
    try:
        return np.array(text.replace("[", " ").replace("]", " ").split(), dtype=np.float64)
    except ValueError:
        raise ValueError(f"{where}: {text[:60]!r} is not an array of numbers") from None


def box_from_description(item: dict, where: str):
    """A gymnasium Box from the readable part of SB3's serialized entry (dtype, _shape, low, high)."""
    from gymnasium.spaces import Box

    if not str(item.get(":type:", "")).endswith("gymnasium.spaces.box.Box'>"):
        raise ValueError(f"{where} is a {item.get(':type:')}, not a Box (nss-gym's spaces are boxes)")
    try:
        raw = item["_shape"]
        shape = tuple(int(n) for n in (json.loads(raw) if isinstance(raw, str) else raw))
        dtype = np.dtype(item["dtype"])
        low = _numbers(item["low"], where).reshape(shape).astype(dtype)
        high = _numbers(item["high"], where).reshape(shape).astype(dtype)
        return Box(low, high, shape=shape, dtype=dtype)
    except (KeyError, TypeError, ValueError, json.JSONDecodeError) as e:
        raise ValueError(f"{where} does not describe a Box ({e})") from None


def _as_shown(value):
    """A value as SB3 writes it in the readable part of a serialized entry: itself if JSON can hold it, else str."""
    try:
        return json.loads(json.dumps(value))
    except (TypeError, ValueError):
        return str(value)


def custom_objects(model_path: Path, data: dict, run: dict, algo_cls) -> dict:
    """A replacement for every entry of ``data`` SB3 would unpickle: rebuilt from the zip's readable description
    (spaces) and from the run's hyperparameters (policy class, its kwargs, schedules, train_freq). The policy's
    keyword arguments rebuilt must print as the zip's readable ones. An entry it cannot rebuild is refused."""
    hp = run.get("hyperparams") or {}
    defaults = inspect.signature(algo_cls.__init__).parameters
    out = {}
    for key, item in data.items():
        if not (isinstance(item, dict) and ":serialized:" in item):
            continue
        where = f"{model_path} ({key})"
        if key in NOT_NEEDED:
            out[key] = None
        elif key == "policy_class":
            name = hp.get("policy", "MlpPolicy")
            if name not in algo_cls.policy_aliases:
                raise ValueError(f"{where}: policy must be one of {sorted(algo_cls.policy_aliases)}, got {name!r}")
            out[key] = algo_cls.policy_aliases[name]
        elif key == "policy_kwargs":
            pk = policy_kwargs(hp.get("policy_kwargs"))
            shown = {k: v for k, v in item.items() if not k.startswith(":")}
            if shown != {k: _as_shown(v) for k, v in pk.items()}:
                raise ValueError(f"{where}: the zip's policy_kwargs {shown} are not the run.yml's {pk}")
            out[key] = pk
        elif key in ("learning_rate", "lr_schedule"):
            out[key] = schedule(hp.get("learning_rate", defaults["learning_rate"].default), "learning_rate")
        elif key in ("clip_range", "clip_range_vf") and key in defaults:
            out[key] = schedule(hp.get(key, defaults[key].default), key)
        elif key in ("observation_space", "action_space"):
            out[key] = box_from_description(item, where)
        elif key == "target_entropy" and key in defaults:  # TQC pickles it, a numpy float: -dim(action) if "auto"
            te = hp.get("target_entropy", defaults["target_entropy"].default)
            shape = box_from_description(data["action_space"], f"{model_path} (action_space)").shape
            out[key] = np.float32(-np.prod(shape) if te == "auto" else te)
        elif key == "train_freq" and key in defaults:
            tf = hp.get("train_freq", defaults["train_freq"].default)
            out[key] = tuple(tf) if isinstance(tf, list) else tf
        else:
            raise ValueError(f"{where}: a pickled entry nss-gym cannot rebuild, and does not unpickle")
    return out


def load_model(model_path: Path, run: dict, env=None, **kwargs):
    """An SB3 model from a zip, with nothing in the zip unpickled (:func:`custom_objects`); the weights are read
    with ``torch.load(weights_only=True)``. ValueError, in one line, for anything SB3 cannot load."""
    model_path = Path(model_path)
    algo = model_algo(model_path)
    algo_cls = algo_class(algo)
    objects = custom_objects(model_path, model_data(model_path), run, algo_cls)
    try:
        return algo_cls.load(model_path, env=env, device="cpu", custom_objects=objects, **kwargs)
    except Exception as e:  # a corrupt policy.pth, weights of other shapes, a pickle torch refuses ...
        first = (str(e).strip().splitlines() or [""])[0][:200]
        kind = type(e).__name__
        raise ValueError(f"{model_path} does not load as a {algo.upper()} model ({kind}: {first})") from None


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


def vecnormalize_state(vn) -> dict | None:
    """VecNormalize statistics and settings as plain JSON numbers (float64 round-trips exactly), or None."""
    if vn is None:
        return None
    if isinstance(vn.obs_rms, dict):
        raise ValueError("VecNormalize of dict observations is not supported (NSSSeat-v0's are a Box)")

    def rms(r):
        return {"mean": np.asarray(r.mean).tolist(), "var": np.asarray(r.var).tolist(), "count": float(r.count)}

    return {
        "norm_obs": bool(vn.norm_obs),
        "norm_reward": bool(vn.norm_reward),
        "clip_obs": float(vn.clip_obs),
        "clip_reward": float(vn.clip_reward),
        "gamma": float(vn.gamma),
        "epsilon": float(vn.epsilon),
        "obs_rms": rms(vn.obs_rms),
        "ret_rms": rms(vn.ret_rms),
    }


def vecnormalize_from_state(state: dict, venv, where: str):
    """A VecNormalize over ``venv`` (frozen: training False) with the statistics of :func:`vecnormalize_state`."""
    from stable_baselines3.common.vec_env import VecNormalize

    try:
        vn = VecNormalize(
            venv,
            training=False,
            norm_obs=bool(state["norm_obs"]),
            norm_reward=bool(state["norm_reward"]),
            clip_obs=float(state["clip_obs"]),
            clip_reward=float(state["clip_reward"]),
            gamma=float(state["gamma"]),
            epsilon=float(state["epsilon"]),
        )
        for name in ("obs_rms", "ret_rms"):
            r, s = getattr(vn, name), state[name]
            mean, var, count = np.asarray(s["mean"], float), np.asarray(s["var"], float), float(s["count"])
            if mean.shape != np.shape(r.mean) or var.shape != np.shape(r.var):
                raise ValueError(
                    f"the VecNormalize statistics in {where} are for observations of shape {mean.shape}, "
                    f"but the env gives {np.shape(r.mean)}"
                )
            if not (np.all(np.isfinite(mean)) and np.all(np.isfinite(var)) and np.all(var >= 0) and count > 0):
                raise ValueError(f"the VecNormalize statistics in {where} are not finite, or a variance is < 0")
            r.mean, r.var, r.count = mean, var, count
    except (KeyError, TypeError) as e:
        raise ValueError(f"the VecNormalize statistics in {where} are incomplete ({type(e).__name__}: {e})") from None
    return vn


def load_pickled_vecnormalize(path: Path, venv):
    """An older run's ``X_vecnormalize.pkl`` (a pickle: only ever called with allow_pickle)."""
    import pickle

    from stable_baselines3.common.vec_env import VecNormalize

    try:
        with Path(path).open("rb") as fh:
            vn = pickle.load(fh)
    except Exception as e:  # a truncated or foreign pickle
        raise ValueError(f"{path} is not a VecNormalize file ({type(e).__name__}: {e})") from None
    if not isinstance(vn, VecNormalize):
        raise ValueError(f"{path} holds a {type(vn).__name__}, not VecNormalize statistics")
    return vecnormalize_from_state(vecnormalize_state(vn), venv, str(path))


def load_vecnormalize(model_path: Path, venv, *, allow_pickle: bool = False, pickle_path: Path | None = None):
    """The VecNormalize statistics of a saved model over ``venv``: from the zip's ``nss_gym.json``; for an older
    model, from the pickle beside it (or at ``pickle_path``: an rl-zoo3 run's ``vecnormalize.pkl``), only with
    ``allow_pickle``. ValueError if missing or of another size."""
    model_path = Path(model_path)
    meta = model_meta(model_path)
    if meta is not None:
        if meta.get("vecnormalize") is None:
            raise ValueError(f"{model_path} was saved without VecNormalize statistics, but its run normalises")
        return vecnormalize_from_state(meta["vecnormalize"], venv, str(model_path))
    old = Path(pickle_path) if pickle_path is not None else vecnormalize_path(model_path)
    if not old.is_file():
        raise ValueError(
            f"no VecNormalize statistics in {model_path} (train.py saves them in the zip) nor beside it at {old}"
        )
    if not allow_pickle:
        raise ValueError(f"{model_path} keeps its VecNormalize statistics in the pickle {old}: {ALLOW_PICKLE_HINT}")
    return load_pickled_vecnormalize(old, venv)


def _buffer_arrays(buffer) -> dict:
    return {k: v for k, v in vars(buffer).items() if isinstance(v, np.ndarray)}


def save_replay_buffer(model, path: Path) -> Path:
    """SAC's replay buffer as plain arrays (``.npz``), atomically."""
    buf = model.replay_buffer
    with atomic_path(path) as tmp, tmp.open("wb") as fh:
        np.savez(fh, pos=np.int64(buf.pos), full=np.bool_(buf.full), **_buffer_arrays(buf))
    return Path(path)


def load_replay_buffer(model, path: Path, *, allow_pickle: bool = False) -> bool:
    """Fill ``model``'s replay buffer from :func:`save_replay_buffer`'s file (no pickle); an older run's pickle
    (SB3's) only with ``allow_pickle``. False if there is none; ValueError if it does not fit the model's."""
    path = Path(path)
    legacy = path.with_suffix(".pkl")
    if not path.is_file():
        if legacy.is_file() and allow_pickle:
            model.load_replay_buffer(legacy)
            return True
        if legacy.is_file():
            raise ValueError(f"the replay buffer beside this checkpoint is the pickle {legacy}: {ALLOW_PICKLE_HINT}")
        return False
    buf = model.replay_buffer
    try:
        with np.load(path, allow_pickle=False) as z:
            arrays = {k: z[k] for k in z.files}
    except (OSError, ValueError, zipfile.BadZipFile, EOFError) as e:
        raise ValueError(f"{path} is not a replay buffer file ({type(e).__name__}: {e})") from None
    mine = _buffer_arrays(buf)
    for k, v in mine.items():
        if k not in arrays or arrays[k].shape != v.shape or arrays[k].dtype != v.dtype:
            got = arrays[k].shape if k in arrays else "nothing"
            raise ValueError(f"{path}: {k} is {got}, but the model's replay buffer holds {v.shape} {v.dtype}")
    for k in mine:
        setattr(buf, k, arrays[k])
    buf.pos, buf.full = int(arrays["pos"]), bool(arrays["full"])
    return True


def save_model(model, path: Path, *, env_kwargs: dict, replay_buffer: bool = False) -> Path:
    """Save ``model`` to ``path`` with its VecNormalize statistics, env arguments and step count inside the zip
    (``nss_gym.json``), written to a temporary name and renamed: the model and its statistics appear together,
    and a reader sees the old file or the whole new one. ``replay_buffer``: SAC's buffer too, beside it
    (written first, so that a checkpoint on disk has its buffer)."""
    path = Path(path)
    if replay_buffer:
        save_replay_buffer(model, replay_buffer_path(path))
    meta = {
        "format": META_FORMAT,
        "num_timesteps": int(model.num_timesteps),
        "env_kwargs": env_kwargs,
        "vecnormalize": vecnormalize_state(model.get_vec_normalize_env()),
        "replay_buffer": replay_buffer_path(path).name if replay_buffer else None,
    }
    raw = io.BytesIO()
    model.save(raw)
    write_model_zip(raw.getvalue(), path, meta)
    return path


def write_model_zip(zip_bytes: bytes, path: Path, meta: dict) -> Path:
    """An SB3 zip (its bytes) with ``meta`` as its ``nss_gym.json`` entry, written atomically to ``path``."""
    src = zipfile.ZipFile(io.BytesIO(zip_bytes))
    with atomic_path(path) as tmp, zipfile.ZipFile(tmp, "w", zipfile.ZIP_DEFLATED) as dst:
        for info in src.infolist():
            if info.filename != META:
                dst.writestr(info, src.read(info.filename))
        dst.writestr(META, json.dumps(meta, indent=1))
    return Path(path)


def load_agent(model_path: Path, venv=None, *, allow_pickle: bool = False):
    """Load a trained agent: (model, VecNormalize or None, run dict). ``venv`` defaults to one env of the run."""
    from nss_gym.envs import NSSSeatSB3VecEnv

    model_path = Path(model_path)
    algo = model_algo(model_path)
    run = read_run(model_path)
    if run["algo"] != algo:
        raise ValueError(f"{model_path} is a {algo.upper()} model but its {RUN_FILE} says {run['algo']!r}")
    if venv is None:
        venv = NSSSeatSB3VecEnv(1, **run.get("env_kwargs", {}))
    model = load_model(model_path, run)
    check_spaces(model, venv.observation_space, venv.action_space, str(model_path))
    normalize = run.get("normalize", True)
    vn = None
    if normalize is not False:
        vn = load_vecnormalize(model_path, venv, allow_pickle=allow_pickle, pickle_path=run.get("vecnormalize_pkl"))
    return model, vn, run


class TrainedPolicy(Policy):
    """A trained SB3 agent as a :class:`Policy`: observations normalised by its frozen VecNormalize
    statistics, the deterministic action mapped to a PLA pressure [Pa abs] as the env maps it.

    ``env_kwargs`` are the env arguments the agent was trained with (from ``run.yml``), updated with the run's
    ``deploy_env_kwargs`` (the guard, say); evaluation builds its env core with them, so the observation and
    the action mapping are the ones the agent knows, and the deployed rules apply.
    """

    def __init__(self, model_path: Path | str, name: str | None = None, *, allow_pickle: bool = False):
        self.path = Path(model_path)
        self.model, self.vecnorm, self.run = load_agent(self.path, allow_pickle=allow_pickle)
        self.name = name or str(self.path)
        self.env_kwargs = {**self.run.get("env_kwargs", {}), **(self.run.get("deploy_env_kwargs") or {})}
        self.core = None  # set by bind(): the env core whose action mapping turns actions into pressures
        self.actor = Actor(self.model)  # a recurrent agent's memory, emptied at every run's start (reset)

    def reset(self) -> None:
        self.actor.reset()

    def bind(self, core, row_ids=None) -> None:
        """Use ``core``'s action mapping (its per-plant optimum in residual mode) for the pressures. ``row_ids``
        (the plants' rows in a whole study, as :meth:`agents.PreviewMPC.bind` takes them) change nothing here."""
        self.core = core

    def act(self, obs: np.ndarray) -> np.ndarray:
        if self.core is None:
            raise RuntimeError("TrainedPolicy.act needs bind(core) first: the action mapping is the env's")
        obs = np.asarray(obs, dtype=np.float32)
        x = self.vecnorm.normalize_obs(obs) if self.vecnorm is not None else obs
        action = self.actor(x)
        return self.core.command_pa(np.clip(action, -1.0, 1.0))


#: the model of a train.py run folder that ``eval.py --policy FOLDER`` evaluates: the judged best, else the final,
#: else an exported agent's (``python -m agents.trained MODEL DEST``: the layout of agents/pretrained/<algo>/)
RUN_MODELS = ("best_model.zip", "final_model.zip", "model.zip")


def is_model_path(name: str) -> bool:
    """A shipped agent's name, a model zip, a train.py run folder or an rl-zoo3 run folder."""
    from . import zoo

    p = Path(name)
    return name in PRETRAINED or name.endswith(".zip") or (p / RUN_FILE).is_file() or zoo.run_folder(p) == p


def trained_policy(name: str, *, allow_pickle: bool = False) -> TrainedPolicy:
    """``sac-pretrained`` / ``ppo-pretrained`` (shipped in agents/pretrained/), a path to a model zip, a train.py
    run folder or an rl-zoo3 run folder (its ``best_model.zip``, else its final model)."""
    return TrainedPolicy(model_file(name), name=name, allow_pickle=allow_pickle)


def model_file(name: str) -> Path:
    """The model zip ``name`` stands for: a shipped agent's, the zip itself, or the one a train.py run folder
    (its ``best_model.zip``, else its final model), an exported agent's folder (its ``model.zip``) or an rl-zoo3
    run folder is evaluated by."""
    from . import zoo

    path = PRETRAINED.get(name, Path(name))
    if name in PRETRAINED and not path.is_file():
        raise ValueError(f"{name}: no shipped agent at {path}")
    if path.is_dir() and (path / RUN_FILE).is_file():  # a train.py run folder
        found = [path / m for m in RUN_MODELS if (path / m).is_file()]
        if not found:
            raise ValueError(f"{path} is a train.py run without a model: none of {RUN_MODELS}")
        return found[0]
    if path.is_dir():
        return zoo.model_in(path)
    return path


def export(model_path: Path, dest: Path, *, allow_pickle: bool = False, overwrite: bool = False) -> list[Path]:
    """Write a trained agent into ``dest`` as ``model.zip`` (the model's own bytes, with its VecNormalize
    statistics and env arguments inside, see :func:`save_model`) and ``run.yml``: the layout of
    ``agents/pretrained/<algo>/``. With ``allow_pickle`` it converts an older model whose statistics are a
    pickle beside it; the result loads without one. An agent already in ``dest`` is replaced only with
    ``overwrite``; ``dest`` must be a folder (or not exist yet). Both are checked before anything is read."""
    model_path, dest = Path(model_path), Path(dest)
    if dest.exists() and not dest.is_dir():
        raise ValueError(f"{dest} is a file: the destination is a folder, to hold model.zip and {RUN_FILE}")
    there = [dest / n for n in ("model.zip", RUN_FILE) if (dest / n).exists()]
    if there and not overwrite:
        raise ValueError(f"{' and '.join(map(str, there))} already exist: give --overwrite to replace them")
    model, vn, run = load_agent(model_path, allow_pickle=allow_pickle)  # refuse to export what would not load
    meta = {
        "format": META_FORMAT,
        "num_timesteps": int(model.num_timesteps),
        "env_kwargs": run.get("env_kwargs", {}),
        "vecnormalize": vecnormalize_state(vn),
        "replay_buffer": None,
    }
    run_file = find_run_file(model_path)
    if run_file is not None:
        run_text = run_file.read_bytes()
    else:  # an rl-zoo3 run: its config as a run.yml
        import yaml

        kept = json.loads(json.dumps({k: v for k, v in run.items() if k not in ("vecnormalize_pkl", "source")}))
        run_text = yaml.safe_dump(kept, sort_keys=False).encode()
    written = [write_model_zip(model_path.read_bytes(), dest / "model.zip", meta)]
    written.append(write_bytes(dest / RUN_FILE, run_text))
    load_agent(dest / "model.zip")  # the result loads with nothing unpickled
    return written


def main(argv=None) -> int:
    import argparse
    import sys

    ap = argparse.ArgumentParser(description="Ship a trained agent: python -m agents.trained MODEL.zip DEST_DIR")
    ap.add_argument("model", type=Path, help="a model zip of a train.py run (best_model.zip, say)")
    ap.add_argument("dest", type=Path, help="folder to write model.zip (statistics inside) and run.yml into")
    ap.add_argument(
        "--allow-pickle",
        action="store_true",
        help="read an older model's X_vecnormalize.pkl (a pickle runs code: only for files you trust)",
    )
    ap.add_argument("--overwrite", action="store_true", help="replace an agent already in DEST_DIR")
    args = ap.parse_args(argv)
    try:
        for p in export(args.model, args.dest, allow_pickle=args.allow_pickle, overwrite=args.overwrite):
            print(f"wrote {p}")
    except ValueError as e:
        print(f"agents.trained: error: {e}", file=sys.stderr)
        return 2
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
