"""The front end: from a recorded demonstration to the task the robot performs.

``frontend.pipeline`` reads and checks a demonstration, classifies it with
calibrated probabilities, refuses to act below a confidence, takes the task's
parameters from the object's motion-capture channels and builds the diagram
that the label chooses from ``diagrams.tasks.TASKS``. ``frontend.runtime`` is
the runtime as a library, what the apps call: ``Reproduce(ReproduceRequest)
-> ReproduceResult`` and ``RunEpisodes(task, config, seeds, workers=1)``."""

from frontend.runtime import (EpisodeRuns, Reproduce, ReproduceRequest, ReproduceResult,  # noqa: F401
                              RunEpisodes, Summarize)
