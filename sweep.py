"""Seeds x hyperparameters for train.py's training, on Ray Tune (the [cluster] extra: pip install -e ".[cluster]").

    python sweep.py --algo ppo --samples 8 --seeds 3 --timesteps 200000  # a local Ray started here
    python sweep.py --help                                                # the options; docs/cluster.md

The command line of :mod:`agents.sweeping`, where the sweep lives (``agents.sweeping.main(argv)`` from Python).
"""

import sys

from agents.sweeping import main

if __name__ == "__main__":
    sys.exit(main())
