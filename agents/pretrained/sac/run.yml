env_id: NSSSeat-v0
algo: sac
seed: 0
n_envs: 16
total_timesteps: 2000000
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
  - 55.0
  - 95.0
deploy_env_kwargs:
  guard: true
  travel_penalty: 0.0
  peak_penalty: 0.0
normalize:
  norm_obs: true
  norm_reward: true
hyperparams:
  n_envs: 16
  n_timesteps: 2000000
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
    - 55.0
    - 95.0
  deploy_env_kwargs:
    guard: true
    travel_penalty: 0.0
    peak_penalty: 0.0
  learning_rate: 0.0003
  buffer_size: 1000000
  batch_size: 256
  gamma: 0.9
  tau: 0.01
  train_freq: 1
  gradient_steps: 2
  learning_starts: 5000
  ent_coef: auto
  policy_kwargs:
    net_arch:
    - 128
    - 128
    log_std_init: -2.0
validation:
  seed: 8608
  episode_s: 20.0
  passive_return: -7.874992589189006
versions:
  stable_baselines3: 2.9.2
  torch: 2.13.0+cpu
result:
  steps: 2000000
  wall_s: 1986.3
  steps_per_s: 1006.9
  interrupted: false
  saved: runs/sac/final_model.zip
  passive_return: -7.874992589189006
  best_return: 255.5980224609375
  best_at_steps: 1700000
shipped_from: runs/sac/best_model.zip (python train.py --algo sac --out runs/sac),
  best at 1,700,000 steps
