# The DDPG baseline on FWMAV-v0 with its DDPG settings tuned (rl-zoo3's Optuna integration, docs/tuning.md):
# ddpg_bootstrap.yml with the values of trial 23 of the study 'ddpg-fwmav-2'. The experiments' tuned-DDPG
# study (cases 1 and 2 of `sb3-twinning reproduce`) uses these settings for the DDPG baseline and for RT's
# model-free branch. Shipped as package data: sb3_twinning.hyperparams.default_path("ddpg_tuned").
#   python -m sb3_twinning.zoo train --algo ddpg_bootstrap --env FWMAV-v0 -conf hyperparams/ddpg_tuned.yml
#
# The study (docs/results/tuning/tune.db; 2 processes sharing the sqlite storage on a 2-core machine, 9 min):
#   python -m sb3_twinning.zoo train --algo ddpg_bootstrap --env FWMAV-v0 -optimize --n-trials 20 \
#       --max-total-trials 26 --storage sqlite:///docs/results/tuning/tune.db --study-name ddpg-fwmav-2 \
#       --n-evaluations 5 --eval-episodes 1 --no-optim-plots --num-threads 1       (run twice, side by side)
# Budget: 26 finished trials (19 complete, 7 pruned by the median pruner) x 1 unseeded run x 250 episodes
# (5 GP bootstrap + 245 learned), 5 deterministic evaluations of 1 episode. Objective: the last evaluation.
# Picked by re-validation (`sb3-twinning revalidate --study-name ddpg-fwmav-2 --algo ddpg_bootstrap --top 3
# --seeds 5`; docs/results/tuning/revalidate-ddpg-fwmav-2.md): the top 3 trials trained again on seeds
# 1000-1004, which the study never saw, final reward (mean of the last 10 episodes) mean +- std over seeds:
#   trial 24 (study value -6.24): -7.62 +- 0.36;  trial 23 (-6.31): -7.17 +- 0.15, picked;
#   trial 22 (-6.98): -7.92 +- 0.41.
FWMAV-v0:
  n_timesteps: 7350                 # (N_ep - N_e) x N_c
  policy: 'MlpPolicy'
  policy_kwargs: "dict(net_arch=dict(pi=[], qf=[256, 256]), n_critics=1)"  # not tuned: the paper's network
  n_bootstrap_episodes: 5           # N_e, not tuned
  learning_rate: !!float 0.006852898789043731 # tuned (paper default 1e-3)
  buffer_size: 2000                 # N_R, not tuned
  learning_starts: 0
  batch_size: 32                    # tuned (128)
  tau: 0.001707749164487503         # tuned (0.01)
  gamma: 0.9913250939044632         # tuned (0.99)
  train_freq: [1, "episode"]
  gradient_steps: 58                # tuned (30): n_a = n_q per episode
  noise_type: 'normal'              # tuned (normal)
  noise_std: 0.4554704249183341     # tuned (0.1)
