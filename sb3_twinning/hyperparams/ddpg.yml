# Stand-alone DDPG baseline on FWMAV-v0 (rl-zoo3 format), the same DDPG settings as rtddpg.yml.
# Shipped as package data: sb3_twinning.hyperparams.default_path("ddpg").
#   python -m sb3_twinning.zoo train --algo ddpg --env FWMAV-v0 -conf hyperparams/ddpg.yml
# rl-zoo3 builds plain DDPG, without the N_e GP bootstrap episodes; the paper's comparison (bootstrap
# included) is sb3_twinning.rtddpg.make_ddpg_baseline(env, seed) followed by learn(7350).
FWMAV-v0:
  n_timesteps: 7500                 # N_ep = 250 episodes x N_c = 30 cycles
  policy: 'MlpPolicy'
  policy_kwargs: "dict(net_arch=dict(pi=[], qf=[256, 256]), n_critics=1)"  # eq. (6) actor, 2x256 ReLU critic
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
