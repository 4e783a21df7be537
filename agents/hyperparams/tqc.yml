# TQC (sb3-contrib: SAC with a distribution of returns, its top quantiles dropped): its hyperparameters for NSSSeat-v0,
# in rl-zoo3's own format, read unchanged by train.py and by rl-zoo3
#   python train.py --algo tqc
#   python -m rl_zoo3.train --algo tqc --env NSSSeat-v0 --gym-packages nss_gym --conf-file agents/hyperparams/tqc.yml
# The env id's section is what rl-zoo3 reads: the algorithm's constructor arguments, plus n_envs, n_timesteps,
# policy, normalize, env_kwargs (NSSSeat-v0's arguments, see help(nss_gym.envs.NSSSeatEnv)) and policy_kwargs
# (rl-zoo3's "dict(...)" string; train.py reads it without eval: literals and nn.<Activation> only).
# learning_rate / clip_range "lin_X": linear decay from X to 0. Override from the command line with
# --hyperparams key:value (both tools).
#
# Why these env arguments (each measured on the held-out Table 2 cells, see docs/training.md):
#   action_mode residual      a = 0 is the paper's optimum: the agent starts at the baseline, not at 1 bar
#   reward_baseline passive   a passive twin on the same road: the reward is what the pressure changed
#   reward_per_road           every road class weighs alike (class D has 25x the Wk power of class A)
#   end_stop/travel/peak penalties, bumps in half the episodes: the requirements besides comfort (no more
#     end-stop contact, no higher bump peaks); peak_penalty charges the episode peak's excess over the passive
#     twin's once per episode
#   the unknowns (a controller for a real seat must work on the real seat): every member of the plausible-plant
#     ensemble (plant: ensemble), the valve's lag within +-50 % of its 50 ms, speeds within +-20 % of each
#     class's, masses 50-110 kg (beyond the 60-90 kg grid) and noisy sensors.
# Chosen: sac.yml's settings but the discount (0.99, ppo.yml's: a 2 s horizon) and sac.yml's learner
# (16 envs, 2 gradient steps every env step: one per eight transitions; at 8, one per two, a 12k-step TQC run
# here went at 170 env steps/s, 1.6 h for 1M); rl-zoo3's TQC defaults otherwise (2 critics of 25 quantiles, 2
# dropped per net).
# Measured: a one-seed pilot did not learn this plant (the held-out judge +3.29 % at 0.25M steps, worse than
# passive-optimum; docs/training.md).
NSSSeat-v0:
  n_envs: 16
  n_timesteps: 1000000
  policy: MlpPolicy
  normalize: {norm_obs: true, norm_reward: true}
  env_kwargs:
    action_mode: residual
    weighted_obs: true
    reward_per_road: true
    reward_baseline: passive
    end_stop_penalty: 30.0
    travel_penalty: 30.0
    travel_soft_limit_mm: 25.0
    peak_penalty: 30.0
    bump_probability: 0.5
    mass_range_kg: [50.0, 110.0]
    plant: ensemble
    valve_jitter: 0.5
    speed_jitter: 0.2
    sensor_noise: true
  learning_rate: 3.0e-4
  buffer_size: 1000000
  batch_size: 256
  gamma: 0.99
  tau: 0.01
  train_freq: 1
  gradient_steps: 2
  learning_starts: 5000
  ent_coef: auto
  top_quantiles_to_drop_per_net: 2
  policy_kwargs: "dict(net_arch=[128, 128], log_std_init=-2.0, n_critics=2, n_quantiles=25)"

# Read by train.py alone (rl-zoo3 reads only the env id's section): what changes when the agent is judged and
# deployed, as in ppo.yml before its end stops were learned: the guard's travel rule on, its shock rule off, the
# training-only penalties off. With rl-zoo3, pass the same as --eval-env-kwargs $(python -m agents.zoo
# eval-env-kwargs tqc).
nss-gym:
  NSSSeat-v0:
    deploy_env_kwargs: {guard: true, guard_shock: false, travel_penalty: 0.0, peak_penalty: 0.0}
