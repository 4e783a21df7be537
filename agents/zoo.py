"""rl-baselines3-zoo as a client: the hyperparameter files both tools read, the evaluation env rl-zoo3 needs,
and rl-zoo3's run folders read by ``eval.py``.

**The files.** ``agents/hyperparams/ppo.yml`` and ``sac.yml`` are in rl-zoo3's format: the env id at the top,
under it the algorithm's arguments and rl-zoo3's own keys (``n_envs``, ``n_timesteps``, ``policy``,
``normalize``, ``env_kwargs``, ``policy_kwargs`` as its ``"dict(...)"`` string). What only ``train.py`` uses,
``deploy_env_kwargs`` and ``critic_state`` (:mod:`agents.critic_state`), sits under a top-level ``nss-gym:``
section keyed by env id, where rl-zoo3 does not look (so rl-zoo3 trains such a yml with a critic that reads the
observation alone). :func:`read_hyperparams` merges the two.

**The evaluation env.** rl-zoo3 2.x builds its evaluation env (``--eval-freq``, and the trials of
``-optimize``) from ``--eval-env-kwargs`` only, not from the yml's ``env_kwargs``; NSSSeat-v0's defaults then
give another observation (6 values, not the 7 of ``weighted_obs``) and another action mapping. So::

    python -m rl_zoo3.train --algo ppo --env NSSSeat-v0 --gym-packages nss_gym \\
        --conf-file agents/hyperparams/ppo.yml --eval-env-kwargs $(python -m agents.zoo eval-env-kwargs ppo)

passes the yml's ``env_kwargs`` with its ``deploy_env_kwargs`` and the judge's fixed plant (:data:`JUDGED_ON`),
as train.py's own held-out evaluation runs.

**Its runs.** rl-zoo3 writes ``LOG/ALGO/NSSSeat-v0_N/`` with ``NSSSeat-v0.zip`` (the final model),
``best_model.zip``, and ``NSSSeat-v0/`` holding ``config.yml`` (the hyperparameters) and ``vecnormalize.pkl``.
:func:`find_run` reads such a folder as a train.py run: the hyperparameters from ``config.yml`` (YAML with
rl-zoo3's ordered-mapping tag, read by a safe loader that knows that one tag), ``deploy_env_kwargs`` from the
``--conf-file`` it was trained with (else this package's yml). ``vecnormalize.pkl`` is a pickle, so it is read
only with ``--allow-pickle``.
"""

from __future__ import annotations

import sys
from pathlib import Path

from .conventions import ALGOS, ENV_ID, JUDGED_ON

HYPERPARAMS_DIR = Path(__file__).resolve().parent / "hyperparams"
#: the top-level section of a hyperparameter file that rl-zoo3 does not read: train.py's own keys, by env id
OWN_SECTION = "nss-gym"
#: the keys train.py reads from :data:`OWN_SECTION`
OWN_SECTION_KEYS = ("deploy_env_kwargs", "critic_state")
#: rl-zoo3's names in a run folder
ZOO_CONFIG = "config.yml"
ZOO_VECNORMALIZE = "vecnormalize.pkl"
ZOO_MODELS = ("best_model.zip", f"{ENV_ID}.zip")


def hyperparams_file(algo: str) -> Path:
    """The shipped hyperparameter file of ``algo`` ('ppo' or 'sac')."""
    if algo not in ALGOS:
        raise ValueError(f"algo must be one of {ALGOS}, got {algo!r}")
    return HYPERPARAMS_DIR / f"{algo}.yml"


def _yaml(path: Path):
    import yaml

    path = Path(path)
    if not path.is_file():
        raise ValueError(f"no hyperparameter file at {path}")
    try:
        return yaml.safe_load(path.read_text())
    except (OSError, UnicodeDecodeError, yaml.YAMLError) as e:
        first = " ".join(str(e).split())[:200] or type(e).__name__
        raise ValueError(f"{path} is not a readable YAML file ({first})") from None


