import numpy as np
import pytest
from pydrake.math import RigidTransform, RollPitchYaw
from pydrake.multibody.tree import JacobianWrtVariable
from pydrake.systems.analysis import Simulator

from diagrams.compliant import MakeCompliantStation, ResetCompliant
from diagrams.scenario import Scenario
from diagrams.station import TOOL_FRAME, MakeControllerPlant, MakeStation
from systems.control.cartesian_impedance_controller import (CartesianImpedanceController,
                                                    rotation_error, rotation_vector)


def _controller_plant():
    scenario = Scenario()
    return MakeControllerPlant(scenario, MakeStation(scenario).scene)


@pytest.fixture(scope="module")
def plant():
    return _controller_plant()


def _controller(plant, **kw):
    kw.setdefault("nullspace_stiffness", 0.0)
    return CartesianImpedanceController(plant, TOOL_FRAME, **kw)


def _context(ctrl, plant, q, v, X_des=None):
    ctx = ctrl.CreateDefaultContext()
    ctrl.GetInputPort("panda_state").FixValue(ctx, np.concatenate([q, v]))
    pc = plant.CreateDefaultContext()
    plant.SetPositions(pc, q)
    X = plant.GetFrameByName(TOOL_FRAME).CalcPoseInWorld(pc)
    ctrl.GetInputPort("X_WC_desired").FixValue(ctx, X if X_des is None else X_des(X))
    return ctx, pc


Q = np.array(Scenario().robot.q0)


def test_at_the_set_point_the_torque_is_gravity_compensation(plant):
    ctrl = _controller(plant)
    ctx, pc = _context(ctrl, plant, Q, np.zeros(7))
    np.testing.assert_allclose(ctrl.desired_torque(ctx),
                               -plant.CalcGravityGeneralizedForces(pc), atol=1e-9)


def test_coriolis_option_adds_the_bias_term(plant):
    v = np.array([0.3, -0.2, 0.1, 0.4, -0.5, 0.2, 0.1])
    # Zero stiffness would be invalid; compare at the same state with and without.
    a = _controller(plant, coriolis=False)
    b = _controller(plant, coriolis=True)
    ca, pc = _context(a, plant, Q, v)
    cb, _ = _context(b, plant, Q, v)
    plant.SetVelocities(pc, v)
    np.testing.assert_allclose(b.desired_torque(cb) - a.desired_torque(ca),
                               plant.CalcBiasTerm(pc), atol=1e-9)


def _task_wrench(plant, pc, tau_task):
    J = plant.CalcJacobianSpatialVelocity(pc, JacobianWrtVariable.kV, plant.GetFrameByName(TOOL_FRAME),
                                          [0, 0, 0], plant.world_frame(), plant.world_frame())
    return np.linalg.lstsq(J.T, tau_task, rcond=None)[0]


@pytest.mark.parametrize("axis", [0, 1, 2])
def test_translation_error_pushes_along_that_axis(plant, axis):
    ctrl = _controller(plant)
    d = np.zeros(3)
    d[axis] = 0.002
    ctx, pc = _context(ctrl, plant, Q, np.zeros(7),
                       lambda X: RigidTransform(X.rotation(), X.translation() + d))
    F = _task_wrench(plant, pc, ctrl.desired_torque(ctx) + plant.CalcGravityGeneralizedForces(pc))
    # M_x couples axes, so check the direction of M_x^-1 F, the commanded acceleration.
    from pydrake.multibody.tree import JacobianWrtVariable as JW
    J = plant.CalcJacobianSpatialVelocity(pc, JW.kV, plant.GetFrameByName(TOOL_FRAME), [0, 0, 0],
                                          plant.world_frame(), plant.world_frame())
    Mx_inv = J @ np.linalg.inv(plant.CalcMassMatrix(pc)) @ J.T
    acc = Mx_inv @ F
    expected = np.zeros(6)
    expected[3 + axis] = 1600 * 0.002     # default translational S (s^-2)
    np.testing.assert_allclose(acc, expected, atol=1e-6)


