# RecurrentPPO (sb3-contrib) on raw measurements with an LSTM policy (partial observability, variant 2 of 3).
default:
  n_timesteps: 1.0e6
  n_envs: 16
  policy: MlpLstmPolicy
  observation: raw_recurrent
  features: relative
  normalize: {norm_obs: true, norm_reward: true, clip_obs: 10.0}
  n_steps: 256
  batch_size: 1024
  n_epochs: 10
  gamma: 0.995
  gae_lambda: 0.95
  learning_rate: lin_3.0e-4
  clip_range: 0.2
  ent_coef: 0.0
  policy_kwargs: "dict(net_arch=dict(pi=[64], vf=[64]), lstm_hidden_size=64, activation_fn=nn.Tanh, log_std_init=-1.0)"
  eval_freq: 100000
  n_eval_episodes: 8
  checkpoint_freq: 100000

dp_gym/SupplyStationKeeping-v0:
  n_timesteps: 2.0e6
  max_episode_steps: 1500
  env_kwargs: {setpoint_interval: 50.0, setpoint_range: 7.5, position_scale: 1.0, heading_scale: 0.035}
