"""Demonstration file -> label -> task parameters -> the chosen task's episode."""

import dataclasses
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from d2a_io.inputs import InputFileError, check_input_file
from models import limits

#: The recordings' rate (Azure Kinect, thesis): ``.ts`` files carry no time stamps.
TS_RATE_HZ = 30.0
DEMO_SUFFIXES = (".csv", ".npz", ".ts")


class LowConfidence(Exception):
    """The classifier is not sure enough to act (exit status 3)."""


def read_demonstration(path, max_gap=None):
    """One demonstration from a CSV, NPZ or ``.ts`` file (each holding exactly
    one), validated by the classification readers (DemonstrationError,
    a ValueError naming file, line and column, on bad data)."""
    from classification.schema import DEFAULT_MAX_GAP, DemonstrationError
    from classification.io_csv_npz import read_csv, read_npz
    from classification.ts_format import read_ts
    from classification.validation import validate
    path = Path(path)
    max_gap = DEFAULT_MAX_GAP if max_gap is None else max_gap
    if path.suffix not in DEMO_SUFFIXES:
        raise DemonstrationError(f"unsupported format; give one of {DEMO_SUFFIXES}", file=path)
    try:                       # a regular file within the size limit (not a FIFO)
        check_input_file(path, "demonstration")
    except InputFileError as e:
        raise DemonstrationError(e.reason, file=path) from None
    if path.suffix == ".csv":
        return read_csv(path, max_gap=max_gap)
    if path.suffix == ".npz":
        demos = read_npz(path, max_gap=max_gap).demonstrations
    else:
        X, y, _ = read_ts(path)
        demos = [validate(np.arange(len(x)) / TS_RATE_HZ, x, file=path, label=lab,
                          max_gap=max_gap) for x, lab in zip(X, y)]
    if len(demos) != 1:
        raise DemonstrationError(f"holds {len(demos)} demonstrations; give a file with one",
                                 file=path)
    return demos[0]


def as_read(demo, max_gap=None):
    """A demonstration in memory (e.g. synthesized, with its sensor gaps)
    checked and repaired as reading it from a file would (gaps filled)."""
    import warnings

    from classification.schema import DEFAULT_MAX_GAP
    from classification.validation import validate
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")       # the repairs are expected here
        return validate(demo.t, demo.values, demo.channels, label=demo.label,
                        max_gap=DEFAULT_MAX_GAP if max_gap is None else max_gap)


@dataclass
class Classification:
    label: str
    probabilities: dict

    def top_two(self):
        ranked = sorted(self.probabilities.items(), key=lambda kv: -kv[1])
        return ranked[:2]


def load_classifier(model_file=None, progress=None):
    """The calibrated default model (trained at first use from the seeded
    synthetic set, its temperature cached), or a model file, calibrated."""
    from classification.probability_calibration import calibrated_model_file, default_calibrated_model
    if model_file is not None:
        return calibrated_model_file(model_file)[0]
    return default_calibrated_model("minirocket", seed=0, progress=progress)[0]


def classify(classifier, demo) -> Classification:
    from classification.conversions import to_sktime_panel
    proba = classifier.predict_proba(to_sktime_panel([demo.values]))[0]
    classes = [str(c) for c in classifier.classes_]
    probabilities = {c: float(p) for c, p in zip(classes, proba)}
    return Classification(max(probabilities, key=probabilities.get), probabilities)


def check_confidence(result: Classification, min_confidence: float):
    """Raise LowConfidence naming the top two labels below ``min_confidence``."""
    (a, pa), (b, pb) = result.top_two()
    if pa < min_confidence:
        raise LowConfidence(f"not confident enough to act: {a} {pa:.2f}, {b} {pb:.2f} "
                            f"(below --min-confidence {min_confidence:.2f}); give --task to override")


def task_parameters(demo, task, calibration):
    """The task's parameters from the demonstration, in the robot's world."""
    from classification.task_parameters import extract_task_parameters, to_world
    return to_world(extract_task_parameters(demo, task), calibration)


def parameters_as_json(params) -> dict:
    """A JSON-able view of task parameters (positions m, yaws rad, turns)."""
    out = {}
    for f in dataclasses.fields(params):
        v = getattr(params, f.name)
        if hasattr(v, "position"):
            out[f.name] = dict(position=[float(x) for x in v.position], yaw=float(v.yaw),
                               frame=v.frame)
        elif isinstance(v, np.ndarray):
            out[f.name] = [float(x) for x in v]
        else:
            out[f.name] = float(v)
    return out


def prepare_task(task, estimate, truth=None, scenario_file=None):
    """(config, reset options) of ``task`` from the demonstration's parameters."""
    from diagrams.tasks import TASKS, load_task_config
    config = load_task_config(task, scenario_file)
    limits.check_task_parameters(estimate, "the demonstration's")   # before any scene is built
    limits.check_task_parameters(truth, "the demonstration's true")
    return TASKS[task].from_demonstration(config, estimate, truth)


def perform(task, config, reset_options, seed=0, meshcat=None, record=None,
            builder_options=None):
    """Build the task's diagram with the policy its config names (``builder_options``,
    default: TaskSpec.perform_options of ``config``), run one seeded episode;
    returns (record, episode)."""
    from diagrams.episode import TaskEpisode, run_episode
    from diagrams.tasks import TASKS
    if builder_options is None:
        builder_options = TASKS[task].perform_options(config)
    episode = TaskEpisode(task, config, meshcat, **builder_options)
    if record:
        episode.task.visualizer.StartRecording()
    result = run_episode(episode, None, seed, **reset_options)
    return result, episode
