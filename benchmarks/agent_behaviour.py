"""What a trained agent does on train.py's held-out roads: how often its correction to the optimum pressure has
the sign of -(seat acceleration x travel) (the law that cancels the seat acceleration with the NSS force,
which is proportional to z_s * P), how large it is, and how often the guard overrides it. Per road class.

    python benchmarks/agent_behaviour.py                 # the shipped agent
    python benchmarks/agent_behaviour.py runs/ppo/best_model.zip
"""

from __future__ import annotations

import argparse

import numpy as np

from agents import training as train
from agents.trained import trained_policy
from nss_gym.params import BAR


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("model", nargs="?", default="ppo-pretrained", help="a model zip, run folder or shipped agent")
    args = ap.parse_args(argv)
    try:
        pol = trained_policy(args.model)
    except ValueError as e:
        ap.error(" ".join(str(e).split()))
    core, scen = train.validation_core(pol.env_kwargs, 20.0)
    pol.bind(core)
    obs = train.restart(core, scen)
    agree, size, guard = [], [], []
    k0 = train.HeldOutComfort.discard_steps(core)
    for k in range(core.cfg.max_episode_steps):
        p = pol.act(obs)
        correction = (p - core.p_opt) / BAR
        if k >= k0:
            agree.append(np.sign(correction) == -np.sign(obs[:, 2] * obs[:, 0]))
            size.append(np.abs(correction))
        obs, _, _, _, info = core.step(core.action_from_pressure(p))
        if k >= k0:
            guard.append(info["guard_active"])
    agree, size, guard = np.array(agree), np.array(size), np.array(guard)
    classes = [sc["road_class"] for sc in scen]
    print(f"{pol.name} on the held-out roads (after {train.HeldOutComfort.DISCARD_S:g} s)")
    print("class  sign as -(acc*z)  mean |P - P_opt| [bar]  guard active")
    for c in sorted(set(classes)):
        sel = np.array([x == c for x in classes])
        print(f"{c:>5}  {agree[:, sel].mean():16.2f}  {size[:, sel].mean():22.2f}  {guard[:, sel].mean():12.3f}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
