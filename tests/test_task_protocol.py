"""The task protocol (diagrams.tasks.TaskSpec) and the runtime library
(frontend.runtime): a fourth task registered here alone is served by every app
and library that serves tasks; scenario files name their task."""

import dataclasses
import json
from dataclasses import dataclass, field

import numpy as np
import pytest
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import MatrixGain

from classification.labels import LABELS
from diagrams.compliant import AddCompliantStack, ResetCompliant
from diagrams.peg_in_hole import PegInHoleEstimate
from diagrams.peg_in_hole_baselines import NominalPolicy
from diagrams.scenario import Scenario
from diagrams.task_diagram import (FinishTaskDiagram, GetEstimate, GivenEstimate, SetEstimate,
                                   TaskDiagram, draw_estimate_error, require)
from diagrams.tasks import SCENARIOS, TASKS, InfoPort, TaskSpec, load_task_config, ordered
from models.scenes.peg_hole import PegHoleScene, X_PegP, X_WH
from systems.control.body_frame_pose import BodyFramePose
from systems.peg_in_hole.peg_hole_observer import PegHoleObserver


# ---------------------------------------------------------------------------------------
# a fourth task, declared here alone: the peg guided by the residual with no nominal
# policy (a_l, scaled to the sub-stepper's limits, is the step), judged by the
# peg-in-hole observer. Real physics, a trivial policy, two steps an episode.


@dataclass
class ToyConfig:
    scenario: Scenario = field(default_factory=lambda: Scenario(scene=PegHoleScene()))
    horizon: int = 2
    pose_error: float = 0.0
    yaw_error: float = 0.0

    @property
    def scene(self):
        return self.scenario.scene

    def validate(self):
        self.scenario.validate()
        require(self, self.horizon >= 1, "horizon", "must be positive")
        require(self, 0 <= self.pose_error <= 0.05, "pose_error", "must be in [0, 0.05] m")
        return self


@dataclass
class ToyDiagram(TaskDiagram):
    observer: PegHoleObserver = None


def MakeToy(config, meshcat=None):
    builder = DiagramBuilder()
    stack = AddCompliantStack(builder, config.scenario)
    s = config.scenario.substepper
    scale = np.diag([s.max_translation] * 3 + [s.max_rotation] * 3)
    policy = builder.AddNamedSystem("toy_policy", MatrixGain(scale))
    pose = builder.AddNamedSystem("peg_true_pose", BodyFramePose(
        int(stack.station.scene.object_body.index()), X_PegP(config.scene)))
    observer = builder.AddNamedSystem("observer", PegHoleObserver(
        X_WH(config.scene), success_tolerance=0.005, lateral_tolerance=0.005))
    builder.Connect(stack.station_system.GetOutputPort("body_poses"), pose.get_input_port())
    builder.Connect(pose.GetOutputPort("X_WF"), observer.GetInputPort("X_WP_true"))
    builder.Connect(stack.controller.GetOutputPort("X_WC"), observer.GetInputPort("X_WP"))
    builder.Connect(stack.substepper.GetOutputPort("X_WC_goal"), observer.GetInputPort("X_WP_goal"))
    builder.Connect(policy.get_output_port(), stack.substepper.GetInputPort("action"))
    builder.ExportInput(policy.get_input_port(), "a_l")
    for name in ("observations", "reward", "success", "slipped", "done"):
        builder.ExportOutput(observer.GetOutputPort(name), name)
    diagram, visualizer = FinishTaskDiagram(builder, stack, config.scenario, meshcat, "toy")
    return ToyDiagram(diagram=diagram, stack=stack, visualizer=visualizer, observer=observer,
                      estimate_system=observer, estimate_parameter=observer.estimate_parameter,
                      takes_residual=True)


