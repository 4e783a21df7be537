# Hyperparameters of train.py, in rl-zoo3's layout: one section per algorithm (rl-zoo3 keeps one file per
# algorithm, hyperparams/<algo>.yml), each keyed by env id. Besides the algorithm's own constructor arguments:
#   n_envs, n_timesteps, policy, normalize (true/false or VecNormalize's keyword arguments),
#   policy_kwargs (a mapping; activation_fn by name: relu, tanh, elu, leaky_relu),
#   env_kwargs (NSSSeat-v0's arguments for training, see help(nss_gym.envs.NSSSeatEnv)),
#   deploy_env_kwargs (what changes when the agent is evaluated and deployed: the held-out EvalCallback,
#     eval.py and the shipped agent run with env_kwargs updated by these).
# learning_rate / clip_range "lin_X": linear decay from X to 0 (rl-zoo3's notation).
# Anything here is overridden from the command line: train.py --hyperparams learning_rate:1e-4 n_envs:8
#
# Why these env arguments (each measured on the held-out Table 2 cells, see README "Training"):
#   action_mode residual      a = 0 is the paper's optimum: the agent starts at the baseline, not at 1 bar
#   reward_baseline passive   a passive twin on the same road: the reward is what the pressure changed
#   reward_per_road           every road class weighs alike (class D has 25x the Wk power of class A)
#   end_stop/travel/peak penalties, bumps in half the episodes: the requirements besides comfort (no more
#     end-stop contact, no higher bump peaks); peak_penalty charges the episode peak's excess over the passive
#     twin's (charged on every step's peak instead, it outweighed the comfort gain on road A 18-fold)
#   the unknowns (a controller for a real seat must work on the real seat): every member of the plausible-plant
#     ensemble (plant: ensemble), the valve's lag within +-50 % of its 50 ms, speeds within +-20 % of each
#     class's, masses 50-110 kg (beyond the 60-90 kg grid) and noisy sensors. The held-out judge of a run
#     (best_model.zip, heldout.csv) is on the nominal plant and valve with clean sensors (train.JUDGED_ON).
#   guard (deployed only)     the rule that keeps end-stop contacts and bump peaks at or below the passive
#     seat's; training with it on learned far slower (-6 % against -19 % at 1.6M steps)
ppo:
  NSSSeat-v0:
    n_envs: 32
    n_timesteps: 4000000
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
    deploy_env_kwargs: {guard: true, travel_penalty: 0.0, peak_penalty: 0.0}
    n_steps: 256
    batch_size: 2048
    n_epochs: 5
    gamma: 0.9
    gae_lambda: 0.95
    learning_rate: lin_2e-4
    clip_range: 0.2
    ent_coef: 0.0
    max_grad_norm: 0.5
    policy_kwargs: {net_arch: [64, 64], log_std_init: -1.5, activation_fn: tanh}
sac:
  NSSSeat-v0:
    n_envs: 16
    n_timesteps: 2000000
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
    deploy_env_kwargs: {guard: true, travel_penalty: 0.0, peak_penalty: 0.0}
    learning_rate: 3.0e-4
    buffer_size: 1000000
    batch_size: 256
    gamma: 0.9
    tau: 0.01
    train_freq: 1
    gradient_steps: 2
    learning_starts: 5000
    ent_coef: auto
    policy_kwargs: {net_arch: [128, 128], log_std_init: -2.0}
