# The search space of `python sweep.py --algo sac`, in the hyperparameter files' own format (see ppo_search.yml
# for the distributions). Every hyperparameter not named here keeps sac.yml's value.
NSSSeat-v0:
  learning_rate: {loguniform: [1.0e-4, 1.0e-3]}
  gamma: {uniform: [0.8, 0.99]}
  tau: {loguniform: [0.002, 0.05]}
  batch_size: {choice: [128, 256, 512]}
