# The pick-and-place task (diagrams.pick_and_place.PickAndPlaceConfig).
!PickAndPlace   # the task this file configures (diagrams.tasks.TASKS)
scenario:
  plant_config:
    time_step: 0.001
    contact_model: hydroelastic_with_fallback
    discrete_contact_approximation: lagged
  grasp: !FingerGrasp
    max_force: 60.0
  scene: !PickPlaceScene
    object_size: 0.05
    object_density: 2700.0
  substepper:
    # Each move in one step (the approach, the transport: up to 0.6 m), its
    # set-point at most 0.67 m/s (1.5 sub-set-points per mm at 1 ms; the
    # Panda's Cartesian limit is 1.7 m/s, models/panda.py, checked at load) and
    # 2.05 rad/s (8.5 per degree; 2.5 rad/s), with cosine speed ramps of 150
    # ticks (7.0 m/s^2 and 21.5 rad/s^2 over a full ramp; the limits are 13 and 25).
    # A move goes slower where the arm's predicted joint speeds need it
    # (joint_speed_margin below), and a move shorter than its ramps where its
    # set-point would accelerate past the datasheet's 13 m/s^2 or 25 rad/s^2
    # (systems/pick_and_place/joint_speed_planner.py; docs/hardware.md, "The
    # rate limit"): at a fixed 0.67 m/s the transport of seed 0
    # drove joint 7 to 1.11 of its speed limit. While the timed phases still
    # moved the hand (before the policy held it still there), this speed set
    # the arm bouncing from the regrip's close until it went unstable (seeds 4
    # and 5). At 2.33 rad/s the regrip turn of seed 41 set off the arm's
    # self-motion (joints 1, 3, 5) until joint 7 met its range's end
    # (docs/throughput.md).
    substeps_per_mm: 1.5
    substeps_per_degree: 8.5
    ramp_ticks: 150
    max_translation: 0.6
    max_rotation: 2.6179938779914944
    continue_threshold: 0.01
    # A hold (the timed phases' zero actions) ends on the tick the next phase
    # asks for its move, not at the hold's 33-tick end (docs/hardware.md,
    # "The rate limit").
    end_holds_on_move: true
horizon: 200
pose_error: 0.0
yaw_error: 0.0
close_time: 0.1
release_time: 0.08
# Each move's predicted joint speeds (the arm's kinematics along it, the
# set-point's ramped profile) within this share of the datasheet's limits
# (systems/pick_and_place/joint_speed_planner.py).
joint_speed_margin: 0.9
