"""Success as the robot can tell it by itself, per task (what hardware
judges by), beside each task's truth-based ``success``.

``MeasuredSuccessSystem(task, task_diagram, config)`` makes the task's
measured-success LeafSystem for a task diagram; ``MeasuredSuccess(episode)``
evaluates it on a running TaskEpisode from measurable signals only (the
controller's X_WC from the joints and the grasp model, the hand width), so
that simulation and hardware judge alike.

Done: peg_in_hole (systems.peg_in_hole.measured_insertion). Not done:
pick_and_place and screw (see docs/hardware.md)."""

from models.scenes.peg_hole import X_WH

#: How far the pads may have closed below the peg's diameter while holding it
#: (m): the simulated pads squeeze a 50 mm peg to 47.5 mm at 60 N (measured,
#: docs/hardware.md); a hand that lost the peg closes to 0.
PAD_SQUEEZE = 0.005


def MeasuredSuccessSystem(task: str, task_diagram, config):
    if task == "peg_in_hole":
        from diagrams.scenario import FingerGrasp
        from systems.peg_in_hole.measured_insertion import MeasuredInsertion
        scene = config.scene
        held = (scene.peg_diameter - PAD_SQUEEZE
                if isinstance(config.scenario.grasp, FingerGrasp) else None)
        # The estimate's hole bottom: the hole's xy error leaves its height.
        return MeasuredInsertion(X_WH(scene).translation()[2],
                                 tolerance=config.success_tolerance, held_width_min=held)
    raise NotImplementedError(f"{task}: no measured success yet")


def MeasuredSuccess(episode) -> bool:
    """The task's measured success now, on a TaskEpisode (its own context)."""
    system = getattr(episode, "_measured_success", None)
    if system is None:
        system = episode._measured_success = MeasuredSuccessSystem(
            episode.spec.name, episode.task, episode.config)
        episode._measured_context = system.CreateDefaultContext()
    context = episode._measured_context
    stack = episode.task.stack
    X_WC = stack.controller.GetOutputPort("X_WC").Eval(
        stack.controller.GetMyContextFromRoot(episode.context))
    system.GetInputPort("X_WC").FixValue(context, X_WC)
    if system.HasInputPort("gripper_state"):
        station = stack.station_system
        system.GetInputPort("gripper_state").FixValue(context, station.GetOutputPort(
            "gripper_state").Eval(station.GetMyContextFromRoot(episode.context)))
    return bool(system.GetOutputPort("success").Eval(context)[0])
