# Peg-in-hole at 0.5 mm radial clearance, no chamfer, the peg held by friction
# between the fingers (so it can slip and tilt), 8 mm hole-position error: the
# hard condition of docs/hard_residual.md. The same as
#     python -m apps.insert --preset tight --grasp friction --hole-xy-error 0.008 --top-contact hydroelastic
# but for the spiral, whose pitch here suits the clearance (tuned on validation
# seeds 7000-7019, docs/hard_residual.md; the command line's spiral keeps the
# thesis geometry's).
!PegInHole   # the task this file configures (diagrams.tasks.TASKS)
# The policy that performs it (diagrams.peg_in_hole.POLICIES): the force-guided
# search (force_search: below), the best policy measured in this condition
# (docs/hard_residual.md).
policy: force_search
scenario:
  grasp: !FingerGrasp
    max_force: 60.0
    initial_width: 0.05
  scene: !PegHoleScene
    peg_diameter: 0.05
    hole_diameter: 0.051
    # Measured so (docs/hard_residual.md), before main's default became point.
    top_contact: hydroelastic
  # The approach (the nominal's regions I and II, in free space) steps up to
  # 50 mm a learning step instead of the thesis's 10 mm; every step by the block
  # and in the hole keeps the 10 mm, and the set-point its 10 sub-set-points per
  # mm (0.1 m/s). Chosen on validation seeds 300000-300039 among 0 (10 mm), 20,
  # 30 and 50 mm (docs/hard_residual.md, "Free-space steps").
  substepper:
    free_space_translation: 0.05
horizon: 60
hole_xy_error: 0.008
# The share of a learned residual on top of the force search (a_l = search's
# + residual_scale a_r; --policy residual:PATH with an actor trained on that
# base, models/training/residual_search_tight.yaml); the search alone is
# unaffected.
mixer:
  residual_scale: 0.3
spiral:
  pitch: 0.001
  arc_step: 0.010
  max_radius: 0.012
  inside_depth: 0.002
  lift: 0.0
# The force-guided search (--policy force_search; diagrams.peg_force_search):
# the reading model (contact_spread, reading_sigma, reading_cap, probe_band),
# unsupported_depth and insert_step tuned on validation seeds 300000-300039,
# the rest on 200000-200009 (docs/hard_residual.md).
force_search:
  touch_depth: 0.0015
  lift: 0.001
  press_depth: 0.001
  contact_force: 3.0
  search_radius: 0.0085
  grid: 0.0003
  contact_spread: 1.0e-5
  reading_sigma: 0.35
  reading_cap: 2.25
  probe_band: 2.5
  unsupported_depth: 0.003
  drop_depth: 0.0015
  insert_step: 0.01
  max_presses: 30
  # The largest move (m) a residual on the probes adds to each probe
  # (--policy residual:PATH with an actor of base search_probes,
  # models/training/residual_search_tight_probes.yaml); the search alone does
  # not read it.
  probe_shift: 0.002
