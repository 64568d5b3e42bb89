# rl_zoo3 ignores the `dp_gym:` block below: under the zoo this recipe trains a plain agent on the raw
# observation, without the 'extended' observation pipeline, the domain randomisation and the cloned start;
# `dp-gym train` trains it as written (docs/rl.md).
# RL v3 (issue 27), eighth session: ppo_v3_pure_dagger_ref.yml with bc_freeze_normalize: true, VecNormalize's
# statistics kept at those the clone was fitted with through PPO (baselines/rl/clone.py). In a paired probe on the
# clone of ppo_v3_pure_dagger_ref seed 0 (docs/rl.md, "Eighth session"), 2.1 M PPO env steps kept the in-training
# v2 score at 111.8 with the statistics frozen and took it to 34.7 (a loss of position in the box test) with them
# moving; frozen, it still fell to 82.8 at 4 M and -100.3 at 6 M env steps (PPO's own training return falling):
# freezing delays the decay, it does not stop it. Not yet run at its budget (eighth session).
# Resumable: dp-gym train --resume RUN (the cloned start is not repeated). Study commands: docs/rl.md, "RL v3".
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
  learning_rate: 1.0e-4
  clip_range: 0.2
  ent_coef: 0.0
  max_grad_norm: 0.5
  use_sde: true
  sde_sample_freq: 64
  policy_kwargs: dict(net_arch=dict(pi=[256, 256], vf=[256, 256]), activation_fn=nn.ReLU, log_std_init=-4.5)
dp_gym:
  default:
    observation: extended
    features: reference
    residual: none
    bc_teacher: extended
    bc_steps: 2000
    bc_epochs: 30
    bc_learning_rate: 2.0e-3
    bc_batch_size: 512
    bc_lr_schedule: cosine
    bc_dagger_iters: 4
    bc_dagger_steps: 1000
    bc_dagger_epochs: 5
    bc_freeze_normalize: true
    eval_freq: 2000000
    checkpoint_freq: 1000000
    reward: benchmark_v2
    reward_kwargs: {scale: 100.0, form: increment, lop_cost: 50.0, lop_charge: floor}
    eval_scenarios: [calm_station_keeping, box_test, current, current_wind, moderate_sea, rough_sea,
                     thruster_failure, dgps_outage]
    eval_scenario_seeds: 2
    n_eval_episodes: 4
    max_episode_steps: 3000
    randomization:
      # -v2 ids, reference: path (the v2 suite's set-point mode): no tracking rows (the kernel's path flag is shared)
      reference: {hold: 0.45, jumps: 0.4, aggressive: 0.15, tracking: 0.0}
      jump_position: [2.0, 25.0]
      jump_heading_deg: [0.0, 45.0]
      jump_interval: [40.0, 150.0]
      aggressive_position: [30.0, 55.0]
      aggressive_heading_deg: [45.0, 95.0]
      p_current: 0.6
      current_speed: [0.1, 0.7]
      p_wind: 0.4
      wind_speed: [5.0, 20.0]
      p_waves: 0.35
      wave_height: [1.0, 6.0]
      wave_period: [8.0, 9.5, 11.0]
      bias_mean: 0.1
      p_model_error: 0.0  # physics v2 loads need the built-in hull (the v2 suite's mismatch is the controller's)
      model_error: [0.8, 1.25]
      position_std: [0.5, 3.5]
      p_outage: 0.15
      outage_start: [20.0, 150.0]
      outage_duration: [10.0, 60.0]
      thrust_time_constant: [0.0, 1.5]
      p_allocated: 0.3
      p_thruster_failure: 0.5
      failure_time: [20.0, 150.0]
