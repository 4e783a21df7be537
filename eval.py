"""Reproduce the paper's Tables 2 and 3 with a PLA-pressure policy, beside the paper's own numbers.

    python eval.py --policy passive-optimum            # the paper's NSS seat vs the conventional seat
    python eval.py --help                              # the options; docs/eval.md

The command line of :mod:`nss_gym.evaluation`, where the evaluation lives (``nss_gym.evaluation.main(argv)``
from Python).
"""

import sys

from nss_gym.evaluation import main

if __name__ == "__main__":
    sys.exit(main())
