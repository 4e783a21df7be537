env_id: NSSSeat-v0
algo: ppo
seed: 0
n_envs: 32
total_timesteps: 4000000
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
  n_envs: 32
  n_timesteps: 4000000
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
  n_steps: 256
  batch_size: 2048
  n_epochs: 5
  gamma: 0.9
  gae_lambda: 0.95
  learning_rate: lin_2e-4
  clip_range: 0.2
  ent_coef: 0.0
  max_grad_norm: 0.5
  policy_kwargs:
    net_arch:
    - 64
    - 64
    log_std_init: -1.5
    activation_fn: tanh
validation:
  seed: 8608
  episode_s: 20.0
  passive_return: -7.874992589189006
versions:
  stable_baselines3: 2.9.2
  torch: 2.13.0+cpu
result:
  steps: 4005888
  wall_s: 540.7
  steps_per_s: 7409.0
  interrupted: false
  saved: runs/ppo/final_model.zip
  passive_return: -7.874992589189006
  best_return: 357.7626953125
  best_at_steps: 1949376
shipped_from: runs/ppo/best_model.zip (python train.py --algo ppo --out runs/ppo),
  best at 1,949,376 steps
