env_id: NSSSeat-v0
algo: sac
seed: 1
n_envs: 16
total_timesteps: 600000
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
deploy_env_kwargs:
  guard: false
  guard_shock: false
  travel_penalty: 0.0
  peak_penalty: 0.0
normalize:
  norm_obs: true
  norm_reward: true
hyperparams:
  n_envs: 16
  n_timesteps: 600000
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
  learning_rate: 0.0003
  buffer_size: 1000000
  batch_size: 256
  gamma: 0.99
  n_steps: 10
  tau: 0.01
  train_freq: 1
  gradient_steps: 2
  learning_starts: 5000
  ent_coef: auto
  policy_kwargs: dict(net_arch=[128, 128], log_std_init=-1.0)
  deploy_env_kwargs:
    guard: false
    guard_shock: false
    travel_penalty: 0.0
    peak_penalty: 0.0
init_from: null
validation:
  seed: 8608
  episode_s: 20.0
  passive_return: -1.8549178658816987e-05
freqs:
  eval_freq: 50000
  checkpoint_freq: 100000
versions:
  stable_baselines3: 2.9.2
  sb3_contrib: 2.9.2
  torch: 2.13.0+cpu
result:
  steps: 600000
  steps_this_segment: 600000
  wall_s: 744.5
  steps_per_s: 805.9
  interrupted: false
  saved: final_model.zip
  passive_return: -1.8549178658816987e-05
  best_return: 288.4402160644531
  best_at_steps: 300000
  judged_change_pct: -13.77
  best_model_judged_change_pct: -15.18
