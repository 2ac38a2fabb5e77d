# The training run of the shipped residual policy (models/policies/residual.pt, run r5;
# models/policies/residual.json records it in the former flat format): every field of
# training.config.TrainConfig, written by yaml_dump_typed. Reproduce it with
#     python -m apps.train_residual --out runs/r5 --config models/training/residual_r5.yaml
# (about 27 minutes with 2 environments on 2 cores). Untagged unions take their first
# alternative: grasp is a WeldGrasp, scene a PegHoleScene.
seed: 0
td3:
  total_steps: 30000
  n_envs: 2
  batch_size: 128
  hidden: [40]
  critic_hidden: [64, 64]
  learning_rate: 0.0003
  gamma: 0.95
  tau: 0.005
  buffer_size: 200000
  learning_starts: 2000
  action_noise: 0.3
  rotation_noise: 0.05
  policy_delay: 2
  gradient_steps: 2
  target_policy_noise: 0.2
  target_noise_clip: 0.5
  checkpoint_every: 3000
env:
  action_penalty: 0.1
  action_dims: 2
  end_depth: 0.015
task:
  scenario:
    plant_config:
      time_step: 0.001
      use_sampled_output_ports: true
      penetration_allowance: 0.001
      stiction_tolerance: 0.0001
      contact_model: hydroelastic_with_fallback
      discrete_contact_approximation: lagged
      sap_near_rigid_threshold: 1.0
      contact_surface_representation: polygon
      adjacent_bodies_collision_filters: true
    robot:
      q0: [0.0, -0.4, 0.0, -2.2, 0.0, 1.8, 0.785398]
    grasp: {}
    scene:
      peg_diameter: 0.05
      peg_length: 0.16
      peg_mass: 0.3
      hole_diameter: 0.06
      hole_depth: 0.13
      block_height: 0.13
      block_width: 0.16
      chamfer: 0.0
      friction: 0.3
      peg_hydroelastic_modulus: 100000000.0
      hunt_crossley_dissipation: 20.0
      peg_resolution_hint: 0.005
      hole_facets: 64
      wall_contact: point
      point_stiffness: 10000000.0
      block_xy: [0.55, 0.0]
    controller:
      translational_stiffness: 1600.0
      rotational_stiffness: 1600.0
      damping_ratio: 1.0
      nullspace_stiffness: 10.0
      coriolis: false
      torque_rate_limit: 1000.0
    substepper:
      substeps_per_mm: 10.0
      ticks_per_substep: 1
      settle_ticks: 30
      continue_threshold: 0.003
      max_translation: 0.01
      max_rotation: 0.06283185307179587
    visualize_contact: true
  nominal:
    plane_height: 0.01
    align_radius: 0.003
    search_radius: 0.02
    step: 0.01
    descend_step: 0.02
    touch_step: 0.003
    touch_band: [0.003, 0.002]
    diagonal_approach: true
  mixer:
    mode: region
    lam: 0.5
    lambda_outside: 0.99
    decay_scale: 0.13
    inserted_depth: 0.01
  success_tolerance: 0.005
  horizon: 24
  hole_xy_error: 0.008
  hole_yaw_error: 0.0
  initial_min: [-0.01, -0.01, 0.14500000000000002]
  initial_max: [0.01, 0.01, 0.15500000000000003]
