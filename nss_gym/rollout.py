"""Run a policy through the environment's own core on the paper's grids (Tables 2-3).

This is how ``eval.py`` evaluates a policy: the very step the agents train on (valve lag, 50 Hz control,
streaming Wk filter), with each plant's scenario pinned by reset options so that its road is the one
:func:`nss_gym.study.run_road_study` makes for the same cell and seed.
"""

from __future__ import annotations

import numpy as np

from . import study
from .envs.core import EnvConfig, SeatCore
from .envs.scenarios import TABLE3_BUMP_AT_S, TABLE3_ROAD_CLASS
from .sim import PlantParams

BUMP_EPISODE_S = 6.0  #: the env's shortest episode; the bump is met at 0.5 s


def _drive(core: SeatCore, policy, options: list[dict], progress=None, rows=None) -> dict:
    """Reset plant i with ``options[i]``, run one episode under ``policy``; return per-sample traces. The plants
    are rows ``rows`` (default 0 ..) of the whole study (a part of a split one gets its rows' numbers)."""
    n = core.n
    rows = np.arange(n) if rows is None else np.asarray(rows, dtype=int)
    if hasattr(policy, "bind"):  # a trained agent maps its actions with the core's; the MPC numbers its generators
        policy.bind(core, rows)
    for i in range(n):
        # draws what the options leave open: nothing of the scenario, but the episode's sensor noise where the env
        # has it (a trained agent's env_kwargs keep sensor_noise), so a road's noise follows its row in the study
        core.rngs[i] = np.random.default_rng(int(rows[i]))
        core.reset_plants([i], options[i])
    policy.reset()
    core.record = True
    steps, m = core.cfg.max_episode_steps, core.cfg.samples_per_step
    acc = np.empty((n, steps * m))
    aw = np.empty((n, steps * m))
    zs = np.empty((n, steps))
    stop = np.zeros((n, steps), dtype=bool)
    pressure = np.empty((n, steps))
    obs = core.observe()
    for k in range(steps):
        cmd = np.asarray(policy.act(obs), dtype=float).reshape(n)
        if not np.all(np.isfinite(cmd)):
            raise ValueError(f"policy {policy.name!r} returned a non-finite pressure")
        obs, _, terminated, _, info = core.step(core.action_from_pressure(cmd))
        if terminated.any():
            raise RuntimeError(f"plants {np.flatnonzero(terminated)} failed under {policy.name!r}")
        acc[:, k * m : (k + 1) * m] = core.samples["seat_acc_m_s2"]
        aw[:, k * m : (k + 1) * m] = core.samples["aw_m_s2"]
        zs[:, k], stop[:, k], pressure[:, k] = info["zs_m"], info["end_stop"], info["pla_pressure_bar"]
        if progress is not None and (k + 1) % 50 == 0:
            progress(50 * m)
    core.record = False
    return {"seat_acc_m_s2": acc, "aw": aw, "zs_m": zs, "end_stop": stop, "pla_pressure_bar": pressure}


#: The env arguments a trained agent's run randomises over, which an evaluation fixes instead (the plant, the
#: valve and the episode are the study's; speeds and masses are pinned by each cell's options).
RANDOMISED_KWARGS = ("plant", "episode_s", "road_scale", "valve_jitter")


def env_config(
    params: PlantParams,
    episode_s: float,
    policy=None,
    road_scale: dict | None = None,
    valve_time_constant_s: float | None = None,
) -> EnvConfig:
    """The env the policy runs in: the defaults, or the arguments a trained agent knows (``policy.env_kwargs``),
    with the study's plant, roads and episode length, and the valve's nominal lag or ``valve_time_constant_s`` [s]."""
    kw = dict(getattr(policy, "env_kwargs", None) or {})
    for key in RANDOMISED_KWARGS:
        kw.pop(key, None)
    if valve_time_constant_s is not None:
        kw["valve_time_constant_s"] = valve_time_constant_s
    return EnvConfig(**{**kw, "episode_s": episode_s, "plant": params, "road_scale": road_scale})


