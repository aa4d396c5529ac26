# RTTD3 on FWMAV-v0 (rl-zoo3 format): rtddpg.yml with TD3 as the model-free branch (policy_delay 2,
# target policy noise 0.2 clipped at 0.5, two critics: sb3_twinning/common/defaults.py TD3_KWARGS).
# Shipped as package data: sb3_twinning.hyperparams.default_path("rttd3").
#   python -m sb3_twinning.zoo train --algo rttd3 --env FWMAV-v0 -conf hyperparams/rttd3.yml
FWMAV-v0:
  n_timesteps: 7500                 # N_ep = 250 episodes x N_c = 30 cycles
  policy: 'RTPolicy'
  # --- TD3 ---
  policy_kwargs: "dict(net_arch=dict(pi=[], qf=[256, 256]), n_critics=2)"  # eq. (6) actor, TD3's two critics
  learning_rate: !!float 1e-3       # chosen (SB3 default), actor and critic
  buffer_size: 2000                 # N_R, FIFO
  learning_starts: 0                # TD3 updates start after episode N_e + 1 (RTTD3 gates them)
  batch_size: 128                   # chosen
  tau: 0.01                         # zeta, chosen
  gamma: 0.99                       # chosen
  train_freq: [1, "episode"]
  gradient_steps: 30                # n_a = n_q
  noise_type: 'normal'
  noise_std: 0.1                    # chosen, on the scaled action in [-1, 1]
  # --- RT ---
  mode: 'rt'                        # or 'model_based'
  twin_start: 'offline'             # paper case 1; 'as_given' = near-zero M3 (case 2); or a twin .json file
  n_bootstrap_episodes: 5           # N_e GP bootstrap episodes
  assimilation_size: 5              # N_e trajectories in D_A
  assimilation_strategy: 'max_variance'   # eq. (7); or 'min_error'
  n_twin_iterations: 50             # n_G
  n_mb_iterations: 30               # n_mb
  referee:                          # RefereeConfig: Table 1 + window / rvet_rel_tol (chosen)
    c_m: 2
    c_pi: 5
    c_w: 5
    t_j: 1.0
    t_ji: 0.8
    t_w: 0.05
    rvet_low: 0.0
    rvet_high: 40.0
    window: 5
    rvet_rel_tol: !!float 1e-2


# RTTD3 on Pendulum-v1 (docs/any-env.md): the generic polynomial twin (degree 2, J_p on 10-step windows,
# least-squares start) with Pendulum's exact reward, policy episodes of H = 50 steps from the recorded
# start states; one TD3 critic update per env step and rl-zoo3's tuned TD3 settings otherwise (gamma, buffer,
# noise, critic 400x300); a smaller 64x64 actor (both actors: the model-based one is optimised through the
# twin, and its cost grows with the actor's size).
Pendulum-v1:
  n_timesteps: 20000
  policy: 'RTPolicy'
  policy_kwargs: "dict(net_arch=dict(pi=[64, 64], qf=[400, 300]), n_critics=2)"
  learning_rate: !!float 1e-3
  buffer_size: 200000
  learning_starts: 0
  batch_size: 256
  gamma: 0.98
  tau: 0.005
  train_freq: [1, "episode"]
  gradient_steps: -1                # one update per env step of the episode
  noise_type: 'normal'
  noise_std: 0.1
  n_bootstrap_episodes: 5
  assimilation_size: 5
  n_twin_iterations: 50
  n_mb_iterations: 100
  twin_kwargs:
    reward: 'pendulum'              # sb3_twinning.twins.box.KNOWN_REWARDS; omit to fit a polynomial reward
    clipped: [2]                    # Pendulum-v1 clips θ̇ at ±8: those windows are not the ODE's
    horizon: 50
    policy_lr: 0.01
