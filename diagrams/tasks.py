"""The task registry, keyed by the classifier's labels (classification.labels).

Each entry is one keyword-built :class:`TaskSpec` that declares everything the
rest of the product needs to serve a task: its config type and the YAML tag
that names it, its builder, seeded reset, record and the mapping from a
demonstration, its ``Estimate`` type, the config fields that the shared
``--pose-error``/``--yaw-error`` set, the info ports that the episode runner
reads, its shipped scenario, the policies its scenario can name and how
each runs, and its display order. Adding a
primitive is one task module and one entry here; the episode runner
(diagrams.episode), the gym environment (diagrams.gym_env), the runtime
library (frontend.runtime) and the apps serve every entry and keep no
per-task table of their own."""

from dataclasses import dataclass
from pathlib import Path
from typing import Callable

import numpy as np

from diagrams import peg_in_hole, pick_and_place, screw

SCENARIOS = Path(__file__).resolve().parents[1] / "models" / "scenarios"


@dataclass(frozen=True)
class InfoPort:
    """An output port of a task diagram that the episode runner reports in a
    step's info: ``kind`` bool, int, float or "vector" (a float for a port of
    size 1, else an array); ``proposed``: read before the step (what the
    policies propose for it) rather than after it. ``key`` is its name in the
    info (default: the port's)."""
    port: str
    kind: object = float
    key: str = None
    proposed: bool = False

    @property
    def name(self) -> str:
        return self.key or self.port

    def read(self, value) -> object:
        """The info value of the port's value ``value`` (a vector)."""
        v = np.array(value)
        if self.kind == "vector":
            return float(v[0]) if v.size == 1 else v
        return self.kind(v[0])


def no_options(config) -> dict:
    """The perform options of a task whose diagram holds its one policy: none."""
    return {}


@dataclass(frozen=True)
class StandardEpisode:
    """The seeded episode of a task that the benchmarks time (apps.bench_sim
    --task, diagrams.physics_floor): its seed and the estimate errors its
    reset draws (m: disk radius; rad: bound), set in the task's
    ``TaskSpec.error_fields``; with the task's default policy."""
    seed: int
    pose_error: float
    yaw_error: float


@dataclass(frozen=True, kw_only=True)
class TaskSpec:
    """Everything that the episode runner, the gym environment, the runtime
    library and the apps know of one task."""
    name: str
    #: The task's config dataclass (``scenario``, ``horizon``, ``validate()``).
    config_type: type
    #: The YAML tag at the top of the task's scenario files (``!PegInHole``).
    tag: str
    #: make(config, meshcat=None, **options) -> TaskDiagram
    make: Callable
    #: reset(task_diagram, config, context, rng, estimate=None, **options) -> dict of
    #: what else was drawn. It tells the policy the truth plus the errors it draws, or
    #: ``estimate`` (an estimate_type) where that gives a value
    #: (diagrams.task_diagram.GivenEstimate), through diagrams.task_diagram.SetEstimate;
    #: the episode runner records it as ``estimate`` (its vector), the reset option
    #: that, with the seed and the config, reproduces the episode.
    reset: Callable
    #: record(task_diagram, context, drawn) -> dict of task-specific results
    record: Callable
    #: from_demonstration(config, estimate, truth=None) -> (config, reset options):
    #: the task's parameters taken from a demonstration (world frame).
    from_demonstration: Callable
    #: The dataclass of what the task's policy is told at reset (``vector()``,
    #: ``from_vector()``): one numeric parameter of one system of its diagram.
    estimate_type: type
    #: The reset's options besides ``estimate`` (which every task's reset takes):
    #: e.g. pick-and-place's ``layout``, the truth a demonstration lays out.
    reset_options: tuple = ()
    #: (old option, what to give now) of the reset's renamed options: refused,
    #: naming the new one (check_reset_options).
    renamed_reset: tuple = ()
    #: The shipped scenario (a YAML file of config_type, tagged ``!tag``).
    scenario_file: Path
    #: The config fields that --pose-error (m, disk radius) and --yaw-error
    #: (rad, bound) set: the estimate errors drawn at reset.
    error_fields: tuple = ("pose_error", "yaw_error")
    #: The info ports of a step (diagrams.episode.TaskEpisode.step).
    info: tuple = ()
    #: The output port of what a residual policy observes (None: it observes nothing).
    observation_port: str = None
    #: perform_options(config) -> builder options with which the task runs on
    #: its own: the policies its config names (or its only ones) inside the
    #: diagram; ValueError where the config's policy cannot run in it.
    perform_options: Callable = no_options
    #: The policy names the task's config may name in its ``policy`` field
    #: (empty: the task has one policy and its config names none).
    policies: tuple = ()
    #: default_policy() -> the policy (reset(seed), __call__(obs) -> a_l) that
    #: drives a diagram built without perform options that takes a residual.
    default_policy: Callable = None
    #: (old key, new key) of the config's renamed top-level fields: a scenario file
    #: that still uses an old key is refused, naming the new one.
    renamed: tuple = ()
    #: The classifier label whose task parameters a demonstration gives it.
    parameters: str = None
    #: The episode the benchmarks time: the conditions of the task's documented figures.
    standard_episode: StandardEpisode = None
    #: Where the task comes in listings and demonstrations (lowest first); it
    #: also places each task's seed block in apps.bench_reproduce.
    order: int = 100

    @property
    def from_demo(self) -> Callable:
        """Deprecated name of from_demonstration."""
        return self.from_demonstration

    @property
    def parameters_label(self) -> str:
        return self.parameters or self.name


