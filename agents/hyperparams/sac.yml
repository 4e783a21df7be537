# SAC's hyperparameters for NSSSeat-v0, in rl-zoo3's own format: read unchanged by train.py and by rl-zoo3
#   python train.py --algo sac
#   python -m rl_zoo3.train --algo sac --env NSSSeat-v0 --gym-packages nss_gym --conf-file agents/hyperparams/sac.yml
# The env id's section is what rl-zoo3 reads: the algorithm's constructor arguments, plus n_envs, n_timesteps,
# policy, normalize, env_kwargs (NSSSeat-v0's arguments, see help(nss_gym.envs.NSSSeatEnv)) and policy_kwargs
# (rl-zoo3's "dict(...)" string; train.py reads it without eval: literals and nn.<Activation> only).
# learning_rate / clip_range "lin_X": linear decay from X to 0. Override from the command line with
# --hyperparams key:value (both tools).
#
# Why these env arguments (each measured on the held-out Table 2 cells, see docs/training.md):
#   action_mode residual      a = 0 is the paper's optimum: the agent starts at the baseline, not at 1 bar
#   reward_baseline passive   a passive twin on the same road: the reward is what the pressure changed
#   penalty_baseline passive  the end-stop and soft-travel penalties charged against the twin's too (as ppo.yml):
#     only the contacts the pressure adds or avoids weigh in the return; the judge ended at -14.26, -13.77,
#     -11.82 % over 3 seeds against -9.54, -10.57, -9.39 % without it, base 2020 -14.51, -15.72, -13.97 %
#     against -12.74, -11.31, -12.18 % (docs/training.md)
#   reward_per_road           every road class weighs alike (class D has 25x the Wk power of class A)
#   end_stop/travel/peak penalties (60 on end-stop contact and soft travel, as ppo.yml: the end stops learned,
#     deployed with no guard), bumps in half the episodes: the requirements besides comfort (no more end-stop
#     contact, no higher bump peaks); peak_penalty charges the episode peak's excess over the passive twin's once
#     per episode
#   the unknowns (a controller for a real seat must work on the real seat): every member of the plausible-plant
#     ensemble (plant: ensemble), the valve's lag within +-50 % of its 50 ms, speeds within +-20 % of each
#     class's, masses 50-110 kg (beyond the 60-90 kg grid) and noisy sensors.
NSSSeat-v0:
  n_envs: 16
  n_timesteps: 600000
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
  # Why these (docs/training.md, from scratch): n_steps 10 (SB3's n-step returns: each target sums 10 rewards,
  # 0.2 s, before it leans on the critic) with gamma 0.99 (a 2 s horizon, as ppo.yml), the penalties of 60 and a
  # wider first exploration (log_std_init -1.0: std 0.37) took the held-out judge to -10 % within 0.2-0.4M steps
  # (best -10.8..-12.0 %, 3 seeds), where sac.yml before (gamma 0.9, 1-step targets, penalties 30, log_std_init
  # -2.0) reached -5.5 % at 2M.
  # One-seed pilots, stopped early: a window of past observations (history_steps 4) went the wrong way (+0.2,
  # +20.7, +1.3 % at 0.05-0.15M, against -0.8, -4.5, -4.8 % without); 64 envs, 1,024-sample batches, 4 gradient
  # steps and 6e-4 were no better (-1.4, -2.5, +5.7, -5.5 % at 0.05-0.20M, against -0.8, -4.5, -4.8, -1.9 %).
  learning_rate: 3.0e-4
  buffer_size: 1000000
  batch_size: 256
  gamma: 0.99
  n_steps: 10
  tau: 0.01
  train_freq: 1
  gradient_steps: 2
  learning_starts: 5000
  ent_coef: auto
  policy_kwargs: "dict(net_arch=[128, 128], log_std_init=-1.0)"

# Read by train.py alone (rl-zoo3 reads only the env id's section): what changes when the agent is judged and
# deployed. train.py's held-out evaluation, eval.py and the shipped agents run with env_kwargs updated by
# deploy_env_kwargs: the training-only penalties off, and no guard (guard: false): as with ppo.yml, the end-stop
# and soft-travel penalties of 60 teach the policy its own end stops (docs/training.md gives every seed with and
# without the guard's travel rule, eval.py --guard).
# With rl-zoo3, pass the same as --eval-env-kwargs $(python -m agents.zoo eval-env-kwargs sac).
nss-gym:
  NSSSeat-v0:
    deploy_env_kwargs: {guard: false, guard_shock: false, travel_penalty: 0.0, peak_penalty: 0.0}
