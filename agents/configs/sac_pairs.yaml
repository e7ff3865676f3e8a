# SAC residual on MADRC, one action per axle (the off-policy counterpart of the shipped PPO
# recipes): linear actor (zero-initialised mean) with gSDE exploration, MLP critics, the
# J-shaped reward against a MADRC twin on the same roads. Trained on the nominal Table 2 case
# with a mild randomisation around it (issue 10: an off-policy residual within 1 h on 2 cores).
FireTruckAttitude-v0:
  n_timesteps: !!float 1e6
  policy: MlpPolicy
  n_envs: 16
  vec_env: native
  normalize: {norm_obs: true, norm_reward: true, clip_obs: 10.0}
  env_kwargs:
    scenario: paper_random
    base_controller: madrc
    action_layout: axle_pairs
    residual_scale: 0.3
    include_base_force: true
    preview_distances_m: [0.0, 0.25, 0.5]
  train_mix:
    - scenario: paper_random
      weight: 1.0
      randomization:
        speed_kmh: [8.0, 12.0]
        road_classes: null
        max_flow_lps: [30.0, 90.0]
        luffing_deg: [80.0, 85.0]
        rotation_deg: [-10.0, 10.0]
        jet_elevation_deg: [15.0, 25.0]
        jet_azimuth_deg: [40.0, 50.0]
        sprung_mass_scale: null
  reward: {force_weight: 0.1, termination_penalty: 100.0, reference_seeds: 4, twin: true}
  eval_freq: 50000
  eval_seeds: 6
  checkpoint_freq: 100000
  policy_kwargs:
    net_arch: {pi: [], qf: [64, 64]}
    log_std_init: -4.0
  use_sde: true
  sde_sample_freq: 16
  learning_rate: !!float 3e-4
  buffer_size: 300000
  learning_starts: 5000
  batch_size: 256
  tau: 0.005
  gamma: 0.95
  train_freq: 1
  gradient_steps: 1
  ent_coef: auto
