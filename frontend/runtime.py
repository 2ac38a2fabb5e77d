"""The runtime as a library: what the apps do, callable from Python with typed
arguments and no argparse.

* :func:`RunEpisodes` ``(task, config, seeds, workers=1)``: seeded episodes of any
  registered task, serially here or across Ray actors (training.parallel); both
  paths run each episode with the one function ``diagrams.episode.run_episode``
  and return its one record type (a dict: the fields every task has, then the
  task's ``TaskSpec.record`` and what its reset drew), in seed order.
* :func:`Summarize`: success rate, steps, times and contact figures over records.
* :func:`Reproduce` ``(ReproduceRequest) -> ReproduceResult``: a demonstration
  classified, refused below a confidence or performed with the parameters taken
  from it.
* :func:`BenchReproduce`: held-out synthetic demonstrations through Reproduce.
"""

from __future__ import annotations

import contextlib
import dataclasses
import sys
import time
from dataclasses import dataclass, field

import numpy as np

#: The recording's table frame T in the robot's world when none is given: 0.6 m
#: in front of the robot, so that every synthetic demonstration maps into reach.
DEFAULT_TABLE_FRAME = dict(xyz=[0.6, 0.0, 0.0], rpy=[0.0, 0.0, 0.0])


# ---------------------------------------------------------------------------------------
# episodes


@dataclass
class EpisodeRuns:
    """What RunEpisodes returns: the episode records in seed order, whether
    Ctrl-C stopped the run early, and the Meshcat visualizer of a serial run
    (None otherwise; with ``record`` it is recording)."""
    records: list
    interrupted: bool = False
    visualizer: object = None

    def __iter__(self):            # records, interrupted = RunEpisodes(...)
        return iter((self.records, self.interrupted))


def RunEpisodes(task: str, config=None, seeds=(0,), workers: int = 1, *, policy=None,
                builder_options: dict | None = None, meshcat=None, record: bool = False,
                desc: str | None = None, ray=None, progress: bool = True) -> EpisodeRuns:
    """Run one seeded episode of ``task`` per seed of ``seeds``.

    ``config``: the task's config (its shipped scenario when None);
    ``builder_options``: go to the task's builder (None: the task's
    ``perform_options`` of ``config``, the policies it names inside the
    diagram; ``{}``: the bare diagram); ``policy`` (reset(seed), __call__(obs) -> a_l) drives a
    diagram that takes a residual (None: the task's ``default_policy``).
    ``workers`` > 1: across that many Ray actors (training.parallel) of the
    session ``ray``, or of a local Ray instance of ``workers`` CPUs started
    here; the records are the serial run's but for their wall time. With
    ``record`` the serial run's Meshcat recording is started (the caller
    saves it from ``visualizer``). Ctrl-C stops after the finished episodes."""
    from diagrams.tasks import TASKS, load_task_config
    seeds = [int(s) for s in seeds]
    if config is None:
        config = load_task_config(task)
    if builder_options is None:
        builder_options = TASKS[task].perform_options(config)
    if workers > 1:
        if meshcat is not None or record:
            raise ValueError("workers > 1 runs episodes in other processes: no Meshcat")
        from training.parallel import ray_session, run_episodes as run_parallel
        with contextlib.nullcontext(ray) if ray is not None else ray_session(workers) as session:
            records, interrupted = run_parallel(session, task, config, seeds, workers,
                                                policy=policy, desc=desc, **builder_options)
        return EpisodeRuns(records, interrupted)
    from diagrams.episode import TaskEpisode, run_episode
    episode = TaskEpisode(task, config, meshcat, **builder_options)
    visualizer = episode.task.visualizer
    if record:
        visualizer.StartRecording()
    records, interrupted = [], False
    bar = None
    if progress:
        from tqdm import tqdm
        bar = tqdm(total=len(seeds), desc=desc or task, unit="ep", file=sys.stderr)
    try:
        for s in seeds:
            records.append(run_episode(episode, policy, s))
            if bar is not None:
                bar.update(1)
                bar.set_postfix(success=f"{np.mean([r['success'] for r in records]):.2f}")
    except KeyboardInterrupt:
        interrupted = True
    finally:
        if bar is not None:
            bar.close()
    return EpisodeRuns(records, interrupted, visualizer)


