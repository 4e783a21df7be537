# The search space of `python sweep.py --algo ppo`, in the hyperparameter files' own format: the env id at the
# top, under it hyperparameters of ppo.yml (or of the --hyperparams-file given). A value is either fixed (as in
# ppo.yml: it replaces that file's value in every trial) or one of these distributions, which Optuna's sampler
# (TPE, through Ray Tune) draws from:
#   {uniform: [LOW, HIGH]}      a float in [LOW, HIGH]
#   {loguniform: [LOW, HIGH]}   a float, uniform in log, 0 < LOW < HIGH
#   {randint: [LOW, HIGH]}      a whole number in [LOW, HIGH] (both ends in)
#   {choice: [A, B, ...]}       one of the values (numbers, strings such as "lin_2e-4" or a policy_kwargs string)
# Every hyperparameter not named here keeps ppo.yml's value.
NSSSeat-v0:
  learning_rate: {loguniform: [5.0e-5, 1.0e-3]}
  gamma: {uniform: [0.8, 0.99]}
  n_epochs: {choice: [5, 10]}
  ent_coef: {loguniform: [1.0e-8, 1.0e-2]}
