"""Training the residual policy, and sweeps of training runs, as a library.

* :mod:`training.config`: the typed, nested training configuration
  (``TrainConfig``: the seed, the TD3 settings, the learning problem the gym
  environment adds, and the task config, ``diagrams.peg_in_hole.PegInHoleConfig``,
  nested whole), loaded from YAML with ``pydrake.common.yaml``;
* :mod:`training.train`: ``train(config, out_dir)``, one idempotent run folder
  (``config.yaml``, ``checkpoints/``, ``progress.csv``, ``policy.pt``,
  ``result.json``): a rerun skips a finished run and resumes an unfinished one;
* :mod:`training.checkpoint`: the data-only TD3 checkpoint format (no unpickling);
* :mod:`training.sweep`: a typed sweep spec (a base config, overrides, one sweep
  seed from which every trial's seed is derived) and its trials;
* :mod:`training.parallel`: running trials and evaluation episodes as Ray tasks.

``apps.train_residual`` and ``apps.experiments`` are thin command-line faces of these.
"""