def ResetToy(task, config, context, rng, estimate=None):
    ResetCompliant(task.stack, context, config.scenario.robot.q0)
    dx, dy, dyaw = draw_estimate_error(config.pose_error, config.yaw_error, rng)
    SetEstimate(task, context, GivenEstimate(PegInHoleEstimate(dx, dy, 0.0, dyaw), estimate))
    return {}


def ToyRecord(task, context, drawn=None):
    p = task.observer.p_HP_true(task.observer.GetMyContextFromRoot(context))
    return dict(final_distance_m=float(np.linalg.norm(p)))


def ToyFromDemonstration(config, estimate, truth=None):
    truth = truth or estimate
    dx, dy = estimate.hole.position[:2] - truth.hole.position[:2]
    return config, dict(estimate=PegInHoleEstimate(float(dx), float(dy)))


@pytest.fixture
def toy(monkeypatch, tmp_path):
    """The toy task in the registry (this test's only), with its scenario file."""
    scenario = tmp_path / "toy.yaml"
    scenario.write_text("!Toy\nhorizon: 2\npose_error: 0.004\n")
    spec = TaskSpec(name="toy", config_type=ToyConfig, tag="Toy", make=MakeToy, reset=ResetToy,
                    record=ToyRecord, from_demonstration=ToyFromDemonstration,
                    estimate_type=PegInHoleEstimate, scenario_file=scenario,
                    info=(InfoPort("slipped", bool),), observation_port="observations",
                    default_policy=NominalPolicy, parameters="peg_in_hole", order=3)
    monkeypatch.setitem(TASKS, "toy", spec)
    return spec


def test_run_task_serves_the_toy_task(toy, tmp_path):
    from apps import run_task
    out = tmp_path / "toy.json"
    assert run_task.main(["toy", "--episodes", "2", "--seed", "7", "--yaw-error", "0.1",
                          "--json", str(out)]) == 0
    summary = json.loads(out.read_text())
    assert summary["task"] == "toy" and summary["pose_error"] == 0.004
    assert summary["yaw_error"] == 0.1
    records = summary["records"]
    assert [r["seed"] for r in records] == [7, 8]
    assert [r["steps"] for r in records] == [2, 2]             # the horizon, a zero residual
    assert all(r["reason"] == "horizon" and not r["success"] for r in records)
    # The drawn estimate errors lie in the disk and the yaw bound the flags set.
    for r in records:
        dx, dy, dz, dyaw = r["estimate"]
        assert np.hypot(dx, dy) <= 0.004 and dz == 0.0 and abs(dyaw) <= 0.1
    assert records[0]["estimate"] != records[1]["estimate"]


def test_export_diagram_serves_the_toy_task(toy, tmp_path):
    from apps import export_diagram
    out = tmp_path / "toy.dot"
    assert export_diagram.main(["toy", "--out", str(out)]) == 0
    dot = out.read_text()
    assert "toy_policy" in dot and "observer" in dot
    assert export_diagram.main(["station", "--scenario", str(toy.scenario_file),
                                "--out", str(tmp_path / "s.dot")]) == 0


def test_the_gym_env_serves_the_toy_task(toy):
    from diagrams.gym_env import TaskEnv
    env = TaskEnv("toy", load_task_config("toy"))
    assert env.action_space.shape == (6,) and env.observation_space.shape == (10,)
    obs, info = env.reset(seed=3)
    assert obs.shape == (10,) and info["episode_seed"] == 3
    # The residual alone moves the peg: +1 in x is one max_translation step (10 mm):
    # the step's goal (measured pose P plus tracking error P_t) is 10 mm along x of
    # where the peg was held, and the compliant arm follows it most of the way.
    p0 = env.episode.port("observations")[7:10]
    obs, reward, terminated, truncated, info = env.step(np.array([1.0, 0, 0, 0, 0, 0]))
    goal = obs[7:10] + obs[0:3]
    np.testing.assert_allclose(goal - p0, [0.010, 0, 0], atol=2e-4)
    assert 0.005 < obs[7] - p0[0] < 0.0105
    assert abs(obs[8] - p0[1]) < 0.002 and abs(obs[9] - p0[2]) < 0.002
    assert not terminated and not truncated and info["slipped"] is False
    assert reward == pytest.approx(-np.linalg.norm(env.episode.task.observer.p_HP_true(
        env.episode.task.observer.GetMyContextFromRoot(env.episode.context))), abs=1e-9)
    _, _, _, truncated, _ = env.step(np.zeros(6))
    assert truncated                                           # horizon 2
    again, _ = env.reset(seed=3)
    np.testing.assert_array_equal(again, env.reset(seed=3)[0])