def read_hyperparams(path: Path, env_id: str = ENV_ID, algo: str | None = None) -> dict:
    """The section of ``env_id`` in a hyperparameter file, with train.py's keys of its ``nss-gym`` section.

    rl-zoo3's format (the env id at the top); an older file keyed by algorithm first (``ppo: {NSSSeat-v0: ...}``)
    is read too when ``algo`` is given. ValueError naming the file for anything else."""
    doc = _yaml(path)
    if not isinstance(doc, dict):
        raise ValueError(f"{path} is not a mapping keyed by env id (rl-zoo3's hyperparameter format)")
    if isinstance(doc.get(env_id), dict):
        hp = dict(doc[env_id])
        own = doc.get(OWN_SECTION, {})
        own = own.get(env_id, {}) if isinstance(own, dict) else None
        if not isinstance(own, dict):
            raise ValueError(f"{path}: {OWN_SECTION}: {env_id}: must be a mapping")
        unknown = sorted(set(own) - set(OWN_SECTION_KEYS))
        if unknown:
            raise ValueError(f"{path}: {OWN_SECTION}: {env_id}: unknown keys {unknown}; valid: {OWN_SECTION_KEYS}")
        clash = sorted(set(own) & set(hp))
        if clash:
            raise ValueError(f"{path}: {clash} given both under {env_id}: and under {OWN_SECTION}: {env_id}:")
        return {**hp, **own}
    if algo is not None and isinstance(doc.get(algo), dict) and isinstance(doc[algo].get(env_id), dict):
        return dict(doc[algo][env_id])  # the layout before rl-zoo3's: algorithm, then env id
    raise ValueError(f"{path} has no section {env_id}: (rl-zoo3's format: the env id at the top)")


def eval_env_kwargs(path: Path) -> dict:
    """The evaluation env's arguments for a hyperparameter file: its ``env_kwargs`` updated with its
    ``deploy_env_kwargs`` and the judge's fixed plant, valve and sensors (:data:`JUDGED_ON`)."""
    hp = read_hyperparams(path)
    return {**(hp.get("env_kwargs") or {}), **(hp.get("deploy_env_kwargs") or {}), **JUDGED_ON}


def _literal(value, key: str) -> str:
    """``value`` as a Python literal with no spaces (rl-zoo3 reads each VALUE with eval)."""
    if isinstance(value, str):
        if any(c.isspace() for c in value):
            raise ValueError(f"{key}: {value!r} has a space, so it cannot be passed as one shell word")
        return repr(value)
    if isinstance(value, list | tuple):
        return "[" + ",".join(_literal(v, key) for v in value) + "]"
    if isinstance(value, dict):
        return "{" + ",".join(f"{_literal(k, key)}:{_literal(v, key)}" for k, v in value.items()) + "}"
    if value is None or isinstance(value, bool | int | float):
        return repr(value)
    raise ValueError(f"{key}: {value!r} is not a literal rl-zoo3 can read")


def store_dict_args(kwargs: dict) -> list[str]:
    """``kwargs`` as rl-zoo3's ``KEY:VALUE`` words, each VALUE a Python literal with no spaces, so that a shell's
    ``$(...)`` passes each word whole."""
    return [f"{key}:{_literal(value, key)}" for key, value in kwargs.items()]


def normalize_setting(value, where: str):
    """A ``normalize`` setting as a bool or a mapping: rl-zoo3 also writes it as a Python literal string
    (``"{'norm_obs': True, 'norm_reward': False}"``), read here without eval; ValueError if it is none."""
    if isinstance(value, str):
        import ast

        try:
            value = ast.literal_eval(value)
        except (ValueError, SyntaxError):
            raise ValueError(f"{where}: normalize {value!r} is not a literal") from None
    if not isinstance(value, bool | dict):
        raise ValueError(f"{where}: normalize must be true, false or a mapping of VecNormalize arguments")
    return value


def _zoo_loader():
    """A YAML SafeLoader that also reads rl-zoo3's ``!!python/object/apply:collections.OrderedDict`` (a list of
    key-value pairs) as a plain mapping; every other Python tag stays refused."""
    import yaml

    class Loader(yaml.SafeLoader):
        pass

    def ordered(loader, node):
        pairs = loader.construct_sequence(node.value[0], deep=True) if node.value else []
        if not all(isinstance(p, list) and len(p) == 2 and isinstance(p[0], str) for p in pairs):
            raise yaml.constructor.ConstructorError(None, None, "not key-value pairs", node.start_mark)
        return dict(pairs)

    Loader.add_constructor("tag:yaml.org,2002:python/object/apply:collections.OrderedDict", ordered)
    return Loader


