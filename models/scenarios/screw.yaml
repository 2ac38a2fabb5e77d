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
    max_rotation: 0.5235987755982988
    # Each step from the measured pose: no lag carried into the goal (docs/screw.md).
    continue_threshold: 0.0
horizon: 400
pose_error: 0.0
yaw_error: 0.0
squeeze_force: 40.0
