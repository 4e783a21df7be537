env_id: NSSSeat-v0
algo: ppo
seed: 1
n_envs: 32
total_timesteps: 1000000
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
  mass_range_kg:
  - 50.0
  - 110.0
  plant: ensemble
  valve_jitter: 0.5
  speed_jitter: 0.2
  sensor_noise: true
deploy_env_kwargs:
  guard: true
  travel_penalty: 0.0
  peak_penalty: 0.0
  guard_shock: false
normalize:
  norm_obs: true
  norm_reward: true
hyperparams:
  n_envs: 32
  n_timesteps: 1000000
  policy: MlpPolicy
  normalize:
    norm_obs: true
    norm_reward: true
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
    mass_range_kg:
    - 50.0
    - 110.0
    plant: ensemble
    valve_jitter: 0.5
    speed_jitter: 0.2
    sensor_noise: true
  n_steps: 256
  batch_size: 256
  n_epochs: 10
  gamma: 0.99
  gae_lambda: 0.95
  learning_rate: lin_6e-4
  clip_range: 0.2
  ent_coef: 0.0
  max_grad_norm: 0.5
  policy_kwargs: dict(net_arch=[64, 64], log_std_init=-0.5, activation_fn=nn.Tanh)
  deploy_env_kwargs:
    guard: true
    travel_penalty: 0.0
    peak_penalty: 0.0
    guard_shock: false
init_from: null
validation:
  seed: 8608
  episode_s: 20.0
  passive_return: -4.750018549202629
freqs:
  eval_freq: 50000
  checkpoint_freq: 100000
versions:
  stable_baselines3: 2.9.2
  torch: 2.13.0+cpu
result:
  steps: 1007616
  steps_this_segment: 1007616
  wall_s: 564.5
  steps_per_s: 1785.1
  interrupted: false
  saved: final_model.zip
  passive_return: -4.750018549202629
  best_return: 314.8240051269531
  best_at_steps: 949696
