"""The classifier's labels: the primitives a demonstration is classified as.

The one place in classification/ that names the tasks; the task registry
(diagrams.tasks.TASKS) holds a task for each label (tests/test_task_protocol.py
checks it), and code that serves every label reads it from here."""

from dataclasses import dataclass


@dataclass(frozen=True)
class Label:
    """A label and its short form (figure ticks)."""
    name: str
    short: str


#: In the classifier's class order (the synthetic data sets' order).
LABEL_LIST = (Label("pick_and_place", "PP"), Label("peg_in_hole", "PH"), Label("screw", "SCW"))
LABELS = tuple(label.name for label in LABEL_LIST)
SHORT = {label.name: label.short for label in LABEL_LIST}
