# PPO residual on MADRC with one action per axle (action_layout: axle_pairs); the shipped
# agent's recipe adds `symmetry: mirror` (ppo_pairs_mirror.yaml). Left and right struts of an
# axle get the same residual force, so the residual cannot roll the truck and the roll stays MADRC's exactly (tests/
# test_env_action_layout.py); everything else as in ppo.yaml (rl-zoo3 layout: one section per
# env id; every key is checked, see agents/config.py).
FireTruckAttitude-v0:
  n_timesteps: !!float 1e6
  policy: MlpPolicy
  n_envs: 64
  vec_env: native            # the env's batched twin through agents/vec.py
  normalize: {norm_obs: true, norm_reward: true, clip_obs: 10.0}
  # The env the agent is evaluated in (the harness rebuilds it from the saved JSON).
  env_kwargs:
    scenario: paper_random
    base_controller: madrc
    action_layout: axle_pairs   # 3 actions: front, middle, rear axle, equal left/right
    residual_scale: 0.3      # ±7.5 kN residual authority (fraction of the 25 kN limit)
    include_base_force: true # MADRC's own forces: what the residual corrects
    preview_distances_m: [0.0, 0.25, 0.5]   # road ahead of the front axle [m]
  # Training episodes: one entry per reset (by weight), scenario kwargs drawn in [low, high]
  # ranges, with the env's domain randomisation (speed, spray flow, boom and monitor pose);
  # road seeds from the training range only (agents/seeds.py). The Table 5 bump cases are
  # not trained on: they test generalisation. (Mixing randomised bumps in, weight 0.2-0.3,
  # gave a lower J improvement and still a worse roll peak-to-peak: see agents/README.md.)
  train_mix:
    - scenario: paper_random
      weight: 1.0
      randomization:
        speed_kmh: [8.0, 12.0]
        road_classes: null
        max_flow_lps: [60.0, 120.0]
        luffing_deg: [80.0, 85.0]
        rotation_deg: [-10.0, 10.0]
        jet_elevation_deg: [15.0, 25.0]
        jet_azimuth_deg: [40.0, 50.0]
        sprung_mass_scale: null
  # J-shaped reward relative to a MADRC twin on the same road (agents/envs.py, agents/vec.py)
  reward: {force_weight: 0.1, termination_penalty: 100.0, reference_seeds: 4, twin: true}
  eval_freq: 50000
  eval_seeds: 6
  checkpoint_freq: 100000
  policy_kwargs:
    net_arch: {pi: [], vf: [64, 64]}   # linear residual (zero-initialised), MLP critic
    activation_fn: tanh
    log_std_init: -4.0       # gSDE: per-feature std of the linear map's exploration noise
  learning_rate: lin_2e-4    # rl-zoo3 linear schedule to 0 at n_timesteps
  n_steps: 64
  batch_size: 1024
  n_epochs: 10
  gamma: 0.95
  gae_lambda: 0.9
  clip_range: 0.2
  ent_coef: 0.0
  max_grad_norm: 0.5
  use_sde: true              # state-dependent (parameter-space) exploration for the linear map
  sde_sample_freq: 16
  target_kl: 0.02
