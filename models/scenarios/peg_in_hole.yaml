# The peg-in-hole task at the thesis geometry (diagrams.peg_in_hole.PegInHoleConfig).
!PegInHole   # the task this file configures (diagrams.tasks.TASKS)
# The policy that performs it (diagrams.peg_in_hole.POLICIES): the shipped
# residual TD3 actor (models/policies/residual.pt) over the nominal region policy.
policy: residual
scenario:
  plant_config:
    time_step: 0.001
    contact_model: hydroelastic_with_fallback
    discrete_contact_approximation: lagged
  grasp: !WeldGrasp {}
  scene: !PegHoleScene
    peg_diameter: 0.05
    hole_diameter: 0.06
horizon: 60
hole_xy_error: 0.0