_PEG_INFO = (InfoPort("a_n", "vector", proposed=True),
             InfoPort("lambda", "vector", key="lam_step", proposed=True),
             InfoPort("slipped", bool), InfoPort("region", int), InfoPort("lambda", float, key="lam"))
_PICK_INFO = (InfoPort("phase", "vector", key="phase_step", proposed=True),
              InfoPort("dropped", bool), InfoPort("phase", int))
_SCREW_INFO = (InfoPort("phase", "vector", key="phase_step", proposed=True),
               InfoPort("phase", int))

TASKS = {
    "pick_and_place": TaskSpec(
        name="pick_and_place", config_type=pick_and_place.PickAndPlaceConfig,
        tag="PickAndPlace", make=pick_and_place.MakePickAndPlace,
        reset=pick_and_place.ResetPickAndPlace, record=pick_and_place.PickAndPlaceRecord,
        from_demonstration=pick_and_place.FromDemonstration,
        estimate_type=pick_and_place.PickAndPlaceEstimate, reset_options=("layout",),
        renamed_reset=(("estimates", "estimate (a PickAndPlaceEstimate)"),),
        scenario_file=SCENARIOS / "pick_and_place.yaml", info=_PICK_INFO,
        # docs/tasks.md: 5 mm / 5 degrees from seed 0
        standard_episode=StandardEpisode(seed=0, pose_error=0.005, yaw_error=0.0873), order=0),
    "peg_in_hole": TaskSpec(
        name="peg_in_hole", config_type=peg_in_hole.PegInHoleConfig, tag="PegInHole",
        make=peg_in_hole.MakePegInHole, reset=peg_in_hole.ResetPegInHole,
        record=peg_in_hole.PegInHoleRecord, from_demonstration=peg_in_hole.FromDemonstration,
        estimate_type=peg_in_hole.PegInHoleEstimate,
        renamed_reset=(("hole_error", "estimate=PegInHoleEstimate(dx, dy, 0, dyaw)"),),
        scenario_file=SCENARIOS / "peg_in_hole.yaml",
        error_fields=("hole_xy_error", "hole_yaw_error"), info=_PEG_INFO,
        observation_port="observations",
        perform_options=peg_in_hole.PerformOptions, policies=peg_in_hole.POLICIES,
        default_policy=peg_in_hole.ZeroResidual,
        # docs/throughput.md: the standard seeds from 100000 at an 8 mm hole error
        standard_episode=StandardEpisode(seed=100000, pose_error=0.008, yaw_error=0.0),
        order=1),
    "screw": TaskSpec(
        name="screw", config_type=screw.ScrewConfig, tag="Screw", make=screw.MakeScrew,
        reset=screw.ResetScrew, record=screw.ScrewRecord,
        from_demonstration=screw.FromDemonstration, estimate_type=screw.ScrewEstimate,
        renamed_reset=(("bolt_xy_error", "estimate=ScrewEstimate([x, y, nan], nan), the "
                                         "bolt's estimated axis (m, W)"),),
        scenario_file=SCENARIOS / "screw.yaml", info=_SCREW_INFO,
        renamed=(("grasp_force", "squeeze_force"),),
        # docs/screw.md: 2 mm / 10 degrees from seed 0
        standard_episode=StandardEpisode(seed=0, pose_error=0.002, yaw_error=0.174533), order=2),
}