def run_road_study(
    policy,
    cfg: study.StudyConfig,
    params: PlantParams,
    *,
    masses=study.MASSES_KG,
    progress=None,
    classes: str = "ABCD",
    speeds_kmh: dict | None = None,
    valve_time_constant_s: float | None = None,
    part: str | None = None,
    rows=None,
):
    """Table 2's cells for the policy's seat, through the env core. Returns the keys of :func:`study.run_road_study`.

    ``classes``, ``speeds_kmh`` (per class; default the study's) and ``valve_time_constant_s`` [s] run other
    cells than the paper's: the held-out conditions of ``eval.py``. ``part`` (a road class of ``classes``) runs
    only that class's cells, as rows of the whole study: the parts of a row-wise policy
    (``policy.row_wise``), joined by :func:`join_parts`, are the whole study bit for bit. ``rows`` (indices into
    the whole study's cells) runs only those cells, in that order, each as it runs in the whole."""
    speeds = {**cfg.speeds_kmh, **(speeds_kmh or {})}
    cells = study.road_grid(classes, masses, cfg.seeds)
    if part is not None:
        if part not in classes:
            raise ValueError(f"part must be one of the study's classes {classes!r}, got {part!r}")
        if rows is not None:
            raise ValueError("give part or rows, not both")
        rows = [i for i, cell in enumerate(cells) if cell[0] == part]
    if rows is not None:
        rows = list(rows)
        if not rows or not all(isinstance(r, int | np.integer) and 0 <= r < len(cells) for r in rows):
            raise ValueError(f"rows must be indices within [0, {len(cells) - 1}] of the study's cells, got {rows!r}")
        cells = [cells[r] for r in rows]
    options = [
        {
            "road_class": c,
            "speed_kmh": speeds[c],
            "mass_kg": float(m),
            "bump": False,
            "road_seed": (cfg.base_seed, "ABCDEFGH".index(c), s),
        }
        for c, m, s in cells
    ]
    core = SeatCore(len(cells), env_config(params, cfg.duration_s, policy, dict(cfg.road_scale), valve_time_constant_s))
    out = _drive(core, policy, options, progress, rows)
    fs = params.fs_hz
    k0_step = round(cfg.discard_s * core.cfg.control_hz)
    stop = out["end_stop"][:, k0_step:]
    # one sample longer in the direct study (T + 1 samples); the metrics skip the same start-up stretch
    return {
        "class": np.array([c for c, _, _ in cells]),
        "mass_kg": np.array([float(m) for _, m, _ in cells]),
        "seed": np.array([s for _, _, s in cells]),
        "nss": np.ones(len(cells), dtype=bool),
        "rms": study.rms_after(out["aw"], fs, cfg.discard_s),
        "end_stop_hits": study.contact_onsets(stop),
        "max_travel_m": np.max(np.abs(out["zs_m"][:, k0_step:]), axis=1),
        "aw": out["aw"],
        "out": {
            "seat_acc_m_s2": out["seat_acc_m_s2"],
            "t_s": np.arange(out["aw"].shape[1]) / fs,
            "pla_pressure_bar": out["pla_pressure_bar"],
        },
    }


def join_parts(parts: list[dict]) -> dict:
    """The parts of a split :func:`run_road_study` (in the order of its classes) as the whole study's result:
    every per-plant array joined along the plants, the time axis taken from the first."""
    out = {}
    for key, v in parts[0].items():
        if key == "out":
            out["out"] = {k: tr if k == "t_s" else np.concatenate([p["out"][k] for p in parts]) for k, tr in v.items()}
        else:
            out[key] = np.concatenate([p[key] for p in parts])
    return out


def run_bump_study(policy, cfg: study.StudyConfig, params: PlantParams, *, masses=study.MASSES_KG, progress=None):
    """Table 3's cells for the policy's seat, through the env core: a flat road and the Eq 17 bump at 0.5 s."""
    if cfg.bump_form != "literal":
        raise ValueError("the env's bump is Eq 17 read literally (the calibrated default)")
    rows = [(v, m) for v in study.BUMP_SPEEDS_KMH for m in masses]
    options = [
        {
            "speed_kmh": v,
            "mass_kg": float(m),
            "flat_road": True,
            "bump_at_s": TABLE3_BUMP_AT_S,
            "road_class": TABLE3_ROAD_CLASS,
        }
        for v, m in rows
    ]
    core = SeatCore(len(rows), env_config(params, max(BUMP_EPISODE_S, cfg.bump_duration_s), policy))
    out = _drive(core, policy, options, progress)
    n_keep = round(cfg.bump_duration_s * params.fs_hz) + 1
    acc = out["seat_acc_m_s2"][:, :n_keep]
    stop = out["end_stop"]
    return {
        "speed_kmh": np.array([v for v, _ in rows]),
        "mass_kg": np.array([float(m) for _, m in rows]),
        "nss": np.ones(len(rows), dtype=bool),
        "peak": np.max(np.abs(acc), axis=1),
        "end_stop_hits": study.contact_onsets(stop),
        "out": {"seat_acc_m_s2": acc, "t_s": np.arange(acc.shape[1]) / params.fs_hz},
    }


__all__ = ["join_parts", "run_bump_study", "run_road_study"]
