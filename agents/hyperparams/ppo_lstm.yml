# RecurrentPPO (sb3-contrib; rl-zoo3's ppo_lstm): its hyperparameters for NSSSeat-v0,
# in rl-zoo3's own format, read unchanged by train.py and by rl-zoo3
#   python train.py --algo ppo_lstm
#   python -m rl_zoo3.train --algo ppo_lstm --env NSSSeat-v0 --gym-packages nss_gym --conf-file agents/hyperparams/ppo_lstm.yml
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
# RecurrentPPO is PPO with an LSTM before the actor's and the critic's layers: the agent with a memory of every
# past observation of the episode (the MPC it is measured against knows the plant's whole state; one instant of
# the sensors does not). Chosen: ppo.yml's env arguments and its hyperparameters as they were then (rate,
# exploration noise, gamma, 1M steps), so that the memory is the one change; 1,024-sample batches (80 gradient
# steps a rollout against ppo.yml's 320 then: each runs the LSTM over its sequences); the LSTM of 64 cells (sb3-contrib's default
# 256 is for image features).
# Measured (benchmarks/ablation.py row ppo_lstm-yml, docs/training.md): held-out judge IQM -14.16 % over 3 seeds
# against ppo.yml's -16.64 %, seed base 2020 IQM -16.23 % against -18.88 %, in 18-22 min a run: the memory did not
# help at 1M steps, and ppo.yml stayed the documented agent.
NSSSeat-v0:
  n_envs: 32
  n_timesteps: 1000000
  policy: MlpLstmPolicy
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
  n_steps: 256
  batch_size: 1024
  n_epochs: 10
  gamma: 0.99
  gae_lambda: 0.95
  learning_rate: lin_6e-4
  clip_range: 0.2
  ent_coef: 0.0
  max_grad_norm: 0.5
  policy_kwargs: "dict(net_arch=[64, 64], lstm_hidden_size=64, log_std_init=-0.5, activation_fn=nn.Tanh)"

# Read by train.py alone (rl-zoo3 reads only the env id's section): what changes when the agent is judged and
# deployed. train.py's held-out evaluation, eval.py and the shipped agents run with env_kwargs updated by
# deploy_env_kwargs: the guard's travel rule on (it keeps end-stop contacts at or below the passive seat's;
# training with the guard on learned far slower, -6 % against -19 % at 1.6M steps) and the training-only
# penalties off. Its shock rule is off (guard_shock: false): the policy keeps its own bump peaks below the
# passive seat's (the peak penalty's work), and the rule, which took over 16-19 % of class D's steps, cost
# comfort (docs/training.md). With rl-zoo3, pass the same as --eval-env-kwargs $(python -m agents.zoo
# eval-env-kwargs ppo).
nss-gym:
  NSSSeat-v0:
    deploy_env_kwargs: {guard: true, guard_shock: false, travel_penalty: 0.0, peak_penalty: 0.0}
