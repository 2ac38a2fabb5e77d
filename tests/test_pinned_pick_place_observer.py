"""The pick-and-place observer, every output by hand (docs/testing.md, "Mutation testing"):
success = done and placed (the object within 10 mm of the target and 5 degrees of
upright, at most, released: pads at least object size + 5 mm apart, the tool frame
more than the object's size from its centre, every fixture in use within 10 mm and
5 degrees of where it stood), done, dropped (in LIFT, TRANSPORT, LOWER with the
object's centre more than 20 mm from the tool frame), reward = -distance,
place_error = (distance, tilt). The defaults are the task's spec (README: 10 mm,
5 degrees; the diagram builds the observer with them)."""

import math

import numpy as np
import pytest
from pydrake.common.value import AbstractValue
from pydrake.math import RigidTransform, RotationMatrix
from pydrake.multibody.plant import MultibodyPlant
from pydrake.multibody.tree import SpatialInertia
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import ConstantValueSource, ConstantVectorSource

from systems.pick_and_place.pick_place_observer import PickPlaceObserver, tilt
from systems.pick_and_place.pick_place_policy import (APPROACH, DONE, LIFT, LOWER, RELEASE,
                                                      RETREAT, TRANSPORT, PHASES)

SIZE = 0.05                                   # m, the cube's edge
P_TARGET = np.array([0.5, 0.0, 0.05])         # m, the object's centre once placed
OPEN = [0.0275, 0.0275, 0.0, 0.0]             # pads 55 mm apart: size + 5 mm exactly


def _plant_bodies(n):
    """n free bodies of a real plant (indices 1 .. n: the world is 0)."""
    plant = MultibodyPlant(0.0)
    bodies = [plant.AddRigidBody(f"b{k}", SpatialInertia.SolidBoxWithMass(1.0, 0.05, 0.05, 0.05))
              for k in range(n)]
    return plant, bodies


def _rx(angle):
    return RotationMatrix.MakeXRotation(angle)


class _Case:
    """Body 2 is the object; bodies 1 and 3 are fixtures (standing at F1, F3)."""
    F1 = np.array([0.3, 0.0, 0.03])
    F3 = np.array([0.6, -0.2, 0.03])

    def __init__(self, **kw):
        self.plant, self.bodies = _plant_bodies(3)
        self.obs = PickPlaceObserver(2, [1, 3], object_size=SIZE, **kw)
        self.ctx = self.obs.CreateDefaultContext()
        self.poses = [RigidTransform(), RigidTransform(self.F1), RigidTransform(P_TARGET),
                      RigidTransform(self.F3)]
        self.X_WC = RigidTransform(P_TARGET + [0.0, 0.0, 0.08])     # 80 mm above: clear
        self.gripper = list(OPEN)
        self.phase = DONE

    def truth(self, fixtures=None, positions=None, yaw=0.3):
        if fixtures is None:
            fixtures, positions = [self.bodies[0], self.bodies[2]], [self.F1, self.F3]
        self.obs.SetTruth(self.ctx, P_TARGET, yaw, fixtures, positions)
        return self

    def out(self, name):
        self.obs.GetInputPort("body_poses").FixValue(self.ctx, self.poses)
        self.obs.GetInputPort("X_WC").FixValue(self.ctx, self.X_WC)
        self.obs.GetInputPort("gripper_state").FixValue(self.ctx, self.gripper)
        self.obs.GetInputPort("phase").FixValue(self.ctx, [self.phase])
        v = self.obs.GetOutputPort(name).Eval(self.ctx)
        return v.copy() if len(v) > 1 else v[0]


def test_tilt_is_the_angle_to_the_nearest_face_axis():
    assert tilt(RotationMatrix()) == 0.0
    assert tilt(RotationMatrix.MakeZRotation(1.2)) == 0.0                  # yaw is no tilt
    assert tilt(_rx(math.radians(30))) == pytest.approx(math.radians(30), abs=1e-12)
    assert tilt(RotationMatrix.MakeYRotation(math.radians(-12))) == pytest.approx(
        math.radians(12), abs=1e-12)
    # on its side a box is upright again; 120 degrees is 30 from the nearest face
    assert tilt(_rx(math.pi / 2)) == pytest.approx(0.0, abs=1e-7)
    assert tilt(_rx(math.radians(120))) == pytest.approx(math.radians(30), abs=1e-12)
    assert tilt(_rx(math.radians(45))) == pytest.approx(math.radians(45), abs=1e-12)
    # tilted 10 degrees, then turned about the vertical: still 10
    R = RotationMatrix.MakeZRotation(0.7) @ _rx(math.radians(10))
    assert tilt(R) == pytest.approx(math.radians(10), abs=1e-12)


