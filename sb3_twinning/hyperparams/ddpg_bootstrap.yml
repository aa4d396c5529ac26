# The paper's DDPG baseline on FWMAV-v0 (rl-zoo3 format): plain DDPG that starts from the N_e GP bootstrap
# episodes, as RTDDPG does (sb3_twinning.common.baseline.BootstrappedDDPG), with the DDPG settings of
# rtddpg.yml. The bootstrap episodes are played when the model is built, so n_timesteps is the rest of
# N_ep = 250 episodes: (250 - 5) x 30 cycles.
# Shipped as package data: sb3_twinning.hyperparams.default_path("ddpg_bootstrap").
#   python -m sb3_twinning.zoo train --algo ddpg_bootstrap --env FWMAV-v0
#   python -m sb3_twinning.zoo train --algo ddpg_bootstrap --env FWMAV-v0 -optimize --n-trials 40 \
#       --storage sqlite:///tune.db --study-name ddpg-fwmav --no-optim-plots      (docs/tuning.md)
FWMAV-v0:
  n_timesteps: 7350                 # (N_ep - N_e) x N_c
  policy: 'MlpPolicy'
  policy_kwargs: "dict(net_arch=dict(pi=[], qf=[256, 256]), n_critics=1)"  # eq. (6) actor, 2x256 ReLU critic
  n_bootstrap_episodes: 5           # N_e
  learning_rate: !!float 1e-3
  buffer_size: 2000
  learning_starts: 0
  batch_size: 128
  tau: 0.01
  gamma: 0.99
  train_freq: [1, "episode"]
  gradient_steps: 30
  noise_type: 'normal'
  noise_std: 0.1
