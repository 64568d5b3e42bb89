# TD3 (stable-baselines3), zoo layout, Gaussian exploration noise (noise_type / noise_std as in the zoo).
default:
  n_timesteps: 5.0e5
  n_envs: 4
  policy: MlpPolicy
  observation: observer
  features: relative
  normalize: {norm_obs: true, norm_reward: false, clip_obs: 10.0}
  learning_rate: 1.0e-3
  buffer_size: 300000
  learning_starts: 10000
  batch_size: 256
  gamma: 0.995
  train_freq: 1
  gradient_steps: 2
  noise_type: normal
  noise_std: 0.1
  policy_kwargs: "dict(net_arch=[256, 256])"
  eval_freq: 50000
  n_eval_episodes: 8
  checkpoint_freq: 50000

dp_gym/SupplyStationKeeping-v0:
  max_episode_steps: 1500
  env_kwargs: {setpoint_interval: 50.0, setpoint_range: 7.5, position_scale: 1.0, heading_scale: 0.035}