def test_tilt_of_an_upright_box_whose_matrix_rounds_above_one_is_zero():
    # R_x(a) R_x(-a) is the identity; in floating point its (2, 2) entry is
    # cos^2 + sin^2, which rounds above 1 for some a (arccos would give nan)
    a = next(a for a in np.linspace(0.1, 1.5, 2000)
             if (_rx(a) @ _rx(-a)).matrix()[2, 2] > 1.0)
    assert tilt(_rx(a) @ _rx(-a)) == 0.0


def test_placed_and_done_is_success_and_each_condition_is_needed():
    c = _Case().truth()
    assert c.out("success") == 1.0 and c.out("done") == 1.0
    c.phase = RETREAT                                        # placed, but not done
    assert c.out("success") == 0.0 and c.out("done") == 0.0
    c.phase = DONE
    c.gripper = [0.02, 0.02, 0.0, 0.0]                       # pads 40 mm apart: holding it
    assert c.out("success") == 0.0
    c.gripper = [0.0275, 0.0275, 0.1, -0.1]                  # 55 mm (the rates do not count)
    assert c.out("success") == 1.0
    c.gripper = [0.03, 0.0249, 0.0, 0.0]                     # 54.9 mm
    assert c.out("success") == 0.0
    c.gripper = list(OPEN)
    c.X_WC = RigidTransform(P_TARGET + [0.0, 0.0, 0.049])    # the pads still at the cube
    assert c.out("success") == 0.0
    c.X_WC = RigidTransform(P_TARGET + [0.0, 0.0, 0.051])    # just clear of it
    assert c.out("success") == 1.0


def test_the_object_within_ten_millimetres_at_most():
    c = _Case().truth()
    c.poses[2] = RigidTransform(P_TARGET + [0.0, 0.010, 0.0])     # 10 mm exactly
    assert c.out("success") == 1.0
    c.poses[2] = RigidTransform(P_TARGET + [0.0, -0.0101, 0.0])
    assert c.out("success") == 0.0
    c.poses[2] = RigidTransform(P_TARGET + [0.006, 0.0, 0.0079])  # 9.9 mm
    assert c.out("success") == 1.0
    # a given tolerance is used
    c = _Case(position_tolerance=0.002).truth()
    c.poses[2] = RigidTransform(P_TARGET + [0.0, 0.003, 0.0])
    assert c.out("success") == 0.0


def test_the_object_within_five_degrees_of_upright_at_most():
    c = _Case().truth()
    c.poses[2] = RigidTransform(_rx(math.radians(4.9)), P_TARGET)
    assert c.out("success") == 1.0
    c.poses[2] = RigidTransform(_rx(math.radians(5.1)), P_TARGET)
    assert c.out("success") == 0.0
    c.poses[2] = RigidTransform(RotationMatrix.MakeZRotation(0.6), P_TARGET)   # any yaw
    assert c.out("success") == 1.0
    # at exactly the tolerance: cos = 0.8 gives arccos(0.8)
    R = RotationMatrix(np.array([[1.0, 0.0, 0.0], [0.0, 0.8, -0.6], [0.0, 0.6, 0.8]]))
    c = _Case(tilt_tolerance=float(np.arccos(0.8))).truth()
    c.poses[2] = RigidTransform(R, P_TARGET)
    assert c.out("success") == 1.0


def test_released_means_pads_at_least_five_millimetres_wider_than_the_object():
    c = _Case(release_margin=0.01).truth()
    c.gripper = [0.03, 0.029, 0.0, 0.0]                      # 59 mm < 50 + 10
    assert c.out("success") == 0.0
    c.gripper = [0.03, 0.0301, 0.0, 0.0]
    assert c.out("success") == 1.0


def test_fixtures_must_stand_where_they_stood():
    for k, p0 in ((1, _Case.F1), (3, _Case.F3)):
        c = _Case().truth()
        c.poses[k] = RigidTransform(p0 + [0.0, 0.0101, 0.0])         # pushed 10.1 mm
        assert c.out("success") == 0.0, k
        c.poses[k] = RigidTransform(p0 + [0.0099, 0.0, 0.0])         # 9.9 mm
        assert c.out("success") == 1.0, k
        c.poses[k] = RigidTransform(_rx(math.radians(5.1)), p0)      # knocked over
        assert c.out("success") == 0.0, k
        c.poses[k] = RigidTransform(_rx(math.radians(4.9)), p0)
        assert c.out("success") == 1.0, k
    # a fixture at the limits exactly still stands (more than the tolerance moves it)
    R = RotationMatrix(np.array([[1.0, 0.0, 0.0], [0.0, 0.8, -0.6], [0.0, 0.6, 0.8]]))
    c = _Case(tilt_tolerance=float(np.arccos(0.8))).truth()
    c.poses[3] = RigidTransform(R, _Case.F3)
    c.poses[1] = RigidTransform(_Case.F1 + [0.0, 0.010, 0.0])   # 10 mm exactly (y = 0)
    assert c.out("success") == 1.0