def test_rotation_error_gives_a_pure_moment_acceleration(plant):
    ctrl = _controller(plant)
    R = RollPitchYaw(0.01, 0, 0).ToRotationMatrix()
    ctx, pc = _context(ctrl, plant, Q, np.zeros(7),
                       lambda X: RigidTransform(R @ X.rotation(), X.translation()))
    F = _task_wrench(plant, pc, ctrl.desired_torque(ctx) + plant.CalcGravityGeneralizedForces(pc))
    from pydrake.multibody.tree import JacobianWrtVariable as JW
    J = plant.CalcJacobianSpatialVelocity(pc, JW.kV, plant.GetFrameByName(TOOL_FRAME), [0, 0, 0],
                                          plant.world_frame(), plant.world_frame())
    acc = J @ np.linalg.inv(plant.CalcMassMatrix(pc)) @ J.T @ F
    np.testing.assert_allclose(acc[3:], 0, atol=1e-6)
    np.testing.assert_allclose(acc[:3], [600 * 0.01, 0, 0], rtol=1e-6, atol=1e-9)   # rotational S


def test_shortest_path_rotation_error():
    from pydrake.math import RotationMatrix
    R = RotationMatrix(RollPitchYaw(0, 0, 3.0))
    np.testing.assert_allclose(rotation_error(R, RotationMatrix()), [0, 0, 3.0], atol=1e-12)
    R = RotationMatrix(RollPitchYaw(0, 0, -3.0))
    np.testing.assert_allclose(rotation_error(RotationMatrix(), R), [0, 0, 3.0], atol=1e-12)


@pytest.mark.parametrize("axis", [[1, 0, 0], [0, 1, 0], [0, 0, 1], [1, -2, 0.5]])
@pytest.mark.parametrize("angle", [0.0, 1e-9, 0.3, 2.0, np.pi - 1e-6, np.pi])
def test_rotation_vector_matches_the_axis_angle(axis, angle):
    """Every branch of the quaternion extraction (trace largest, each diagonal
    entry largest near pi) gives angle * axis, the angle in [0, pi]."""
    from pydrake.common.eigen_geometry import AngleAxis
    from pydrake.math import RotationMatrix
    u = np.asarray(axis, float) / np.linalg.norm(axis)
    R = RotationMatrix(AngleAxis(angle, u)).matrix()
    got = rotation_vector(R)
    if np.isclose(angle, np.pi):          # +-pi u are the same rotation
        assert np.isclose(np.linalg.norm(got), np.pi, atol=1e-6)
        np.testing.assert_allclose(np.abs(got), np.pi * np.abs(u), atol=1e-6)
    else:
        np.testing.assert_allclose(got, angle * u, atol=1e-9)


def test_saturation_and_rate_limit_for_huge_errors(plant):
    ctrl = _controller(plant)
    ctx, pc = _context(ctrl, plant, Q, np.zeros(7),
                       lambda X: RigidTransform(X.rotation(), X.translation() + [0.5, 0.5, -0.5]))
    tau_d = ctrl.desired_torque(ctx)
    assert np.any(np.abs(tau_d) > ctrl._tau_max)
    prev = np.zeros(7)
    for _ in range(200):
        tau = ctrl.limit(tau_d, prev)
        assert np.all(np.abs(tau) <= ctrl._tau_max + 1e-12)
        assert np.all(np.abs(tau - prev) <= 1.0 + 1e-12)
        prev = tau
    np.testing.assert_allclose(prev, np.clip(tau_d, -ctrl._tau_max, ctrl._tau_max))


@pytest.mark.parametrize("kw", [dict(stiffness=[1, 1, 1, 1, 1, -1]),
                                dict(stiffness=np.arange(36.0).reshape(6, 6)),
                                dict(damping_ratio=1.5), dict(damping_ratio=0.0)])
def test_invalid_gains_raise(plant, kw):
    with pytest.raises(ValueError, match="stiffness|damping_ratio"):
        _controller(plant, **kw)