def read_zoo_config(path: Path) -> dict:
    """rl-zoo3's ``config.yml`` (the hyperparameters of its run) as a mapping; ValueError if unreadable."""
    import yaml

    try:
        doc = yaml.load(Path(path).read_text(), Loader=_zoo_loader())  # a SafeLoader subclass
    except (OSError, UnicodeDecodeError, yaml.YAMLError) as e:
        first = " ".join(str(e).split())[:200] or type(e).__name__
        raise ValueError(f"{path} is not a readable rl-zoo3 config ({first})") from None
    if not isinstance(doc, dict):
        raise ValueError(f"{path} is not an rl-zoo3 config (a mapping of hyperparameters)")
    return doc


def run_folder(model_path: Path) -> Path | None:
    """The rl-zoo3 run folder ``model_path`` is (or holds a model of): the one with ``NSSSeat-v0/config.yml``."""
    p = Path(model_path)
    for d in (p, p.parent, p.parent.parent):  # the folder, a model in it, a checkpoint one folder down
        if (d / ENV_ID / ZOO_CONFIG).is_file():
            return d
    return None


def model_in(folder: Path) -> Path:
    """The model of an rl-zoo3 run folder eval.py evaluates: ``best_model.zip`` if there is one, else the final."""
    for name in ZOO_MODELS:
        if (Path(folder) / name).is_file():
            return Path(folder) / name
    raise ValueError(f"{folder} is an rl-zoo3 run without a model: none of {ZOO_MODELS}")


def deploy_source(folder: Path, algo: str) -> Path:
    """The hyperparameter file whose ``deploy_env_kwargs`` an rl-zoo3 run is evaluated with: the ``--conf-file``
    it was trained with (its ``args.yml``), if that is still there and in this format, else the shipped one."""
    args_file = Path(folder) / ENV_ID / "args.yml"
    if args_file.is_file():
        conf = read_zoo_config(args_file).get("conf_file")
        if isinstance(conf, str) and conf.endswith((".yml", ".yaml")) and Path(conf).is_file():
            try:
                read_hyperparams(Path(conf))
                return Path(conf)
            except ValueError:
                pass  # another env's file, or rl-zoo3's own: the shipped one says how this env is deployed
    return hyperparams_file(algo)


def find_run(model_path: Path) -> dict | None:
    """An rl-zoo3 run as the run dict of agents.trained (``algo``, ``env_id``, ``hyperparams``, ``env_kwargs``,
    ``deploy_env_kwargs``, ``normalize``, and ``vecnormalize_pkl``: where its statistics are); None if
    ``model_path`` is not in one."""
    folder = run_folder(model_path)
    if folder is None:
        return None
    config = read_zoo_config(folder / ENV_ID / ZOO_CONFIG)
    algo = folder.parent.name  # rl-zoo3's LOG/ALGO/ENV_N
    if algo not in ALGOS:
        raise ValueError(f"{folder} is an rl-zoo3 run of {algo!r}, not one of {ALGOS}")
    own = read_hyperparams(deploy_source(folder, algo))
    normalize = normalize_setting(config.get("normalize", False), str(folder))
    env_kwargs = config.get("env_kwargs") or {}
    if not isinstance(env_kwargs, dict):
        raise ValueError(f"{folder / ENV_ID / ZOO_CONFIG}: env_kwargs must be a mapping")
    return {
        "env_id": ENV_ID,
        "algo": algo,
        "hyperparams": config,
        "env_kwargs": env_kwargs,
        "deploy_env_kwargs": own.get("deploy_env_kwargs", {}),
        "normalize": normalize,
        "vecnormalize_pkl": str(folder / ENV_ID / ZOO_VECNORMALIZE),
        "source": f"rl-zoo3 run {folder}",
    }


def main(argv=None) -> int:
    import argparse

    ap = argparse.ArgumentParser(
        prog="python -m agents.zoo",
        description="rl-zoo3's --eval-env-kwargs for NSSSeat-v0: the yml's env arguments, deployed and judged",
    )
    sub = ap.add_subparsers(dest="command", required=True)
    e = sub.add_parser("eval-env-kwargs", help="print rl-zoo3's --eval-env-kwargs words for a hyperparameter file")
    e.add_argument("algo", choices=ALGOS, help="the shipped file of this algorithm (agents/hyperparams/ALGO.yml)")
    e.add_argument("--conf-file", type=Path, help="another hyperparameter file in rl-zoo3's format")
    args = ap.parse_args(argv)
    try:
        words = store_dict_args(eval_env_kwargs(args.conf_file or hyperparams_file(args.algo)))
    except ValueError as err:
        print(f"agents.zoo: error: {err}", file=sys.stderr)
        return 2
    print(" ".join(words))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