def test_a_fixture_not_in_use_is_not_checked():
    c = _Case()
    c.truth(fixtures=[c.bodies[2]], positions=[_Case.F3])    # body 1 parked
    c.poses[1] = RigidTransform(_rx(1.0), [2.0, 2.0, 0.0])   # wherever it lies
    assert c.out("success") == 1.0
    c.poses[3] = RigidTransform(_Case.F3 + [0.02, 0.0, 0.0]) # the one in use moved
    assert c.out("success") == 0.0
    c = _Case()
    c.truth(fixtures=[c.bodies[0]], positions=[_Case.F1])    # body 3 parked
    c.poses[3] = RigidTransform([1.0, 1.0, 0.0])
    assert c.out("success") == 1.0
    c.poses[1] = RigidTransform(_Case.F1 + [0.0, 0.0, 0.02])
    assert c.out("success") == 0.0


def test_no_fixtures_and_the_truths_target():
    obs = PickPlaceObserver(0, object_size=SIZE)
    ctx = obs.CreateDefaultContext()
    obs.SetTruth(ctx, [0.4, 0.1, 0.05], 0.2)
    np.testing.assert_array_equal(ctx.get_numeric_parameter(0).get_value(),
                                  [0.4, 0.1, 0.05, 0.2])
    obs.GetInputPort("body_poses").FixValue(ctx, [RigidTransform([0.4, 0.103, 0.054])])
    obs.GetInputPort("X_WC").FixValue(ctx, RigidTransform([0.4, 0.1, 0.2]))
    obs.GetInputPort("gripper_state").FixValue(ctx, OPEN)
    obs.GetInputPort("phase").FixValue(ctx, [DONE])
    assert obs.GetOutputPort("success").Eval(ctx)[0] == 1.0
    assert obs.GetOutputPort("reward").Eval(ctx)[0] == pytest.approx(-0.005, abs=1e-12)


def test_reward_and_place_error_are_the_distance_and_tilt():
    c = _Case().truth()
    # 3-4-12 mm off: 13 mm; tilted 20 degrees about y
    c.poses[2] = RigidTransform(RotationMatrix.MakeYRotation(math.radians(20)),
                                P_TARGET + [0.003, -0.004, 0.012])
    c.phase = APPROACH
    assert c.out("reward") == pytest.approx(-0.013, abs=1e-12)
    np.testing.assert_allclose(c.out("place_error"), [0.013, math.radians(20)], atol=1e-12)
    assert c.out("success") == 0.0


@pytest.mark.parametrize("phase", range(len(PHASES)))
def test_dropped_only_in_a_holding_phase_beyond_twenty_millimetres(phase):
    c = _Case().truth()
    c.phase = phase
    holding = phase in (LIFT, TRANSPORT, LOWER)
    c.X_WC = RigidTransform(P_TARGET + [0.0, 0.0, 0.0201])      # 20.1 mm from the centre
    assert c.out("dropped") == float(holding)
    c.X_WC = RigidTransform(P_TARGET + [0.0, 0.0, 0.0199])
    assert c.out("dropped") == 0.0
    c.X_WC = RigidTransform(P_TARGET + [0.0, 0.020, 0.0])       # 20 mm exactly: not more
    assert c.out("dropped") == 0.0
    # the object, not body 0, and the tool frame's position (not their sum)
    c.X_WC = RigidTransform(P_TARGET + [0.0, 0.0, 0.01])
    c.poses[0] = RigidTransform([0.0, 0.0, 0.0])
    assert c.out("dropped") == 0.0
    c.poses[2] = RigidTransform(P_TARGET + [0.0, 0.0, -0.03])   # slipped 40 mm below C
    assert c.out("dropped") == float(holding)


def test_a_given_drop_distance_is_used():
    c = _Case(drop_distance=0.05).truth()
    c.phase = TRANSPORT
    c.X_WC = RigidTransform(P_TARGET + [0.0, 0.0, 0.04])
    assert c.out("dropped") == 0.0
    c.X_WC = RigidTransform(P_TARGET + [0.0, 0.0, 0.06])
    assert c.out("dropped") == 1.0


