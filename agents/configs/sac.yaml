# SAC residual on MADRC (rl-zoo3 layout: one section per env id). Keys: agents/config.py.
FireTruckAttitude-v0:
  n_timesteps: !!float 3e5
  policy: MlpPolicy
  n_envs: 8
  vec_env: native            # the env's batched twin (agents/vec.py)
  normalize: {norm_obs: true, norm_reward: true, clip_obs: 10.0}
  # The env the agent is evaluated in (and that the harness rebuilds from the saved JSON).
  env_kwargs:
    scenario: paper_random
    base_controller: madrc
    residual_scale: 0.3      # ±7.5 kN residual authority (fraction of the 25 kN limit)
    include_base_force: true # MADRC's own forces: what the residual corrects
    preview_distances_m: [0.0, 0.25, 0.5]   # road ahead of the front axle [m]
  # Training episodes: one of these per reset (weights), kwargs drawn in [low, high] ranges,
  # with the env's domain randomisation; seeds from the training range only (agents/seeds.py).
  train_mix:
    - scenario: paper_random
      weight: 0.6
      randomization: &dr_random
        speed_kmh: [6.0, 14.0]
        road_classes: null
        max_flow_lps: [0.0, 120.0]
        luffing_deg: [70.0, 85.0]
        rotation_deg: [-30.0, 30.0]
        jet_elevation_deg: [10.0, 30.0]
        jet_azimuth_deg: [30.0, 60.0]
        sprung_mass_scale: null
    - scenario: paper_random
      weight: 0.15
      reward_scale: 0.5
      randomization:
        <<: *dr_random
        road_classes: [A, B]
        road_kind: iso8608
    - scenario: bump_one_side
      weight: 0.15
      reward_scale: 0.2
      scenario_kwargs: &bump {height_m: [0.02, 0.07], length_m: [0.3, 1.0], start_m: [0.5, 3.0],
                              speed_kmh: [2.0, 6.0]}
      randomization: &dr_bump
        <<: *dr_random
        speed_kmh: null
        max_flow_lps: [30.0, 90.0]
    - scenario: bump_two_sides
      weight: 0.1
      reward_scale: 0.2
      scenario_kwargs: *bump
      randomization: *dr_bump
  # J-shaped reward relative to a MADRC twin on the same road (agents/envs.py, agents/vec.py)
  reward: {force_weight: 0.1, termination_penalty: 100.0, reference_seeds: 4, twin: true}
  eval_freq: 20000
  eval_seeds: 6
  checkpoint_freq: 100000
  policy_kwargs:
    net_arch: {pi: [], qf: [64, 64]}   # linear residual (zero-initialised mean), MLP critics
    log_std_init: -2.0
  learning_rate: !!float 1e-3
  buffer_size: 300000
  learning_starts: 2000
  batch_size: 256
  tau: 0.01
  gamma: 0.95
  train_freq: 1
  gradient_steps: 1
  ent_coef: auto
