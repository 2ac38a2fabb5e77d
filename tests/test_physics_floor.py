"""The physics floor (diagrams/physics_floor.py, issue 24): the task's scene
driven along a recorded episode by Drake's own C++ systems.

The recorded tests use pick-and-place's standard seed cut to 5 learning
steps (1.3 simulated s): the approach, the descent and the squeeze, so the
pads press on the cube (checked) within the span."""

import dataclasses
import inspect

import numpy as np
import pytest
from pydrake.systems.framework import Diagram

from diagrams.episode import TaskEpisode, run_episode
from diagrams.physics_floor import (EpisodeRecord, FloorSimulator,
                                    MakePhysicsFloor, PhysicsFloorConfig, RecordEpisode,
                                    SimulateFloor, StandardConfig)
from diagrams.tasks import TASKS

TASK = "pick_and_place"
HORIZON = 5


def _systems(diagram):
    """Every system of ``diagram``, nested diagrams' included."""
    for system in diagram.GetSystems():
        yield system
        if isinstance(system, Diagram):
            yield from _systems(system)


def _written_in_python(system) -> bool:
    """Whether the system's class is defined in Python source (a LeafSystem
    subclass of ours, or one of pydrake's own Python systems) rather than
    bound from C++ in one of pydrake's compiled extension modules."""
    cls = type(system)
    return not (cls.__module__.startswith("pydrake.") and inspect.getfile(cls).endswith(".so"))


def _held_still(task: str):
    """A task's config and a hand-made record that holds the robot at rest at
    its default posture for 0.3 s, commanding nothing: (config, record)."""
    config = StandardConfig(task)
    floor = MakePhysicsFloor(config, _stub_record(task, config))
    context = floor.plant.CreateDefaultContext()
    q = floor.plant.GetPositions(context, floor.panda)
    x0 = floor.plant.GetPositionsAndVelocities(context)
    h = config.scenario.plant_config.time_step
    t = np.arange(0, 301) * h
    n = len(q)
    record = EpisodeRecord(task=task, seed=0, time_step=h, t=t, q=np.tile(q, (len(t), 1)),
                           v=np.zeros((len(t), n)), u=np.zeros((len(t), n)), x0=x0,
                           sim_s=float(t[-1]), q_end=q, p_WO_end=np.zeros(3))
    return config, record


def _stub_record(task, config):
    """The smallest record a floor can be built from (its state is not used)."""
    n = 7 if type(config.scenario.grasp).__name__ == "WeldGrasp" else 9
    h = config.scenario.plant_config.time_step
    z = np.zeros((2, n))
    return EpisodeRecord(task=task, seed=0, time_step=h, t=np.array([0.0, h]), q=z, v=z, u=z,
                         x0=np.zeros(0), sim_s=h, q_end=z[0], p_WO_end=np.zeros(3))


@pytest.mark.parametrize("task", sorted(TASKS))
def test_floor_diagram_holds_only_compiled_drake_systems(task):
    """Every system in the floor's diagram (nested ones included) is an
    instance of a class bound from C++ in a compiled pydrake module: no
    LeafSystem subclass written in Python, ours or pydrake's, is in the loop.
    (It checks the classes; the floor's runner also sets no Python monitor.)"""
    config = StandardConfig(task)
    floor = MakePhysicsFloor(config, _stub_record(task, config))
    systems = list(_systems(floor.diagram))
    names = {s.get_name() for s in systems}
    assert {"joint_stiffness_controller", "recorded_state", "recorded_feedforward"} <= names
    assert [s.get_name() for s in systems if _written_in_python(s)] == []


def test_the_python_system_check_can_fail():
    """The same check finds the task's own Python systems in its episode diagram."""
    episode = TaskEpisode("peg_in_hole")
    python = {s.get_name() for s in _systems(episode.diagram) if _written_in_python(s)}
    assert {"controller", "substepper"} <= python