def ordered(tasks=None) -> list:
    """The names of ``tasks`` (default: every registered task) in display order."""
    names = TASKS if tasks is None else tasks
    return sorted(names, key=lambda t: (TASKS[t].order, t))


def _top_node(path=None, data=None):
    """The top node of a YAML file or text (None for an empty one); ValueError
    naming the file for YAML that does not parse."""
    import yaml

    from d2a_io.yaml_check import checked_yaml_text
    where = path or "YAML"
    # a regular file within the size limit, nesting bounded: checked before yaml reads it
    text = checked_yaml_text(None if data is not None else path, data, str(where))
    try:
        return yaml.compose(text)
    except (OSError, UnicodeDecodeError, yaml.YAMLError) as e:
        raise ValueError(f"{where}: {' '.join(str(e).split())}") from None


def file_tag(path=None, data=None):
    """The tag at the top of a YAML file or text (``PegInHole`` for a file that
    starts ``!PegInHole``), or None for an untagged one; ValueError naming the
    file for YAML that does not parse."""
    node = _top_node(path, data)
    if node is None or not node.tag.startswith("!"):
        return None
    return node.tag[1:]


def check_renamed_keys(task: str, path=None, data=None) -> None:
    """Refuse a scenario file or text of ``task`` that uses a top-level key the
    task has renamed (TaskSpec.renamed), naming the new key (ValueError)."""
    import yaml
    renamed = dict(TASKS[task].renamed)
    node = _top_node(path, data) if renamed else None
    if not isinstance(node, yaml.MappingNode):
        return
    for key, _ in node.value:
        if isinstance(key, yaml.ScalarNode) and key.value in renamed:
            raise ValueError(f"{path or 'YAML'}: {key.value} is now {renamed[key.value]} "
                             f"(rename the key; {TASKS[task].config_type.__name__})")


def check_reset_options(task: str, options: dict) -> None:
    """Refuse reset options that ``task``'s reset does not take (ValueError,
    one line): a renamed one (TaskSpec.renamed_reset) naming what to give
    now, an unknown one naming those it takes. (An ``estimate`` of another
    type than the task's is refused where it is used:
    diagrams.task_diagram.GivenEstimate.)"""
    spec = TASKS[task]
    renamed = dict(spec.renamed_reset)
    takes = ("estimate",) + tuple(spec.reset_options)
    for key, value in options.items():
        if key in renamed:
            raise ValueError(f"{task} reset option {key} is now {renamed[key]}")
        if key not in takes:
            raise ValueError(f"{task} reset takes no option {key!r} (it takes {', '.join(takes)})")


def task_of_file(path) -> str:
    """The task that a scenario file names by its top-level tag; ValueError
    for an untagged file or an unknown tag."""
    tag = file_tag(path)
    for name, spec in TASKS.items():
        if spec.tag == tag:
            return name
    tags = ", ".join(f"!{s.tag}" for s in TASKS.values())
    if tag is None:
        raise ValueError(f"{path}: names no task (start the file with one of {tags})")
    raise ValueError(f"{path}: !{tag} is not a task's tag (one of {tags})")


def load_task_config(task: str, path=None, data=None):
    """The task's config from a YAML file or text (default: its shipped
    scenario), validated. A file tagged for another task is refused, naming
    both tags; an untagged file is read as the task's. Raises ValueError
    naming the file and field on bad input."""
    from diagrams.scenario import load_yaml
    if task not in TASKS:
        raise ValueError(f"unknown task {task!r}; choose one of {ordered()}")
    spec = TASKS[task]
    if data is None:
        path = str(path or spec.scenario_file)
    tag = file_tag(path, data)
    if tag is not None and tag != spec.tag:
        raise ValueError(f"{path or 'YAML'}: a !{tag} scenario, not a {task} one (!{spec.tag})")
    check_renamed_keys(task, path, data)
    config = load_yaml(spec.config_type, path=path if data is None else None, data=data)
    return config.validate()