def test_run_episodes_from_python_serves_the_toy_task_with_its_default_policy(toy):
    from diagrams.episode import TaskEpisode, run_episode
    from frontend.runtime import RunEpisodes, Summarize
    config = load_task_config("toy")
    runs = RunEpisodes("toy", config, [5, 6], progress=False)
    assert not runs.interrupted and [r["seed"] for r in runs.records] == [5, 6]
    # The same records as one episode run by hand with a zero residual.
    direct = run_episode(TaskEpisode("toy", config), NominalPolicy(), 6)
    strip = lambda r: {k: v for k, v in r.items() if k != "wall_s"}      # noqa: E731
    assert strip(runs.records[1]) == strip(direct)
    s = Summarize(runs.records)
    assert s["n_episodes"] == 2 and s["success_rate"] == 0.0 and s["mean_steps"] == 2


def test_reproduce_from_python_and_the_app_serve_the_toy_task(toy, tmp_path):
    from apps import reproduce
    from classification.io_csv_npz import write_csv
    from classification.synthesize import SynthesisConfig, synthesize_with_truth
    from classification.task_parameters import to_world
    from frontend import pipeline
    from frontend.runtime import DefaultTableFrame, Reproduce, ReproduceRequest
    demo, truth = synthesize_with_truth("peg_in_hole", 900001, SynthesisConfig())
    frame = DefaultTableFrame()
    classifier = pipeline.load_classifier()
    result = Reproduce(ReproduceRequest(demonstration=pipeline.as_read(demo), source="peg",
                                        task="toy", truth=to_world(truth, frame)), classifier)
    assert result.label == "peg_in_hole" and result.task == "toy" and result.overridden
    assert result.performed and result.steps == 2 and result.success is False
    # The policy was told the demonstration's hole: the estimate minus the truth (m),
    # not an error drawn from the scenario's 4 mm disk.
    est = pipeline.task_parameters(pipeline.as_read(demo), "peg_in_hole", frame)
    expected = est.hole.position[:2] - to_world(truth, frame).hole.position[:2]
    np.testing.assert_allclose(result.episode["estimate"][:2], expected, atol=1e-12)
    assert result.episode["estimate"][2:] == [0.0, 0.0]
    path = write_csv(demo, tmp_path / "peg.csv")
    out = tmp_path / "r.json"
    assert reproduce.main([str(path), "--task", "toy", "--plan-only", "--json", str(out)]) == 0
    assert json.loads(out.read_text())["task"] == "toy"


def test_the_estimate_is_one_numeric_parameter_of_every_task():
    for name, spec in TASKS.items():
        task = spec.make(load_task_config(name))
        context = task.diagram.CreateDefaultContext()
        fields = [f.name for f in dataclasses.fields(spec.estimate_type)]
        n = spec.estimate_type().vector().size
        value = spec.estimate_type.from_vector(np.arange(1.0, n + 1))
        SetEstimate(task, context, value)
        got = GetEstimate(task, context, spec.estimate_type)
        np.testing.assert_array_equal(got.vector(), np.arange(1.0, n + 1), err_msg=name)
        assert len(fields) >= 2, name