@pytest.mark.parametrize("task", sorted(TASKS))
def test_floor_without_feedforward_holds_the_arm_still(task):
    """A record of the robot at rest at its default posture, no actuation, no
    feedforward: the JointStiffnessController compensates gravity on a model
    of the same links (and the same welded peg), so nothing moves the arm:
    after 0.3 s every joint is where it started, to 1e-6 rad (m), and at rest."""
    config, record = _held_still(task)
    floor = MakePhysicsFloor(config, record, floor=PhysicsFloorConfig(feedforward=False))
    assert floor.feedforward is None
    simulator = FloorSimulator(floor, config, record)
    out = SimulateFloor(floor, simulator, record)
    assert out["sim_s"] == pytest.approx(0.3)
    assert out["final_joint_error"] < 1e-6
    pc = floor.plant.GetMyContextFromRoot(simulator.get_context())
    assert np.max(np.abs(floor.plant.GetVelocities(pc, floor.panda))) < 1e-5


@pytest.fixture(scope="module")
def recorded():
    """The standard pick-and-place episode, 5 learning steps: (episode, config, record)."""
    config = dataclasses.replace(StandardConfig(TASK), horizon=HORIZON)
    episode = TaskEpisode(TASK, config)
    return episode, config, RecordEpisode(episode, TASKS[TASK].standard_episode.seed)


def test_the_record_covers_every_tick_and_a_squeeze(recorded):
    episode, config, record = recorded
    h = config.scenario.plant_config.time_step
    np.testing.assert_allclose(np.diff(record.t), h, atol=1e-12)
    assert record.t[-1] <= record.sim_s < record.t[-1] + h
    assert record.q.shape == record.v.shape == record.u.shape == (len(record.t), 9)
    # the fingers pressed on the cube within the span (the policy's squeeze force)
    assert np.min(record.u[:, 7:]) <= -0.9 * config.squeeze_force


def test_floor_follows_the_record_within_1e_6(recorded):
    """With the feedforward, where the floor's state is the record's its
    actuation is the episode's, and the same plant update gives the record's
    next state: tick by tick the floor stays on the recorded trajectory, to
    1e-6 rad (m) (round-off, where the stiffness alone leaves millimetres:
    docs/throughput.md), through the squeeze; the cube ends where the
    episode left it, to 1e-6 m."""
    episode, config, record = recorded
    floor = MakePhysicsFloor(config, record)
    simulator = FloorSimulator(floor, config, record)
    pc = floor.plant.GetMyContextFromRoot(simulator.get_context())
    worst = 0.0
    for k in range(1, len(record.t), 10):
        simulator.AdvanceTo(record.t[k])
        worst = max(worst, np.max(np.abs(floor.plant.GetPositions(pc, floor.panda) - record.q[k])))
    assert worst < 1e-6
    out = SimulateFloor(floor, simulator, record)
    assert out["sim_s"] == pytest.approx(record.sim_s)
    assert out["final_joint_error"] < 1e-6 and out["object_final_offset_m"] < 1e-6


def test_record_and_replay_repeat_exactly(recorded):
    """The same seed records the same episode, bit for bit, and the episode
    recorded is the episode unrecorded (the recording changes nothing); the
    floor replayed twice ends in the same state, bit for bit."""
    episode, config, record = recorded
    again = RecordEpisode(episode, record.seed)
    for name in ("t", "q", "v", "u", "x0", "q_end", "p_WO_end"):
        assert np.array_equal(getattr(record, name), getattr(again, name)), name
    plain = run_episode(episode, seed=record.seed)
    strip = lambda r: {k: v for k, v in r.items() if k != "wall_s"}
    assert repr(strip(plain)) == repr(strip(record.result)) == repr(strip(again.result))
    floor = MakePhysicsFloor(config, record)
    simulator = FloorSimulator(floor, config, record)
    ends = []
    for _ in range(2):
        SimulateFloor(floor, simulator, record)
        pc = floor.plant.GetMyContextFromRoot(simulator.get_context())
        ends.append(np.array(floor.plant.GetPositionsAndVelocities(pc)))
    assert np.array_equal(ends[0], ends[1])


def test_every_task_declares_its_standard_episode_in_the_registry():
    from diagrams.physics_floor import StandardConfig
    for name, spec in TASKS.items():
        std = spec.standard_episode
        assert std is not None, name
        config = StandardConfig(name)
        xy, yaw = spec.error_fields
        assert (getattr(config, xy), getattr(config, yaw)) == (std.pose_error, std.yaw_error)
