# RTDDPG on FWMAV-v0 with RT's own settings tuned (rl-zoo3's Optuna integration, docs/tuning.md): rtddpg.yml
# (case 1's RT: the offline M3 twin of the nominal drone) with the values of trial 16 of the study
# 'rtddpg-fwmav', which sampled DDPG's settings of the model-free branch and RT's own: the model-based
# options, n_G, n_mb, the twin's two ADAM rates and the referee's thresholds (sb3_twinning.algorithms
# RT_SEARCH_SPACE; the model_based_*, referee_* and twin_* keys are sb3_twinning.tuning's). The experiments'
# tuned-RT study (cases 1 and 2 of `sb3-twinning reproduce`) uses these settings.
# Shipped as package data: sb3_twinning.hyperparams.default_path("rtddpg_tuned").
#   python -m sb3_twinning.zoo train --algo rtddpg --env FWMAV-v0 -conf hyperparams/rtddpg_tuned.yml
#
# The study (docs/results/tuning/tune.db), the DDPG baseline's engine, protocol and budget:
#   python -m sb3_twinning.zoo train --algo rtddpg --env FWMAV-v0 -optimize --n-trials 20 \
#       --max-total-trials 26 --storage sqlite:///docs/results/tuning/tune.db --study-name rtddpg-fwmav \
#       --n-evaluations 5 --eval-episodes 1 --no-optim-plots --num-threads 1       (run twice, side by side)
# Budget: 26 finished trials (21 complete, 5 pruned) x 1 unseeded run x 250 episodes, 5 deterministic
# evaluations of 1 episode; 8 min. Objective: the last evaluation.
# Picked by re-validation (`sb3-twinning revalidate --study-name rtddpg-fwmav --algo rtddpg --top 3
# --seeds 5`; docs/results/tuning/revalidate-rtddpg-fwmav.md): the top 3 trials trained again on seeds
# 1000-1004, final reward mean +- std over seeds:
#   trial 25 (study value -5.86): -9.98 +- 2.51;  trial 8 (-5.87): -7.04 +- 0.32;
#   trial 16 (-5.88): -6.42 +- 0.38, picked (the DDPG pick, trial 23 of 'ddpg-fwmav-2': -7.17 +- 0.15).
FWMAV-v0:
  n_timesteps: 7500                 # N_ep = 250 episodes x N_c = 30 cycles
  policy: 'RTPolicy'
  # --- DDPG of the model-free branch ---
  policy_kwargs: "dict(net_arch=dict(pi=[], qf=[256, 256]), n_critics=1)"  # not tuned: the paper's network
  learning_rate: !!float 0.000627417030567888 # tuned (paper default 1e-3)
  buffer_size: 2000                 # N_R, not tuned
  learning_starts: 0
  batch_size: 512                   # tuned (128)
  tau: 0.021071701518099988         # tuned (0.01)
  gamma: 0.989735712639093          # tuned (0.99)
  train_freq: [1, "episode"]
  gradient_steps: 1                 # tuned (30): n_a = n_q per episode
  noise_type: 'normal'              # tuned (normal)
  noise_std: 0.1562416306026976     # tuned (0.1)
  # --- RT ---
  mode: 'rt'
  twin_start: 'offline_nominal'     # case 1's twin: M3 calibrated offline on the nominal drone
  n_bootstrap_episodes: 5           # N_e, not tuned
  assimilation_size: 5              # N_e, not tuned
  assimilation_strategy: 'max_variance' # eq. (7), not tuned
  n_twin_iterations: 29             # tuned (n_G = 50)
  n_mb_iterations: 8                # tuned (n_mb = 30)
  twin_lr: 0.0013261868477540853    # tuned (0.02): the twin fit's ADAM rate
  twin_policy_lr: 0.03359787511579126 # tuned (0.02): the model-based policy's ADAM rate
  model_based_terminal_value: true  # tuned (false): the critic's value at the horizon
  model_based_starts: 'replay'      # tuned ('twin'): start states from the replay buffer
  model_based_referee_starts: 'twin' # tuned (the paper's 'twin')
  model_based_guard: false          # tuned (the paper's false)
  referee_t_j: 1.343349910739583    # tuned (T_J = 1.0)
  referee_t_ji: 0.902942678628792   # tuned (T_Ji = 0.8)
  referee_t_w: 0.022765371079781438 # tuned (T_w = 0.05)