@pytest.fixture(scope="module")
def episodes():
    """One episode of every registered task (its shipped scenario with estimate errors of
    4 mm and 0.05 rad), reset only."""
    from diagrams.episode import TaskEpisode
    from frontend.runtime import WithErrors
    return {name: TaskEpisode(name, WithErrors(name, load_task_config(name), 0.004, 0.05))
            for name in TASKS}


def _state(episode):
    """The continuous and discrete state and the numeric parameters now."""
    c = episode.context
    return np.concatenate([c.get_continuous_state_vector().CopyToVector()] +
                          [c.get_discrete_state(i).value() for i in range(c.num_discrete_state_groups())] +
                          [c.get_numeric_parameter(i).value() for i in range(c.num_numeric_parameter_groups())])


def test_every_task_records_the_estimate_it_told_and_that_option_reproduces_the_reset(episodes):
    """Every task's reset takes ``estimate`` (its Estimate) and the runner records the
    one its policy was told as ``estimate``: given back on the same seed, the reset is
    the same, state and parameters, and what it drew (its draws stay in order)."""
    for name, episode in episodes.items():
        spec = TASKS[name]
        episode.reset(11)
        drawn, state = episode.drawn, _state(episode)
        told = spec.estimate_type.from_vector(drawn["estimate"])
        np.testing.assert_array_equal(
            GetEstimate(episode.task, episode.context, spec.estimate_type).vector(),
            drawn["estimate"], err_msg=name)
        episode.reset(12)
        assert not np.array_equal(_state(episode), state), name      # another seed: another start
        episode.reset(11, estimate=told)
        assert episode.drawn == drawn, name
        np.testing.assert_array_equal(_state(episode), state, err_msg=name)


def test_a_given_estimate_replaces_the_drawn_one_where_it_gives_a_value(episodes):
    """A demonstration shows the screw's bolt axis but not the nut's height or yaw: an
    estimate with those NaN tells the policy the given x, y and the drawn height and yaw,
    and the seed draws the same start (the error is still drawn, in order)."""
    from diagrams.screw import ScrewEstimate
    episode = episodes["screw"]
    episode.reset(4)
    drawn = episode.drawn
    episode.reset(4, estimate=ScrewEstimate(np.array([0.51, -0.02, np.nan]), np.nan))
    assert episode.drawn["start_angle_rad"] == drawn["start_angle_rad"]
    assert episode.drawn["estimate"] == [0.51, -0.02, *drawn["estimate"][2:]]
    # Peg-in-hole's estimate is the hole's error: a full one replaces the drawn one.
    episode = episodes["peg_in_hole"]
    episode.reset(4, estimate=PegInHoleEstimate(0.003, -0.001, 0.0, 0.02))
    assert episode.drawn["estimate"] == [0.003, -0.001, 0.0, 0.02]


def test_old_and_unknown_reset_options_are_refused_in_one_line_naming_the_new(episodes):
    from diagrams.gym_env import TaskEnv
    from diagrams.screw import ScrewEstimate
    cases = {"peg_in_hole": ("hole_error", "estimate=PegInHoleEstimate"),
             "screw": ("bolt_xy_error", "estimate=ScrewEstimate"),
             "pick_and_place": ("estimates", "estimate")}
    for name, (old, new) in cases.items():
        with pytest.raises(ValueError, match=rf"^{name} reset option {old} is now {new}") as e:
            episodes[name].reset(0, **{old: [0.0, 0.0, 0.0]})
        assert "\n" not in str(e.value)
    with pytest.raises(ValueError, match=r"takes no option 'layout' \(it takes estimate\)"):
        episodes["screw"].reset(0, layout=None)
    with pytest.raises(ValueError, match="must be a PegInHoleEstimate, not a ScrewEstimate"):
        episodes["peg_in_hole"].reset(0, estimate=ScrewEstimate())
    env = TaskEnv("screw", load_task_config("screw"))      # the gym env passes its options on
    with pytest.raises(ValueError, match="bolt_xy_error is now"):
        env.reset(seed=0, options=dict(bolt_xy_error=(0.0, 0.0)))


