# The screw task (diagrams.screw.ScrewConfig): an ISO 4032 M20 nut run down an
# M20 x 2.5 bolt to its seat by the Panda's fingers, with regrasps.
!Screw   # the task this file configures (diagrams.tasks.TASKS)
scenario:
  plant_config:
    time_step: 0.001
    contact_model: hydroelastic_with_fallback
    discrete_contact_approximation: lagged
  grasp: !FingerGrasp
    max_force: 60.0
  scene: !NutBoltScene
    pitch: 0.0025
    across_flats: 0.03
    running_torque: 0.3
    thread_turns: 2.0
  substepper:
    # The set-point's speeds, within the Panda's datasheet (models/panda.py;
    # checked at load): 0.4 m/s (2.5 sub-set-points per mm at 1 ms), 2.33 rad/s
    # (7.5 per degree; the Cartesian limit is 2.5 rad/s, joint 7's 2.61 rad/s),
    # cosine speed ramps of 150 ticks (24.4 rad/s^2 at most; the limit is 25).
    substeps_per_mm: 2.5
    substeps_per_degree: 7.5
    ramp_ticks: 150
    # The approach from home in one step; 150 degrees a step while turning
    # (below 180: the sub-stepper slerps the shortest way).
    max_translation: 0.4
    max_rotation: 2.6179938779914944
    # Each step from the measured pose: no lag carried into the goal (docs/screw.md).
    continue_threshold: 0.0
horizon: 400
pose_error: 0.0
yaw_error: 0.0
squeeze_force: 40.0
