# PPO residual on MADRC made for the robustness suite (experiments/robustness.py, issue 10):
# the shipped recipe's policy (one action per axle, left-right mirror invariant, linear actor,
# gSDE; agents/configs/ppo_pairs_mirror.yaml) trained on episodes drawn over the suite's ranges:
# actuator lag 0-40 ms, sensor noise 0-3x the realistic level with 0-5 ms delay (no sensor bias:
# with the realistic force-sensor offsets MADRC's observer, which reads the measured forces,
# holds pitch offsets of ~0.35 deg, and training on them made the nominal J 80-120 % worse
# than MADRC's within 0.5 M steps; without the bias the same recipe learns, and the suite's
# bias condition is then a test of generalisation),
# sprung mass +-10 %, boom and monitor pose, flow 0-120 L/s, speed 3-20 km/h, roads of the
# calibrated roughness and ISO classes B-D; a quarter of the episodes exactly nominal.
# Two choices made on the validation suite (experiments/ship_robust.py, 8 validation roads):
# force_weight 1.0 (0.3: nominal J 0.57 x MADRC but force x1.3-2.1 under noise x3 and ISO D;
# 2.0: force within x1.28 but nominal J only 0.74 x), and obs_filter_alpha 0.3, a first-order
# low-pass on the policy's observation (agents/obs_filter.py; noise std x0.42, ~23 ms lag):
# without it the static residual passes every sample's sensor noise to the struts (noise x3:
# force x1.47-1.51 MADRC's; with it x1.06-1.09, nominal J unchanged).
# The env the agent is evaluated in is env_kwargs (exact sensors, no lag); the training envs
# add train_env_kwargs (realistic sensors whose scales each episode draws, and the lag states).
FireTruckAttitude-v0:
  n_timesteps: !!float 1.5e6
  policy: MlpPolicy
  n_envs: 64
  vec_env: native
  symmetry: mirror
  obs_filter_alpha: 0.3
  normalize: {norm_obs: true, norm_reward: true, clip_obs: 10.0}
  env_kwargs:
    scenario: paper_random
    base_controller: madrc
    action_layout: axle_pairs
    residual_scale: 0.3
    include_base_force: true
    preview_distances_m: [0.0, 0.25, 0.5]
  train_env_kwargs:
    sensors: realistic
    randomization: &robust
      speed_kmh: [3.0, 20.0]
      road_classes: null
      max_flow_lps: [0.0, 120.0]
      luffing_deg: [60.0, 85.0]
      rotation_deg: [-90.0, 90.0]
      jet_elevation_deg: [0.0, 45.0]
      jet_azimuth_deg: [-90.0, 90.0]
      sprung_mass_scale: [0.9, 1.1]
      actuator_lag_s: [0.0, 0.04]
      sensor_noise_scale: [0.0, 3.0]
      sensor_bias_scale: [0.0, 0.0]
      sensor_delay_steps: [0, 5]
  # Per-episode draws; reward_scale balances the roads' costs (each ISO class doubles the rms,
  # the cost is quadratic: x1/4 per class above the calibrated road, which is about class A).
  train_mix:
    - scenario: paper_random          # exactly the nominal case (the bar's J <= 0.75 x MADRC)
      weight: 0.25
      randomization:
        speed_kmh: null
        road_classes: null
        max_flow_lps: null
        luffing_deg: null
        rotation_deg: null
        jet_elevation_deg: null
        jet_azimuth_deg: null
        sprung_mass_scale: null
        actuator_lag_s: [0.0, 0.0]
        sensor_noise_scale: [0.0, 0.0]
        sensor_bias_scale: [0.0, 0.0]
        sensor_delay_steps: [0, 0]
    - scenario: paper_random
      weight: 0.45
      randomization: *robust
    - scenario: paper_random
      weight: 0.1
      scenario_kwargs: {road_class: B}
      randomization: *robust
      reward_scale: 0.25
    - scenario: paper_random
      weight: 0.1
      scenario_kwargs: {road_class: C}
      randomization: *robust
      reward_scale: 0.0625
    - scenario: paper_random
      weight: 0.1
      scenario_kwargs: {road_class: D}
      randomization: *robust
      reward_scale: 0.015625
  reward: {force_weight: 1.0, termination_penalty: 100.0, reference_seeds: 4, twin: true}
  eval_freq: 100000
  eval_seeds: 6
  checkpoint_freq: 100000
  policy_kwargs:
    net_arch: {pi: [], vf: [64, 64]}
    activation_fn: tanh
    log_std_init: -4.0
  learning_rate: lin_2e-4
  n_steps: 64
  batch_size: 1024
  n_epochs: 10
  gamma: 0.95
  gae_lambda: 0.9
  clip_range: 0.2
  ent_coef: 0.0
  max_grad_norm: 0.5
  use_sde: true
  sde_sample_freq: 16
  target_kl: 0.02