def Summarize(records, interrupted: bool = False) -> dict:
    """Success rate, steps, times and contact figures over episode records."""
    ok = [r for r in records if r["success"]]
    sim = sum(r["sim_s"] for r in records)
    wall = sum(r["wall_s"] for r in records)
    n = len(records)
    out = dict(n_episodes=n, success_rate=len(ok) / n if n else None,
               mean_steps=float(np.mean([r["steps"] for r in records])) if n else None,
               mean_steps_successful=float(np.mean([r["steps"] for r in ok])) if ok else None,
               mean_sim_s=sim / n if n else None, mean_wall_s=wall / n if n else None,
               rtf=sim / wall if wall > 0 else None,
               max_contact_force_n=float(max(r["max_contact_force_n"] for r in records)) if n else None,
               slip_count=int(sum(r["slip_steps"] > 0 for r in records)),
               drop_count=int(sum(r["drop_steps"] > 0 for r in records)),
               records=records)
    if interrupted:
        out["interrupted"] = True
    return out


def SummaryLine(name: str, summary: dict) -> str:
    """One line for a person: success rate, episodes, steps, wall time, rtf."""
    return (f"{name}: success {summary['success_rate']:.2%} over {summary['n_episodes']} "
            f"episodes, mean steps {summary['mean_steps']:.1f}, {summary['mean_wall_s']:.2f} s "
            f"wall per episode, rtf {summary['rtf']:.2f}")


def WithErrors(task: str, config, pose_error=None, yaw_error=None, horizon=None):
    """The task's config with its estimate errors (``pose_error`` m, disk
    radius; ``yaw_error`` rad, bound: the fields its TaskSpec declares) and
    horizon replaced where given, validated (ValueError naming the field)."""
    from diagrams.tasks import TASKS
    changes = {name: v for name, v in zip(TASKS[task].error_fields, (pose_error, yaw_error))
               if v is not None}
    if horizon is not None:
        changes["horizon"] = horizon
    return dataclasses.replace(config, **changes).validate()


def ErrorsOf(task: str, config) -> dict:
    """The config's estimate errors under their field names (for a report)."""
    from diagrams.tasks import TASKS
    return {k: getattr(config, k) for k in TASKS[task].error_fields}


# ---------------------------------------------------------------------------------------
# reproduce


def DefaultTableFrame():
    """The table frame of DEFAULT_TABLE_FRAME (classification.task_parameters.TableFrame)."""
    from classification.task_parameters import TableFrame
    return TableFrame(**DEFAULT_TABLE_FRAME).validate()


def LoadTableFrame(path=None):
    """The recording's table frame in the robot's world from YAML (``xyz`` m,
    ``rpy`` rad, or a ``calibration:`` entry of a file); the default without
    a path. ValueError naming the file on bad input."""
    if not path:
        return DefaultTableFrame()
    import yaml

    from classification.task_parameters import load_table_frame
    from d2a_io.yaml_check import checked_yaml_text
    try:
        text = checked_yaml_text(path, where=str(path))
        tree = yaml.safe_load(text)
    except (yaml.YAMLError, UnicodeDecodeError) as e:
        raise ValueError(f"{path}: not YAML ({' '.join(str(e).split())})") from None
    child = "calibration" if isinstance(tree, dict) and "calibration" in tree else None
    try:
        return load_table_frame(data=text, child_name=child)
    except (RuntimeError, ValueError, TypeError) as e:
        raise ValueError(f"{path}: {' '.join(str(e).split())}") from None


@dataclass
class ReproduceRequest:
    """What to reproduce and how.

    ``demonstration``: the demonstration in memory (read, synthesized or
    extracted from a recording), or ``demo_path``: a CSV, NPZ or .ts file of
    one, read and validated here; ``source`` names it in messages (default:
    the path). ``model``: a classifier model file (None: the calibrated
    default model). ``task``: perform this task whatever the label (no
    refusal). Below ``min_confidence`` the request is refused. ``table_frame``:
    the recording's table frame in the world (None: the default).
    ``only_label``: perform only if the classifier says this label (a
    benchmark's truth). ``truth``: task parameters in the world that lay the
    scene out (synthetic demonstrations). ``plan_only``: stop before the
    simulation. ``scenarios``: {task: scenario YAML file} (ScenarioFiles): the
    chosen task is configured from its file there, else from its shipped
    scenario; the file names the policy that performs it (peg-in-hole's
    ``policy:``). ``record``: record the episode in Meshcat. ``graphviz``: put
    the chosen task's diagram (the one that ran, or would run) in the result
    as Graphviz text. ``hardware``: a
    diagrams.scenario.HardwareConfig: perform on the hardware station (its
    ``station`` "rehearsal": against the simulated driver in this process)."""
    demonstration: object = None
    demo_path: str | None = None
    source: str | None = None
    model: str | None = None
    task: str | None = None
    min_confidence: float | None = None
    table_frame: object = None
    only_label: str | None = None
    truth: object = None
    seed: int = 0
    plan_only: bool = False
    record: bool = False
    graphviz: bool = False
    hardware: object = None
    max_gap: int | None = None
    extraction: dict | None = None
    scenarios: dict | None = None