def test_a_scenario_file_of_one_task_given_to_another_is_refused_naming_the_tag(capsys):
    from apps import run_task
    peg = SCENARIOS / "peg_in_hole.yaml"
    with pytest.raises(ValueError, match=r"!PegInHole.*screw.*!Screw"):
        load_task_config("screw", peg)
    assert run_task.main(["screw", "--scenario", str(peg), "--episodes", "1"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("error: --scenario") and "!PegInHole" in err[0]


def test_every_shipped_scenario_names_its_task():
    from diagrams.tasks import file_tag, task_of_file
    for path in sorted(SCENARIOS.glob("*.yaml")):
        task = task_of_file(path)
        assert path.stem.startswith(task) and file_tag(path) == TASKS[task].tag
        load_task_config(task, path)


def test_the_registry_declares_a_task_for_every_label_in_display_order():
    assert set(LABELS) <= set(TASKS)
    assert ordered() == ["pick_and_place", "peg_in_hole", "screw"]
    with pytest.raises(TypeError):             # keyword-built: no positional arguments
        TaskSpec("x", ToyConfig)


def test_a_declared_info_port_the_diagram_lacks_is_refused(toy, monkeypatch):
    from diagrams.episode import TaskEpisode
    monkeypatch.setitem(TASKS, "toy", dataclasses.replace(toy, info=(InfoPort("lambda"),)))
    with pytest.raises(ValueError, match="lambda"):
        TaskEpisode("toy", load_task_config("toy"))


def test_every_task_reports_success_and_done_from_its_observers_ports_of_those_names():
    """Every task diagram's ``success`` and ``done`` are two ports of one system (its
    observer) named so: none exports one port under the other's name."""
    for name, spec in TASKS.items():
        diagram = spec.make(load_task_config(name)).diagram
        where = {}
        for port in ("success", "done"):
            system, index = diagram.get_output_port_locator(diagram.GetOutputPort(port).get_index())
            where[port] = (system.get_name(), system.get_output_port(index).get_name())
        observer = where["success"][0]
        assert where == {"success": (observer, "success"), "done": (observer, "done")}, name


def test_every_task_names_its_squeeze_squeeze_force_and_refuses_the_old_key(tmp_path, capsys):
    """One name for the force (N per finger) the fingers squeeze with: pick-and-place and
    the screw's configs say squeeze_force, and so does peg-in-hole's (held by friction);
    the screw's old key grasp_force is refused, naming the new one."""
    from apps import run_task
    for name, spec in TASKS.items():
        assert isinstance(getattr(spec.config_type(), "squeeze_force"), float), name
    old = tmp_path / "old.yaml"
    old.write_text("!Screw\ngrasp_force: 30.0\n")
    with pytest.raises(ValueError, match="grasp_force is now squeeze_force"):
        load_task_config("screw", old)
    assert run_task.main(["screw", "--scenario", str(old), "--episodes", "1"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "squeeze_force" in err[0] and str(old) in err[0]


def test_the_peg_squeeze_force_is_the_gripper_command_and_at_most_the_fingers_limit():
    from diagrams.peg_in_hole import MakePegInHole
    tight = load_task_config("peg_in_hole", SCENARIOS / "peg_in_hole_tight.yaml")
    assert tight.squeeze_force == tight.scenario.grasp.max_force == 60.0   # as shipped
    task = MakePegInHole(dataclasses.replace(tight, squeeze_force=45.0))
    squeeze = task.diagram.GetSubsystemByName("gripper_squeeze")
    context = squeeze.CreateDefaultContext()
    np.testing.assert_array_equal(squeeze.get_output_port().Eval(context), [0.0, 45.0])
    with pytest.raises(ValueError, match="squeeze_force"):
        dataclasses.replace(tight, squeeze_force=61.0).validate()
