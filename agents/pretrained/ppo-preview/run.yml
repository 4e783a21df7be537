env_id: NSSSeat-v0
algo: ppo
seed: 0
n_envs: 512
total_timesteps: 6000000
env_kwargs:
  action_mode: residual
  weighted_obs: true
  reward_per_road: true
  reward_baseline: passive
  penalty_baseline: passive
  end_stop_penalty: 60.0
  travel_penalty: 60.0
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
  preview_s: 0.1
  preview_points: 5
  preview_noise_m: 0.0005
  residual_range_bar: 4.0
deploy_env_kwargs:
  guard: false
  guard_shock: false
  travel_penalty: 0.0
  peak_penalty: 0.0
normalize:
  norm_obs: true
  norm_reward: true
hyperparams:
  n_envs: 512
  n_timesteps: 6000000
  policy: MlpPolicy
  normalize:
    norm_obs: true
    norm_reward: true
  env_kwargs:
    action_mode: residual
    weighted_obs: true
    reward_per_road: true
    reward_baseline: passive
    penalty_baseline: passive
    end_stop_penalty: 60.0
    travel_penalty: 60.0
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
    preview_s: 0.1
    preview_points: 5
    preview_noise_m: 0.0005
    residual_range_bar: 4.0
  n_steps: 32
  batch_size: 4096
  n_epochs: 3
  gamma: 0.99
  gae_lambda: 0.95
  learning_rate: lin_1.5e-3
  clip_range: 0.2
  ent_coef: 0.0
  max_grad_norm: 0.5
  policy_kwargs: dict(net_arch=[32, 32], log_std_init=-0.5, activation_fn=nn.Tanh)
  deploy_env_kwargs:
    guard: false
    guard_shock: false
    travel_penalty: 0.0
    peak_penalty: 0.0
init_from: null
validation:
  seed: 8608
  episode_s: 20.0
  passive_return: -1.8549191276744848e-05
freqs:
  eval_freq: 50000
  checkpoint_freq: 100000
versions:
  stable_baselines3: 2.9.2
  sb3_contrib: 2.9.2
  torch: 2.13.0+cpu
result:
  steps: 6012928
  steps_this_segment: 6012928
  wall_s: 158.5
  steps_per_s: 37934.4
  interrupted: false
  saved: final_model.zip
  passive_return: -1.8549191276744848e-05
  best_return: 401.0644226074219
  best_at_steps: 3029504
  judged_change_pct: -20.15
  best_model_judged_change_pct: -22.4
