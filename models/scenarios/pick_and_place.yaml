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
    substeps_per_mm: 4.0
    max_translation: 0.03
    max_rotation: 0.39269908169872414
    continue_threshold: 0.01
horizon: 200
pose_error: 0.0
yaw_error: 0.0
