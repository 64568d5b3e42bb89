# rl_zoo3 ignores the `dp_gym:` block below: under the zoo this recipe trains a plain agent on the raw
# observation, without the 'extended' observation pipeline, the domain randomisation and the residual on the reference policy family (here over the extended policy); `dp-gym train` trains it as written (docs/rl.md).
# RL v3 (issue 27), sixth session: residual PPO over the extended policy as ppo_v3_residual_extended_sde.yml (gSDE),
# trained on what the v2 score judges, with two changes:
# 1. reward form `log` (baselines/rl/reward.py): the rewards of an episode sum to -100 log2(1 + J / 0.5), the
#    episode's score 100 + 100 log2(J_ref / J) up to a policy-independent constant as J0 -> 0. The `increment`
#    form sums to -100 J, which weighs an absolute cut in cost: the sde runs' in-training score rose to 126.9 at
#    2-4 M env steps and fell after, in calm water (95.5 -> 75.6-87.2) while their return still rose.
# 2. the v2 suite's mix of conditions: 7 of its 8 scenarios hold one set-point (box: moves of 20 m and 45 deg),
#    its DGPS white noise is 0.3 m (the -v2 ids; plus the 1 m Gauss-Markov error every row has), waves in 2 of 8,
#    a thruster failure in 1 of 8; the earlier recipes drew 0.5-3.5 m white noise, 55 % moving set-points, waves
#    in 35 % and failures in 15 % of the rows. Seeds: training split only (the benchmark's evaluation seeds are
#    never drawn: dp_gym/envs/randomization.py).
# Evaluation, budget, network, exploration: as ppo_v3_residual_extended_sde.yml. Resumable: dp-gym train --resume RUN.
default:
  n_timesteps: 20000000
  n_envs: 512
  policy: MlpPolicy
  env_kwargs:
    reference: path
    watch_radius: 80.0
  normalize: {norm_obs: true, norm_reward: true, clip_obs: 10.0}
  n_steps: 256
  batch_size: 16384
  n_epochs: 5
  gamma: 0.997
  gae_lambda: 0.95
  learning_rate: 3.0e-4
  clip_range: 0.2
  ent_coef: 0.0
  max_grad_norm: 0.5
  use_sde: true
  sde_sample_freq: 64
  policy_kwargs: dict(net_arch=dict(pi=[128, 128], vf=[128, 128]), activation_fn=nn.Tanh, log_std_init=-3.5)
dp_gym:
  default:
    observation: extended
    features: reference
    residual: extended
    residual_scale: 0.3
    eval_freq: 2000000
    checkpoint_freq: 1000000
    reward: benchmark_v2
    reward_kwargs: {scale: 100.0, form: log, log_offset: 0.5, lop_cost: 50.0, lop_charge: floor}
    eval_scenarios: [calm_station_keeping, box_test, current, current_wind, moderate_sea, rough_sea,
                     thruster_failure, dgps_outage]
    eval_scenario_seeds: 2
    n_eval_episodes: 4
    max_episode_steps: 3000
    randomization:
      # -v2 ids, reference: path (the v2 suite's set-point mode): no tracking rows (the kernel's path flag is shared)
      reference: {hold: 0.7, jumps: 0.25, aggressive: 0.05, tracking: 0.0}
      jump_position: [2.0, 25.0]
      jump_heading_deg: [0.0, 45.0]
      jump_interval: [40.0, 150.0]
      aggressive_position: [30.0, 55.0]
      aggressive_heading_deg: [45.0, 95.0]
      p_current: 0.6
      current_speed: [0.1, 0.7]
      p_wind: 0.4
      wind_speed: [5.0, 20.0]
      p_waves: 0.25
      wave_height: [1.0, 6.0]
      wave_period: [8.0, 9.5, 11.0]
      bias_mean: 0.1
      p_model_error: 0.0  # physics v2 loads need the built-in hull (the v2 suite's mismatch is the controller's)
      model_error: [0.8, 1.25]
      position_std: [0.2, 1.0]
      p_outage: 0.15
      outage_start: [20.0, 150.0]
      outage_duration: [10.0, 60.0]
      thrust_time_constant: [0.0, 1.5]
      p_allocated: 0.3
      p_thruster_failure: 0.5
      failure_time: [20.0, 150.0]
