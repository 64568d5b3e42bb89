# PPO (stable-baselines3) in the rl-baselines3-zoo layout: a `default` block, then per env-id blocks that
# override it key by key. Keys: PPO's constructor arguments + the run keys of baselines/rl/train.py (RUN_KEYS).
# Observation variant (`observation`): observer | raw_stack | raw_recurrent (recurrentppo only).
default:
  n_timesteps: 1.0e6
  n_envs: 16
  policy: MlpPolicy
  observation: observer          # measurement features + the paper's observer estimate (eta_hat, nu_hat)
  features: relative             # body-frame errors (translation invariant) instead of absolute coordinates
  normalize: {norm_obs: true, norm_reward: true, clip_obs: 10.0}
  n_steps: 256
  batch_size: 512
  n_epochs: 10
  gamma: 0.995                   # 0.1 s steps: horizon ~ 20 s
  gae_lambda: 0.95
  learning_rate: lin_3.0e-4
  clip_range: 0.2
  ent_coef: 0.0
  max_grad_norm: 0.5
  policy_kwargs: "dict(net_arch=dict(pi=[64, 64], vf=[64, 64]), activation_fn=nn.Tanh, log_std_init=-1.0)"
  eval_freq: 100000
  n_eval_episodes: 8
  checkpoint_freq: 100000

dp_gym/SupplyStationKeeping-v0:
  n_timesteps: 2.0e6
  max_episode_steps: 1500        # 150 s episodes (3 set-points)
  env_kwargs: {setpoint_interval: 50.0, setpoint_range: 7.5, position_scale: 1.0, heading_scale: 0.035}

dp_gym/SupplyTracking-v0:
  n_timesteps: 2.0e6
  max_episode_steps: 1500

dp_gym/TankerMooring-v0:
  n_timesteps: 2.0e6
  max_episode_steps: 1500
