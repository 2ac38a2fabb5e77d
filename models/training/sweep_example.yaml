# An example sweep spec (training.sweep.SweepSpec), a smoke run of a few minutes:
#     python -m apps.experiments sweep models/training/sweep_example.yaml --out runs/sweep_example
# Two mixer modes times two repetitions; the repetitions' seeds derive from the sweep
# seed (numpy SeedSequence(seed).spawn), the same in both conditions.
seed: 0
seeds: 2
base:
  td3:
    total_steps: 300
    n_envs: 1
    learning_starts: 100
    checkpoint_every: 100
    buffer_size: 5000
  env:
    end_depth: 0.015
  task:
    horizon: 24
    hole_xy_error: 0.008
    # episodes start above the hole (training.config.above_hole_start)
    initial_min: [-0.01, -0.01, 0.145]
    initial_max: [0.01, 0.01, 0.155]
conditions:
  region: {task.mixer.mode: region}
  constant: {task.mixer.mode: constant}