def test_success_needs_done_whatever_else_holds():
    c = _Case().truth()
    for phase in (APPROACH, LOWER, RELEASE, RETREAT):
        c.phase = phase
        assert c.out("success") == 0.0
    c.phase = DONE
    c.poses[2] = RigidTransform(P_TARGET + [0.05, 0.0, 0.0])
    assert c.out("success") == 0.0 and c.out("done") == 1.0


def test_the_pads_width_is_the_two_openings_not_their_rates():
    c = _Case().truth()
    c.gripper = [0.0275, 0.0275, -0.01, -0.01]               # 55 mm, still closing at 10 mm/s
    assert c.out("success") == 1.0


def test_the_pads_at_exactly_the_objects_size_are_not_clear():
    c = _Case().truth()
    c.X_WC = RigidTransform(P_TARGET + [0.0, 0.05, 0.0])     # 50 mm: not more than the size
    assert c.out("success") == 0.0


def test_one_fixture_and_four_fixtures():
    plant, bodies = _plant_bodies(5)                          # indices 1 .. 5
    obs = PickPlaceObserver(1, [2], object_size=SIZE)
    ctx = obs.CreateDefaultContext()
    obs.SetTruth(ctx, P_TARGET, 0.0, [bodies[1]], [[0.3, 0.1, 0.02]])
    np.testing.assert_array_equal(ctx.get_numeric_parameter(1).get_value(), [0.3, 0.1, 0.02])
    # four fixtures, bodies 2 .. 5, the last one parked
    obs = PickPlaceObserver(1, [2, 3, 4, 5], object_size=SIZE)
    ctx = obs.CreateDefaultContext()
    p = [np.array([0.3, 0.1 * k, 0.02]) for k in range(3)]
    obs.SetTruth(ctx, P_TARGET, 0.0, bodies[1:4], p)
    np.testing.assert_array_equal(ctx.get_numeric_parameter(1).get_value(),
                                  np.concatenate(p + [[np.nan] * 3]))
    poses = [RigidTransform(), RigidTransform(P_TARGET)] + [RigidTransform(x) for x in p] \
        + [RigidTransform([2.0, 0.0, 0.0])]
    obs.GetInputPort("body_poses").FixValue(ctx, poses)
    obs.GetInputPort("X_WC").FixValue(ctx, RigidTransform(P_TARGET + [0.0, 0.0, 0.08]))
    obs.GetInputPort("gripper_state").FixValue(ctx, OPEN)
    obs.GetInputPort("phase").FixValue(ctx, [DONE])
    assert obs.GetOutputPort("success").Eval(ctx)[0] == 1.0
    poses[4] = RigidTransform(p[2] + [0.0, 0.0, 0.02])        # the third one lifted 20 mm
    obs.GetInputPort("body_poses").FixValue(ctx, poses)
    assert obs.GetOutputPort("success").Eval(ctx)[0] == 0.0


def test_the_inputs_take_what_a_plant_and_a_controller_give():
    """body_poses is a plant's list of X_WB and X_WC a RigidTransform: a diagram
    wires them (an input of another value type would not connect)."""
    builder = DiagramBuilder()
    plant = builder.AddSystem(MultibodyPlant(0.0))
    body = plant.AddRigidBody("cube", SpatialInertia.SolidBoxWithMass(1.0, SIZE, SIZE, SIZE))
    plant.Finalize()
    obs = builder.AddSystem(PickPlaceObserver(int(body.index()), object_size=SIZE))
    X_WC = builder.AddSystem(ConstantValueSource(AbstractValue.Make(
        RigidTransform(P_TARGET + [0.0, 0.0, 0.08]))))
    builder.Connect(plant.get_body_poses_output_port(), obs.GetInputPort("body_poses"))
    builder.Connect(X_WC.get_output_port(), obs.GetInputPort("X_WC"))
    builder.Connect(builder.AddSystem(ConstantVectorSource(OPEN)).get_output_port(),
                    obs.GetInputPort("gripper_state"))
    builder.Connect(builder.AddSystem(ConstantVectorSource([DONE])).get_output_port(),
                    obs.GetInputPort("phase"))
    diagram = builder.Build()
    ctx = diagram.CreateDefaultContext()
    plant.SetFreeBodyPose(plant.GetMyMutableContextFromRoot(ctx), body,
                          RigidTransform(P_TARGET + [0.0, 0.004, 0.003]))
    obs.SetTruth(obs.GetMyMutableContextFromRoot(ctx), P_TARGET, 0.0)
    obs_ctx = obs.GetMyContextFromRoot(ctx)
    assert obs.GetOutputPort("reward").Eval(obs_ctx)[0] == pytest.approx(-0.005, abs=1e-12)
    assert obs.GetOutputPort("success").Eval(obs_ctx)[0] == 1.0