@dataclass
class ReproduceResult:
    """The outcome: the label and its probabilities, the top two, whether it
    was refused (``refusal`` says why), the task performed (``overridden``
    when the request named it), the scenario file it was configured from
    (None: its shipped one), the parameters taken from the demonstration,
    and the episode's record (None when not performed)."""
    source: str
    label: str
    probabilities: dict
    top_two: list
    refused: bool = False
    refusal: str | None = None
    task: str | None = None
    overridden: bool = False
    scenario: str | None = None
    parameters: dict | None = None
    extraction: dict | None = None
    success: bool | None = None
    steps: int = 0
    wall_s: float = 0.0
    episode: dict | None = None
    graphviz: str | None = None
    visualizer: object = None
    error: str | None = None

    @property
    def performed(self) -> bool:
        return self.episode is not None

    def as_json(self) -> dict:
        """The outcome as apps.reproduce writes it."""
        out = dict(file=self.source, label=self.label, probabilities=self.probabilities,
                   task=self.task, overridden=self.overridden, parameters=self.parameters)
        if self.scenario is not None:
            out["scenario"] = self.scenario
        if self.extraction is not None:
            out["extraction"] = self.extraction
        out.update(success=self.success, steps=self.steps, wall_s=self.wall_s)
        if self.episode is not None:
            out["episode"] = self.episode
        return out


def Reproduce(request: ReproduceRequest, classifier=None, meshcat=None, log=None) -> ReproduceResult:
    """Classify the demonstration, refuse below the confidence (unless the
    request names the task), take the task's parameters from it, build the
    diagram its label chooses and perform one seeded episode. ``log(message)``
    hears what a person would be told (the label, the outcome). Raises
    DemonstrationError (a ValueError) for a bad demonstration file and
    ``error`` in the result says why the task's parameters could not be taken
    from it (TaskParameterError) or were refused by the task."""
    from classification.probability_calibration import DEFAULT_MIN_CONFIDENCE
    from frontend import pipeline
    t0 = time.perf_counter()
    log = log or (lambda message: None)
    demo = request.demonstration
    if demo is None:
        demo = pipeline.read_demonstration(request.demo_path, max_gap=request.max_gap)
    source = str(request.source or request.demo_path)
    classifier = classifier or pipeline.load_classifier(
        request.model, progress=lambda m: print(m, file=sys.stderr))
    classified = pipeline.classify(classifier, demo)
    top = classified.top_two()
    (label, p), _ = top
    log(f"{source}: {label} (p = {p:.3f})")
    result = ReproduceResult(source=source, label=label, probabilities=classified.probabilities,
                             top_two=top, extraction=request.extraction,
                             overridden=request.task is not None)
    min_confidence = DEFAULT_MIN_CONFIDENCE if request.min_confidence is None \
        else request.min_confidence
    if request.task is None:
        try:
            pipeline.check_confidence(classified, min_confidence)
        except pipeline.LowConfidence as e:
            result.refused, result.refusal = True, str(e)
            result.wall_s = time.perf_counter() - t0
            return result
    task = request.task or label
    result.task = task
    if request.only_label is not None and label != request.only_label:
        result.wall_s = time.perf_counter() - t0
        return result
    table_frame = request.table_frame if request.table_frame is not None else DefaultTableFrame()
    from diagrams.tasks import TASKS
    result.scenario = (request.scenarios or {}).get(task)
    if result.scenario is not None:
        log(f"{task}: scenario {result.scenario}")
    for other, path in (request.scenarios or {}).items():
        if other != task:
            log(f"{path}: a {other} scenario, not used ({task} is performed)")
    try:
        estimate = pipeline.task_parameters(demo, TASKS[task].parameters_label, table_frame)
        result.parameters = pipeline.parameters_as_json(estimate)
        config, options = pipeline.prepare_task(task, estimate, request.truth, result.scenario)
        if request.hardware is not None:
            import dataclasses
            from diagrams.hardware_station import describe_connection
            config = dataclasses.replace(config, scenario=dataclasses.replace(
                config.scenario, hardware=request.hardware).validate())
            log(describe_connection(config.scenario))
        builder_options = TASKS[task].perform_options(config)   # the policy the config names
    except ValueError as e:        # TaskParameterError, or parameters the task refuses
        result.error = str(e)
        result.wall_s = time.perf_counter() - t0
        return result
    if request.plan_only:
        if request.graphviz:
            result.graphviz = TASKS[task].make(config, **builder_options).diagram.GetGraphvizString(
                max_depth=1)
        log(f"planned {task} (not simulated)")
        result.wall_s = time.perf_counter() - t0
        return result
    record, episode = pipeline.perform(task, config, options, request.seed, meshcat,
                                       request.record, builder_options=builder_options)
    if request.graphviz:
        result.graphviz = episode.diagram.GetGraphvizString(max_depth=1)
    result.visualizer = episode.task.visualizer
    log(f"performed {task}: {'success' if record['success'] else 'failure'} in "
        f"{record['steps']} steps, {record['wall_s']:.1f} s wall")
    result.success, result.steps, result.episode = record["success"], record["steps"], record
    result.wall_s = time.perf_counter() - t0
    return result


