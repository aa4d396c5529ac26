# The DDPG baseline on FWMAV-v0 with its DDPG settings tuned (rl-zoo3's Optuna integration, docs/tuning.md):
# ddpg_bootstrap.yml with the best trial's values. The experiments' tuned-DDPG study (cases 1 and 2 of
# `sb3-twinning reproduce`) uses these settings for the DDPG baseline and for RT's model-free branch.
# Shipped as package data: sb3_twinning.hyperparams.default_path("ddpg_tuned").
#   python -m sb3_twinning.zoo train --algo ddpg_bootstrap --env FWMAV-v0 -conf hyperparams/ddpg_tuned.yml
#
# The study (2026-12-15, 2 processes sharing one sqlite storage on a 2-core machine, 18.5 min):
#   python -m sb3_twinning.zoo train --algo ddpg_bootstrap --env FWMAV-v0 -optimize --n-trials 20 \
#       --storage sqlite:///tune.db --study-name ddpg-fwmav --n-evaluations 5 --eval-episodes 1 \
#       --no-optim-plots --num-threads 1                                    (run twice, side by side)
# Budget: 26 finished trials (20 complete, 6 pruned by the median pruner; 4 more interrupted when the
# study was stopped) x 1 seed (rl-zoo3 seeds no trial) x 250 episodes (5 GP bootstrap + 245 learned),
# 5 deterministic evaluation episodes each. Objective: the last evaluation's reward. TPE sampler (random
# for the first 10 trials). Best: trial 18, -6.51 (the shipped settings are not a trial; the 20 complete
# trials ranged from -25.6 to -6.51, the top five within 0.4 of each other).
FWMAV-v0:
  n_timesteps: 7350                 # (N_ep - N_e) x N_c
  policy: 'MlpPolicy'
  policy_kwargs: "dict(net_arch=dict(pi=[], qf=[256, 256]), n_critics=1)"  # not tuned: the paper's network
  n_bootstrap_episodes: 5           # N_e, not tuned
  learning_rate: !!float 8.408783086379182e-4     # tuned (paper default 1e-3)
  buffer_size: 2000                 # N_R, not tuned
  learning_starts: 0
  batch_size: 64                    # tuned (128)
  tau: 0.046984365015630684         # tuned (0.01)
  gamma: 0.9192742727591443         # tuned (0.99)
  train_freq: [1, "episode"]
  gradient_steps: 75                # tuned (30): n_a = n_q per episode
  noise_type: 'ornstein-uhlenbeck'  # tuned (normal)
  noise_std: 0.21382229712478235    # tuned (0.1)