def test_free_space_energy_does_not_increase(plant):
    """Passivity: kinetic + virtual-spring energy of the closed loop (controller
    plant as the robot, gravity compensated) never grows with a fixed set-point."""
    from pydrake.systems.framework import DiagramBuilder
    builder = DiagramBuilder()
    robot = builder.AddSystem(_controller_plant())
    ctrl = builder.AddSystem(_controller(plant, stiffness=[400] * 6, torque_rate_limit=1e9))
    builder.Connect(robot.get_state_output_port(), ctrl.GetInputPort("panda_state"))
    builder.Connect(ctrl.GetOutputPort("tau"), robot.get_actuation_input_port())
    diagram = builder.Build()
    sim = Simulator(diagram)
    ctx = sim.get_mutable_context()
    rc = robot.GetMyMutableContextFromRoot(ctx)
    robot.SetPositions(rc, Q)
    X = robot.GetFrameByName(TOOL_FRAME).CalcPoseInWorld(rc)
    X_des = RigidTransform(RollPitchYaw(0.02, 0, 0).ToRotationMatrix() @ X.rotation(),
                           X.translation() + [0.003, -0.002, 0.002])
    cc = ctrl.GetMyMutableContextFromRoot(ctx)
    ctrl.GetInputPort("X_WC_desired").FixValue(cc, X_des)
    ctrl.SetInitialTorque(cc, -robot.CalcGravityGeneralizedForces(rc))
    sim.get_mutable_integrator().set_fixed_step_mode(True)
    sim.get_mutable_integrator().set_maximum_step_size(1e-4)

    def energy():
        from pydrake.multibody.tree import JacobianWrtVariable as JW
        v = robot.GetVelocities(rc)
        M = robot.CalcMassMatrix(rc)
        J = robot.CalcJacobianSpatialVelocity(rc, JW.kV, robot.GetFrameByName(TOOL_FRAME), [0, 0, 0],
                                              robot.world_frame(), robot.world_frame())
        Lam = np.linalg.inv(J @ np.linalg.inv(M) @ J.T)
        from systems.control.cartesian_impedance_controller import pose_error
        e = pose_error(X_des, robot.GetFrameByName(TOOL_FRAME).CalcPoseInWorld(rc))
        return 0.5 * v @ M @ v + 0.5 * e @ (Lam @ (400 * e))

    energies = []
    for k in range(1, 61):
        sim.AdvanceTo(0.005 * k)
        energies.append(energy())
    energies = np.array(energies)
    assert energies[-1] < 0.2 * energies[0]
    # Within the tolerance of the discrete, position-dependent Lambda.
    assert np.all(np.diff(energies) <= 0.02 * energies[0])


def test_closed_loop_reaches_a_set_point_5_cm_away_and_holds_it():
    scenario = Scenario()
    compliant = MakeCompliantStation(scenario)
    diagram, stack = compliant.diagram, compliant.stack
    sim = Simulator(diagram)
    ctx = sim.get_mutable_context()
    X0 = ResetCompliant(stack, ctx, scenario.robot.q0)
    diagram.GetInputPort("action").FixValue(ctx, [0.01, 0, 0, 0, 0, 0])
    target = X0.translation() + [0.05, 0, 0]
    sub = stack.substepper
    for _ in range(12):     # closed-loop steps toward the target, each settled
        X = diagram.GetOutputPort("X_WC").Eval(ctx)
        remaining = target - X.translation()
        a = np.concatenate([np.clip(remaining, -0.01, 0.01), np.zeros(3)])
        diagram.GetInputPort("action").FixValue(ctx, a)
        count = sub.plan(sub.GetMyContextFromRoot(ctx)).count
        while True:   # until the plan with this action has started and ended
            sim.AdvanceTo(ctx.get_time() + 0.001)
            plan = sub.plan(sub.GetMyContextFromRoot(ctx))
            if plan.count > count:
                diagram.GetInputPort("action").FixValue(ctx, np.zeros(6))
                if plan.done:
                    break
        diagram.GetInputPort("action").FixValue(ctx, np.zeros(6))
        sim.AdvanceTo(ctx.get_time() + 0.15)
    sim.AdvanceTo(ctx.get_time() + 0.5)
    X = diagram.GetOutputPort("X_WC").Eval(ctx)
    np.testing.assert_allclose(X.translation(), target, atol=5e-4)
