"""Does any option the env accepts make the plant fail? (The basis of ``core.MAX_SPEED_KMH``.)

Every road class at its speed cap (``MAX_SPEED_KMH``), the lightest, a mid and the heaviest passenger, with and
without the bump, 4 road seeds, 60 s, under four pressure policies: the passive optimum, the PLA vented
(action -1), at its highest (+1), and random bang-bang at 50 Hz. A plant "fails" when its state is no longer
finite or an observation leaves its bounds (the env's ``terminated``). Prints, per class, the failures and the
seat's peak acceleration against the observation bound; ``--factor X`` runs X times the caps (at most
200 km/h; reset() refuses these, so the plants are started on them directly), to show the margin. Takes about
2 min on 2 cores.

    python benchmarks/option_limits.py [--factor 1.5]
"""

from __future__ import annotations

import argparse
import itertools

import numpy as np

from nss_gym.envs.core import MAX_SPEED_KMH, OBS_HIGH, EnvConfig, SeatCore

POLICIES = ("passive", "vented", "highest", "bang-bang")


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--factor", type=float, default=1.0, help="times the speed caps, >= 1 (at most 200 km/h)")
    ap.add_argument("--episode-s", type=float, default=60.0)
    args = ap.parse_args(argv)
    factor = args.factor
    if not factor >= 1.0:
        ap.error(f"--factor must be >= 1, got {factor}")
    try:
        cfg = EnvConfig(episode_s=args.episode_s, road_classes="ABCDEFGH")
    except ValueError as e:
        ap.error(f"--episode-s: {e}")
    lo, hi = cfg.plant.isolator.mass_range_kg
    combos = list(itertools.product("ABCDEFGH", (lo, 75.0, hi), (False, True), range(4), POLICIES))
    core = SeatCore(len(combos), cfg)
    for i, (c, m, bump, s, _) in enumerate(combos):
        core.rngs[i] = np.random.default_rng(s)
        v = min(200.0, factor * MAX_SPEED_KMH[c])
        opts = {"road_class": c, "speed_kmh": v, "mass_kg": float(m), "road_seed": 100 + s, "bump": bump}
        if factor > 1.0:  # past what reset() accepts: start the plant on the drawn scenario directly
            sc = core.draw_scenario(core.rngs[i], opts)
            core._start(i, sc, core.road_stream(sc))
            core._started(np.array([i]))
        else:
            core.reset_plants([i], opts)
    pol = np.array([POLICIES.index(x[4]) for x in combos])
    rng = np.random.default_rng(0)
    failed = np.zeros(len(combos), bool)
    peak = np.zeros(len(combos))
    for _ in range(cfg.max_episode_steps):
        a = core.action_from_pressure(core.p_opt)[:, 0]
        a[pol == 1], a[pol == 2] = -1.0, 1.0
        a[pol == 3] = rng.choice([-1.0, 1.0], size=int((pol == 3).sum()))
        obs, _, term, _, _ = core.step(a[:, None], active=~failed)
        failed |= term
        peak = np.maximum(peak, np.abs(obs[:, 2]))
    print(f"speeds: {factor:g} x MAX_SPEED_KMH; {args.episode_s:g} s; masses {lo:g}/75/{hi:g} kg; bump off/on; 4 seeds")
    print(f"class  km/h  failed  peak seat acc [m/s^2] (bound {OBS_HIGH[2]:g})")
    for c in "ABCDEFGH":
        sel = np.array([x[0] == c for x in combos])
        v = min(200.0, factor * MAX_SPEED_KMH[c])
        print(f"{c:>5}  {v:4.0f}  {int(failed[sel].sum()):3d}/{int(sel.sum())}  {peak[sel].max():8.1f}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
