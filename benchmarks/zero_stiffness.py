"""Why the zero-stiffness baseline rides worse than the paper's fixed optimum pressure: its pressures and the
seat's travel beside passive-optimum's, on the same roads, and the ride at zero-stiffness's mean pressure held.

    python benchmarks/zero_stiffness.py

Prints, per road class at its Table 2 speed (75 kg, 3 roads x 30 s, the first 5 s left out): the Wk rms seat
acceleration [m/s^2], the mean PLA command and its sd over time [bar abs], the mean |z_s| [mm] and the control
steps (of 50 Hz) with the seat on an end stop, for zero-stiffness, passive-optimum and a constant pressure
at zero-stiffness's mean.
"""

from __future__ import annotations

import argparse

import numpy as np

from agents import get_policy
from nss_gym.envs.core import CLASS_SPEEDS_KMH, EnvConfig, SeatCore
from nss_gym.params import BAR

ROADS, EPISODE_S, DISCARD_S, MASS_KG = 3, 30.0, 5.0, 75.0


def ride(road_class: str, command) -> dict:
    """One episode per road of ``road_class`` with ``command(obs) -> pressure [Pa abs]``, through the env core."""
    core = SeatCore(ROADS, EnvConfig(episode_s=EPISODE_S))
    for i in range(ROADS):
        core.rngs[i] = np.random.default_rng(i)
        core.reset_plants([i], {"road_class": road_class, "speed_kmh": CLASS_SPEEDS_KMH[road_class],
                                "mass_kg": MASS_KG, "bump": False, "road_seed": 500 + i})  # fmt: skip
    obs, k0 = core.observe(), round(DISCARD_S * core.cfg.control_hz)
    sq, hits, p, zs = np.zeros(ROADS), np.zeros(ROADS, dtype=int), [], []
    for k in range(core.cfg.max_episode_steps):
        command_pa = command(obs)
        obs, _, _, _, info = core.step(core.action_from_pressure(command_pa))
        if k >= k0:
            sq += info["aw_rms_step_m_s2"] ** 2
            hits += info["end_stop"]
            p.append(command_pa)
            zs.append(obs[:, 0])
    p = np.array(p) / BAR
    return {
        "aw_rms_m_s2": float(np.sqrt(sq / (core.cfg.max_episode_steps - k0)).mean()),
        "mean_p_bar": float(p.mean()),
        "p_sd_bar": float(p.std(axis=0).mean()),
        "mean_abs_zs_mm": float(np.abs(np.array(zs)).mean()),
        "end_stop_steps": int(hits.sum()),
    }


def main(argv=None) -> int:
    from nss_gym.sim import PlantParams

    argparse.ArgumentParser(description=__doc__.split("\n")[0]).parse_args(argv)  # --help; no other argument

    iso = PlantParams().isolator
    zero_k, passive = get_policy("zero-stiffness", iso), get_policy("passive-optimum", iso)
    print(f"{'road':>4} {'policy':>26} {'Wk rms':>7} {'mean P':>7} {'P sd':>5} {'|z_s|':>6} {'stops':>5}")
    for c in "ABCD":
        zk = ride(c, zero_k.act)
        rows = [("zero-stiffness", zk), ("passive-optimum", ride(c, passive.act))]
        rows.append(
            (f"held at {zk['mean_p_bar']:.2f} bar", ride(c, lambda o, p=zk["mean_p_bar"]: np.full(len(o), p * BAR)))
        )
        for name, r in rows:
            print(
                f"{c:>4} {name:>26} {r['aw_rms_m_s2']:7.3f} {r['mean_p_bar']:7.2f} {r['p_sd_bar']:5.2f} "
                f"{r['mean_abs_zs_mm']:6.1f} {r['end_stop_steps']:5d}"
            )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
