# PPO with the road look-ahead sensor (issue: a road look-ahead sensor): ppo.yml's hyperparameters and env
# arguments, a look-ahead of 0.1 s (preview_s), 5 points, with 0.5 mm of sensor noise (preview_noise_m), and the
# residual action's range +-4 bar about the optimum (residual_range_bar), not ppo.yml's +-2.
#   python train.py --algo ppo --hyperparams-file agents/hyperparams/ppo_preview.yml --out runs/ppo-preview
# Why 0.1 s: the preview MPC gains -24.49 % with 0.1 s of look-ahead against -18.35 % with none (docs/bound.md),
# the largest step of its gains; 5 points, one every 20 ms (the control period). Why 0.5 mm: chosen, the order of
# a laser road profiler's height resolution, under class A's change of elevation over the points (1.1-2.4 mm
# std at 120 km/h, measured with this env). Why +-4 bar: that MPC commands beyond +-2 bar at about 40 % of its
# steps and, confined to +-2 bar, gains 2.2 points less on its roads (+-4 bar: all of it); with the look-ahead,
# +-4 bar trained a seed-base-2020 IQM of -22.59 % over 3 seeds against -20.59 % at +-2 bar, and without it
# -19.40 % against ppo.yml's -20.34 % (ablation row narrow-e3-512-r4, docs/training.md), so ppo.yml keeps +-2.
# Everything else, and why: ppo.yml.
NSSSeat-v0:
  n_envs: 512
  n_timesteps: 6000000
  policy: MlpPolicy
  normalize: {norm_obs: true, norm_reward: true}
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
    mass_range_kg: [50.0, 110.0]
    plant: ensemble
    valve_jitter: 0.5
    speed_jitter: 0.2
    sensor_noise: true
    preview_s: 0.1
    preview_points: 5
    preview_noise_m: 0.0005
    residual_range_bar: 4.0
  # Why these (benchmarks/ablation.py, from scratch, docs/training.md): a faster rate and a wider exploration
  # noise (std 0.61, log_std_init -0.5) each learned faster; a narrower noise (0.08), gSDE, a window of past
  # observations (history_steps 4 or 10) and an LSTM (ppo_lstm.yml, RecurrentPPO) did not. 512 envs of 32-step
  # rollouts (16,384 samples a rollout), 3 epochs of 4,096-sample batches (12 gradient steps a rollout) on two
  # layers of 32 at lin_1.5e-3, 6M steps (ablation row narrow-e3-512): the learner costs less than the env does
  # (bench.py section 8: ratio 0.62 against 0.33 for the 128 envs x 64 steps, 5 epochs of 2,048 on [64, 64]
  # before, row fast-stops60-noguard-pb, 3M steps), and over 3 seeds each it gained more on seed base 2020
  # (IQM -20.34 against -19.51 %) and kept more bump peaks below passive's (2 seeds of 3 against 1), in 3.7 min a
  # run against 2.9-3.4.
  # gamma 0.99 (a 2 s horizon, the period of the Wk band's 0.5 Hz edge; 0.9's was 0.2 s): on these
  # hyperparameters the held-out judge gave -16.3, -17.3, -14.3 % over 3 seeds against 0.97's -16.6, -14.7,
  # -15.2 % and 0.9's -15.4, -12.9, -10.9 %; on seed base 2020 seeds 0 and 1 gave -18.5 and -19.2 % against
  # 0.97's -17.9 and -18.8 %.
  n_steps: 32
  batch_size: 4096
  n_epochs: 3
  gamma: 0.99
  gae_lambda: 0.95
  learning_rate: lin_1.5e-3
  clip_range: 0.2
  ent_coef: 0.0
  max_grad_norm: 0.5
  policy_kwargs: "dict(net_arch=[32, 32], log_std_init=-0.5, activation_fn=nn.Tanh)"

# Read by train.py alone (rl-zoo3 reads only the env id's section): what changes when the agent is judged and
# deployed. train.py's held-out evaluation, eval.py and the shipped agents run with env_kwargs updated by
# deploy_env_kwargs: the training-only penalties off, and no guard (guard: false). With end-stop and
# soft-travel penalties of 60 the policy keeps its own end-stop contacts at or below the passive seat's and its
# bump peaks below them (ablation rows *-stops60-noguard, docs/training.md). The guard stays available
# (eval.py --guard: its travel rule alone, guard_shock being false here), and docs/training.md gives the agent
# with and without it. With rl-zoo3, pass the same as --eval-env-kwargs $(python -m agents.zoo eval-env-kwargs
# ppo).
nss-gym:
  NSSSeat-v0:
    deploy_env_kwargs: {guard: false, guard_shock: false, travel_penalty: 0.0, peak_penalty: 0.0}
