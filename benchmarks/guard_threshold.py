"""Where the guard's shock rule should trip: the cabin-floor acceleration under the seat on rough roads and
over the Eq 17 bump, with the passive seat (what ``guard_shock_m_s2`` is chosen from).

    python benchmarks/guard_threshold.py

Prints, per road, the peak floor acceleration, the share of 50 Hz control steps above each threshold (the share
of the time a shock rule at that threshold would take the command from the agent) and, for the bump, when the
floor first passes each threshold after the front wheels meet it.
"""

from __future__ import annotations

import argparse

import numpy as np

from nss_gym.envs.core import EnvConfig, SeatCore

THRESHOLDS_M_S2 = (2.0, 3.0, 4.0, 5.0)
BUMP_AT_S = 2.0


def main(argv=None) -> None:
    argparse.ArgumentParser(description=__doc__.split("\n")[0]).parse_args(argv)  # --help; no other argument
    cfg = EnvConfig(action_mode="residual", episode_s=20.0)
    rows = [
        {"road_class": c, "speed_kmh": v, "mass_kg": 75.0, "bump": False, "road_seed": (5, "ABCD".index(c), s)}
        for c, v in (("C", 90.0), ("D", 70.0))
        for s in range(3)
    ]
    rows += [
        {"road_class": "A", "speed_kmh": v, "mass_kg": 75.0, "flat_road": True, "bump_at_s": BUMP_AT_S}
        for v in (30.0, 40.0, 50.0)
    ]
    core = SeatCore(len(rows), cfg)
    for i, o in enumerate(rows):
        core.rngs[i] = np.random.default_rng(i)
        core.reset_plants([i], o)
    floor = []
    for _ in range(cfg.max_episode_steps):
        obs, *_ = core.step(np.zeros((len(rows), 1)))  # a = 0: the passive optimum
        floor.append(np.abs(obs[:, 3]))
    floor = np.array(floor)
    head = " ".join(f"{'>' + format(t, 'g'):>7}" for t in THRESHOLDS_M_S2)
    print(f"{'road':>24} {'peak m/s^2':>10} {head}   (share of control steps; bump: delay after it is met [ms])")
    for i, o in enumerate(rows):
        f = floor[:, i]
        name = (
            f"bump {o['speed_kmh']:.0f} km/h"
            if o.get("flat_road")
            else f"{o['road_class']} {o['speed_kmh']:.0f} km/h #{i % 3}"
        )
        if o.get("flat_road"):
            cells = [
                f"{1e3 * (np.argmax(f > t) / cfg.control_hz - BUMP_AT_S):7.0f}" if f.max() > t else f"{'never':>7}"
                for t in THRESHOLDS_M_S2
            ]
        else:
            cells = [f"{np.mean(f > t):7.3f}" for t in THRESHOLDS_M_S2]
        print(f"{name:>24} {f.max():10.2f} {' '.join(cells)}")


if __name__ == "__main__":
    main()