def ScenarioFiles(paths) -> dict:
    """{task: path} of scenario files for ReproduceRequest.scenarios: each file
    names its task by its top-level tag and is loaded and validated here (its
    policy among those the task can run, TaskSpec.perform_options). ValueError
    naming the file for an untagged file, an unknown tag, a bad field or a
    second file of one task."""
    from pathlib import Path

    from diagrams.tasks import TASKS, load_task_config, task_of_file
    out = {}
    for path in [paths] if isinstance(paths, (str, Path)) else paths or ():
        path = str(path)
        try:
            task = task_of_file(path)
            if task in out:
                raise ValueError(f"a second {task} scenario (the first: {out[task]})")
            TASKS[task].perform_options(load_task_config(task, path))
        except ValueError as e:
            message = " ".join(str(e).split())
            raise ValueError(message if message.startswith(path) else f"{path}: {message}") \
                from None
        out[task] = path
    return out


def DemonstratedTasks() -> list:
    """The registered tasks that the classifier can name, in display order."""
    from classification.labels import LABELS
    from diagrams.tasks import ordered
    return [t for t in ordered() if t in LABELS]


# ---------------------------------------------------------------------------------------
# the front end's benchmark

#: Each primitive's block of demonstration seeds is this wide (TaskSpec.order picks it).
SEED_BLOCK = 1000


def BenchOne(task: str, seed: int, classifier, table_frame, min_confidence: float) -> dict:
    """One held-out synthetic demonstration of ``task`` (seed ``seed``)
    classified, refused or performed (with the synthesizer's truth laying the
    scene out, the policies seeing the demonstration's estimates); its record."""
    from classification.synthesize import SynthesisConfig, synthesize_with_truth
    from classification.task_parameters import to_world
    from frontend import pipeline
    demo, truth = synthesize_with_truth(task, seed, SynthesisConfig())
    request = ReproduceRequest(demonstration=pipeline.as_read(demo), source=f"{task}/{seed}",
                               min_confidence=min_confidence, table_frame=table_frame,
                               only_label=task, truth=to_world(truth, table_frame), seed=seed)
    record = dict(true_label=task, seed=seed, label=None, probability=None, second=None,
                  second_probability=None, refused=False, success=False, steps=0, wall_s=0.0,
                  error=None)
    result = Reproduce(request, classifier)
    (label, p), (second, p2) = result.top_two
    record.update(label=label, probability=p, second=second, second_probability=p2,
                  refused=result.refused, error=result.error)
    if result.performed:
        e = result.episode
        record.update(success=e["success"], steps=e["steps"], wall_s=e["wall_s"], episode=e)
    return record


def SummarizeBench(records) -> dict:
    """Label accuracy, refusals, success of the right primitive, the confusion
    table (rows: truth) and the failures by cause over BenchOne records."""
    tasks = sorted({r["true_label"] for r in records})
    confusion = {t: {u: 0 for u in tasks + ["refused"]} for t in tasks}
    causes = {"wrong_label": 0, "refused": 0, "task_failed": 0}
    for r in records:
        confusion[r["true_label"]]["refused" if r["refused"] else r["label"]] += 1
        if r["refused"]:
            causes["refused"] += 1
        elif r["label"] != r["true_label"]:
            causes["wrong_label"] += 1
        elif not r["success"]:
            causes["task_failed"] += 1
    n = len(records)
    right = [r for r in records if r["label"] == r["true_label"]]
    ok = [r for r in records if r["success"] and not r["refused"] and r["label"] == r["true_label"]]
    per_task = {t: sum(1 for r in ok if r["true_label"] == t) /
                max(1, sum(1 for r in records if r["true_label"] == t)) for t in tasks}
    return dict(n=n, label_accuracy=len(right) / n, refusals=causes["refused"],
                right_primitive_performed=len(ok) / n, per_task_success=per_task,
                confusion=confusion, failures_by_cause=causes)


def BenchSeed(task: str, first_seed: int, k: int) -> int:
    """The seed of the k-th demonstration of ``task``: each primitive its own
    block (by its TaskSpec.order), so that adding one changes no other."""
    from diagrams.tasks import TASKS
    return first_seed + SEED_BLOCK * TASKS[task].order + k
