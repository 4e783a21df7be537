"""What a run of this project is, for the modules that read runs (:mod:`agents.trained`, :mod:`agents.zoo`):
the env it trains on, the algorithms, and what its judge fixes. A module of constants, importing nothing, so
that the two readers need not import each other."""

ENV_ID = "NSSSeat-v0"
#: The algorithms train.py, eval.py and the loader know, by rl-zoo3's names (its ``--algo``), each with its
#: (package, class): SB3's PPO and SAC, sb3-contrib's TQC, CrossQ and RecurrentPPO (``ppo_lstm``: PPO with an LSTM,
#: the agent with a memory).
ALGO_CLASSES = {
    "ppo": ("stable_baselines3", "PPO"),
    "sac": ("stable_baselines3", "SAC"),
    "tqc": ("sb3_contrib", "TQC"),
    "crossq": ("sb3_contrib", "CrossQ"),
    "ppo_lstm": ("sb3_contrib", "RecurrentPPO"),
}
ALGOS = tuple(ALGO_CLASSES)
#: the algorithms with an agent shipped in agents/pretrained/ (``eval.py --policy ALGO-pretrained``)
SHIPPED = ("ppo", "sac")
#: What a run's judge (train.py's held-out EvalCallback and heldout.csv, rl-zoo3's evaluations through
#: ``python -m agents.zoo eval-env-kwargs``) fixes whatever the training randomises: the nominal plant, the
#: nominal valve, clean sensors (the look-ahead's too), so that every evaluation of a run is on the same plants and
#: its figures compare.
JUDGED_ON = {"plant": "nominal", "valve_jitter": 0.0, "sensor_noise": False, "preview_noise_m": 0.0}
