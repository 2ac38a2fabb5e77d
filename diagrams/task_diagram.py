"""What every task's diagram builder returns."""

from dataclasses import dataclass

import numpy as np

from diagrams.compliant import AddVisualizers, CompliantStack
from models import limits


@dataclass
class TaskDiagram:
    """A task Diagram and handles: the compliant stack (station, controller,
    sub-stepper) and the Meshcat visualizer (None without Meshcat). Task
    modules subclass it with handles to their own systems.

    Every task diagram exports ``success`` (1 once the task is achieved, true
    state), ``done`` (1 once the episode is over: success or the policy has
    finished), ``reward``, ``step_done`` and ``contact_results``.

    ``estimate_system`` holds the task's Estimate (what its policy is told at
    reset) as its numeric parameter ``estimate_parameter``; ``takes_residual``:
    the diagram has an ``a_l`` input (6, residual action in [-1, 1]) that the
    episode's policy gives each step; ``computes_residual``: a residual policy
    inside the diagram computes ``a_l`` (exported as an output)."""
    diagram: object
    stack: CompliantStack
    visualizer: object = None
    estimate_system: object = None
    estimate_parameter: int = 0
    takes_residual: bool = False
    computes_residual: bool = False


def SetEstimate(task: TaskDiagram, context, estimate) -> None:
    """Tell the task's policy its Estimate (a dataclass with ``vector()``) in
    the root ``context``: the one numeric parameter that holds it."""
    system = task.estimate_system
    system.GetMyMutableContextFromRoot(context).get_mutable_numeric_parameter(
        task.estimate_parameter).SetFromVector(estimate.vector())


def GivenEstimate(drawn, given=None):
    """The Estimate a task's reset tells its policy: ``given`` (the reset's
    ``estimate``, of ``drawn``'s type) where it has a value and ``drawn``
    (the truth plus the errors drawn at reset) where it has none: None gives
    none, a NaN component none of that component (e.g. the nut's yaw, which
    a demonstration does not show). ValueError for another type."""
    if given is None:
        return drawn
    if type(given) is not type(drawn):
        raise ValueError(f"estimate must be a {type(drawn).__name__}, not a "
                         f"{type(given).__name__}")
    v = given.vector()
    return type(drawn).from_vector(np.where(np.isnan(v), drawn.vector(), v))


def GetEstimate(task: TaskDiagram, context, estimate_type):
    """The Estimate that the task's policy holds in the root ``context``."""
    system = task.estimate_system
    return estimate_type.from_vector(system.GetMyContextFromRoot(context).get_numeric_parameter(
        task.estimate_parameter).value())


def require(config, ok: bool, name: str, why: str) -> None:
    """Raise ValueError naming ``Config.field = value`` and why, unless ``ok``."""
    if not ok:
        raise ValueError(f"{type(config).__name__}.{name} = {getattr(config, name)!r}: {why}")


def check_scenario(config, scene_type, grasp_type=None, why: str = "") -> None:
    """Validate a task config's scenario and check its scene (and grasp) type."""
    config.scenario.validate()
    name = type(config).__name__
    limits.check_finite(config)            # NaN/inf in any task field (models/limits.py)
    if hasattr(config, "horizon"):
        limits.check(name, "horizon", config.horizon, limits.HORIZON, integer=True)
    if not isinstance(config.scenario.scene, scene_type):
        raise ValueError(f"{name}.scenario.scene must be a !{scene_type.__name__}")
    if grasp_type is not None and not isinstance(config.scenario.grasp, grasp_type):
        raise ValueError(f"{name}.scenario.grasp must be a !{grasp_type.__name__}{why}")


def draw_estimate_error(xy_radius: float, yaw_bound: float, rng):
    """An estimate's error: (dx, dy) uniform in a disk of ``xy_radius`` (m),
    dyaw uniform in [-yaw_bound, yaw_bound] (rad; not drawn when 0)."""
    r = xy_radius * np.sqrt(rng.uniform())
    th = rng.uniform(0, 2 * np.pi)
    yaw = rng.uniform(-yaw_bound, yaw_bound) if yaw_bound > 0 else 0.0
    return r * np.cos(th), r * np.sin(th), yaw


def FinishTaskDiagram(builder, stack: CompliantStack, scenario, meshcat, name: str,
                      station_outputs=("contact_results", "panda_state")):
    """Export what every task diagram exports (``step_done`` and the station's
    ``station_outputs``), add the visualizers with Meshcat, build and name it.
    Returns (diagram, visualizer or None)."""
    builder.ExportOutput(stack.substepper.GetOutputPort("step_done"), "step_done")
    for port in station_outputs:
        builder.ExportOutput(stack.station_system.GetOutputPort(port), port)
    visualizer = AddVisualizers(builder, stack, scenario, meshcat) if meshcat else None
    diagram = builder.Build()
    diagram.set_name(name)
    return diagram, visualizer
