# Variant C of the residual on the force-guided search (docs/hard_residual.md,
# issue 22 part 2): a residual on the search's probes. env.base search_probes:
# its dx, dy move each probe the search chooses by up to
# task.force_search.probe_shift (2 mm), and it acts nowhere else (the search's
# presses, lifts and descent are its own); it observes the search's state too
# (task.observation.search: the phase, whether this step chooses a probe, the
# proposed probe less the peg bottom, the presses read, the spread and share of
# the probe's candidates), 29-D. Otherwise as variant A
# (residual_search_tight.yaml): episodes from just above the estimated hole,
# horizon 30, ending a success 15 mm down, 2 environment processes,
# exploration noise 0.1 (0.2 mm; noise 0.3 took the training episodes from
# the search's 97.5 % to 71 % in a first try), a small action penalty (0.05).
# The residual starts at exactly zero: the search. Reproduce with
#     python -m apps.train_residual --out runs/RS_tight_C --config models/training/residual_search_tight_probes.yaml
# Written by yaml_dump_typed.
seed: 0
td3:
  total_steps: 24000
  n_envs: 2
  batch_size: 128
  hidden: [64, 64]
  critic_hidden: [64, 64]
  learning_rate: 0.0003
  gamma: 0.95
  tau: 0.005
  buffer_size: 200000
  learning_starts: 1000
  action_noise: 0.1
  rotation_noise: 0.05
  policy_delay: 2
  gradient_steps: 2
  target_policy_noise: 0.2
  target_noise_clip: 0.5
  checkpoint_every: 3000
env:
  action_penalty: 0.05
  action_dims: 2
  end_depth: 0.015
  lateral_penalty: 0.0
  base: search_probes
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
    grasp: !FingerGrasp
      max_force: 60.0
      stiffness: 2000.0
      damping: 10.0
      initial_width: 0.05
      pad_stiffness: 100000.0
      pad_friction: 1.0
      pad_dissipation: 20.0
      pad_point_radius: 0.001
    scene:
      peg_diameter: 0.05
      peg_length: 0.16
      peg_mass: 0.3
      hole_diameter: 0.051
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
      top_contact: hydroelastic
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
      substeps_per_degree: 0.0
      ramp_ticks: 0
    simulator_config:
      integration_scheme: runge_kutta3
      max_step_size: 0.1
      accuracy: 0.0001
      use_error_control: true
      start_time: 0.0
      target_realtime_rate: 0.0
      publish_every_time_step: false
    visualize_contact: true
    hardware:
      station: simulation
      lcm_url: memq://
      arm_command_channel: PANDA_COMMAND
      arm_status_channel: PANDA_STATUS
      hand_command_channel: PANDA_HAND_COMMAND
      hand_status_channel: PANDA_HAND_STATUS
      control_mode: torque
      clock: simulation
      robot_compensates_gravity: true
      control_period: 0.001
      hand_status_period: 0.1
      expire_sec: 0.1
      status_timeout: 0.02
      workspace_min: [0.2, -0.6, -0.02]
      workspace_max: [0.9, 0.6, 0.8]
      dry_run: false
  policy: force_search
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
    residual_scale: 0.3
  spiral:
    pitch: 0.001
    arc_step: 0.01
    max_radius: 0.012
    inside_depth: 0.002
    lift: 0.0
  force_search:
    touch_depth: 0.0015
    lift: 0.001
    press_depth: 0.001
    contact_force: 3.0
    search_radius: 0.0085
    grid: 0.0003
    contact_spread: 1.0e-05
    reading_sigma: 0.35
    reading_cap: 2.25
    probe_band: 2.5
    unsupported_depth: 0.003
    drop_depth: 0.0015
    insert_step: 0.01
    max_presses: 30
    probe_shift: 0.002
  observation:
    wrench: true
    tilt: true
    history: 1
    search: true
  success_tolerance: 0.005
  horizon: 30
  hole_xy_error: 0.008
  hole_yaw_error: 0.0
  squeeze_force: 60.0
  initial_min: [-0.01, -0.01, 0.14500000000000002]
  initial_max: [0.01, 0.01, 0.15500000000000003]

