# RTSAC (rl-zoo3 format): RT with SAC as the model-free branch (sb3_twinning/rtsac/rtsac.py). The
# model-based actor is a second SAC actor whose deterministic action tanh(mu) the twin optimises; the live
# actor samples as SAC does (no extra action noise). Shipped as package data:
# sb3_twinning.hyperparams.default_path("rtsac").
#   python -m sb3_twinning.zoo train --algo rtsac --env Pendulum-v1 -conf hyperparams/rtsac.yml

# FWMAV-v0: rtddpg.yml's RT settings (Table 1) with SAC's update and two critics.
FWMAV-v0:
  n_timesteps: 7500                 # N_ep = 250 episodes x N_c = 30 cycles
  policy: 'RTPolicy'
  # --- SAC ---
  policy_kwargs: "dict(net_arch=dict(pi=[], qf=[256, 256]), n_critics=2)"  # eq. (6) mean, SAC's two critics
  learning_rate: !!float 1e-3
  buffer_size: 2000                 # N_R, FIFO
  learning_starts: 0
  batch_size: 128
  tau: 0.01
  gamma: 0.99
  train_freq: [1, "episode"]
  gradient_steps: 30                # n_a = n_q
  ent_coef: 'auto'
  # --- RT ---
  mode: 'rt'
  twin_start: 'offline'             # paper case 1's twin
  n_bootstrap_episodes: 5
  assimilation_size: 5
  assimilation_strategy: 'max_variance'
  n_twin_iterations: 50
  n_mb_iterations: 30

# Pendulum-v1: the generic defaults (docs/any-env.md) with rl-zoo3's tuned SAC learning rate (1e-3) and
# SB3's SAC networks (256 x 256 critics) for the model-free branch, a 64 x 64 actor (both actors), one update
# per env step, and the fitted reward in the twin.
Pendulum-v1:
  n_timesteps: 20000
  policy: 'RTPolicy'
  policy_kwargs: "dict(net_arch=dict(pi=[64, 64], qf=[256, 256]), n_critics=2)"
  learning_rate: !!float 1e-3
  buffer_size: 1000000
  learning_starts: 0
  batch_size: 256
  gamma: 0.99
  tau: 0.005
  train_freq: [1, "episode"]
  gradient_steps: -1                # one update per env step of the episode
  ent_coef: 'auto'
  n_bootstrap_episodes: 5
  assimilation_size: 5
  n_twin_iterations: 50
  n_mb_iterations: 30
  twin_kwargs:
    clipped: [2]                    # Pendulum-v1 clips θ̇ at ±8: those windows are not the ODE's
