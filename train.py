"""Train a PPO or SAC agent on NSSSeat-v0 (stable-baselines3), over the batched core with no subprocesses.

    python train.py --algo ppo --out runs/ppo            # agents/hyperparams/ppo.yml; sac likewise
    python train.py --help                               # the options; docs/training.md

The command line of :mod:`agents.training`, where the training lives (``agents.training.main(argv)``, or
``train(parse_args(argv))`` for its summary, from Python).
"""

import sys

from agents.training import main

if __name__ == "__main__":
    sys.exit(main())
