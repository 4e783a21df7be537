# Hyperparameters of train.py, in rl-zoo3's layout: one section per algorithm (rl-zoo3 keeps one file per
# algorithm, hyperparams/<algo>.yml), each keyed by env id. Besides the algorithm's own constructor arguments:
#   n_envs, n_timesteps, policy, normalize (true/false or VecNormalize's keyword arguments),
#   policy_kwargs (a mapping; activation_fn by name: relu, tanh, elu, leaky_relu),
#   env_kwargs (NSSSeat-v0's arguments, see help(nss_gym.envs.NSSSeatEnv)).
# Anything here is overridden from the command line: train.py --hyperparams learning_rate:1e-4 n_envs:8
ppo:
  NSSSeat-v0:
    n_envs: 32
    n_timesteps: 6000000
    policy: MlpPolicy
    normalize: {norm_obs: true, norm_reward: true}
    env_kwargs: {action_mode: residual, weighted_obs: true}
    n_steps: 256
    batch_size: 2048
    n_epochs: 10
    gamma: 0.98
    gae_lambda: 0.95
    learning_rate: 3.0e-4
    clip_range: 0.2
    ent_coef: 0.0
    max_grad_norm: 0.5
    policy_kwargs: {net_arch: [64, 64], log_std_init: -1.5, activation_fn: tanh}
sac:
  NSSSeat-v0:
    n_envs: 16
    n_timesteps: 500000
    policy: MlpPolicy
    normalize: {norm_obs: true, norm_reward: true}
    env_kwargs: {action_mode: residual, weighted_obs: true}
    learning_rate: 3.0e-4
    buffer_size: 500000
    batch_size: 256
    gamma: 0.98
    tau: 0.01
    train_freq: 1
    gradient_steps: 2
    learning_starts: 5000
    ent_coef: auto
    policy_kwargs: {net_arch: [128, 128], log_std_init: -2.0}
