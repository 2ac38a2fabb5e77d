"""MeasuredInsertion where mutation testing found it unchecked (docs/testing.md,
"Mutation testing"): the default tolerance (the shipped success tolerance), its
refusal, the hole bottom's height, the boundaries ("at most", "at least") and each
finger's opening, through the system's ports. By hand."""

import numpy as np
import pytest
from pydrake.math import RigidTransform

from pydrake.common.value import AbstractValue
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import ConstantValueSource

from diagrams.peg_in_hole import PegInHoleConfig
from systems.peg_in_hole.measured_insertion import MeasuredInsertion


def _success(system, X_WC, grip=None):
    ctx = system.CreateDefaultContext()
    system.GetInputPort("X_WC").FixValue(ctx, X_WC)
    if grip is not None:
        system.GetInputPort("gripper_state").FixValue(ctx, grip)
    return system.GetOutputPort("success").Eval(ctx)[0]


def test_the_default_tolerance_is_the_shipped_success_tolerance():
    tol = PegInHoleConfig().success_tolerance
    assert tol == 0.005
    s = MeasuredInsertion(0.0)
    assert _success(s, RigidTransform([0.5, 0.0, 0.0049])) == 1
    assert _success(s, RigidTransform([0.5, 0.0, 0.0051])) == 0


def test_a_tolerance_must_be_positive():
    for tol in (0.0, -0.001):
        with pytest.raises(ValueError, match=r"^tolerance must be positive \(m\)$"):
            MeasuredInsertion(0.1, tolerance=tol)


def test_the_depth_is_measured_from_the_hole_bottom_at_most_the_tolerance():
    s = MeasuredInsertion(0.25, tolerance=0.25)                  # 0.5 - 0.25 = 0.25 exactly
    assert _success(s, RigidTransform([0.5, 0.0, 0.5])) == 1
    assert _success(s, RigidTransform([0.5, 0.0, 0.5001])) == 0
    s = MeasuredInsertion(0.1, tolerance=0.005)                  # bottom at 10 cm
    assert _success(s, RigidTransform([0.5, 0.0, 0.104])) == 1
    assert _success(s, RigidTransform([0.5, 0.0, 0.106])) == 0
    assert _success(s, RigidTransform([0.5, 0.0, 0.006])) == 1  # deeper than the bottom: in


def test_the_width_is_the_sum_of_both_fingers_at_least_the_minimum():
    s = MeasuredInsertion(0.0, tolerance=0.005, held_width_min=0.02)
    X = RigidTransform([0.5, 0.0, 0.001])
    assert _success(s, X, [0.01, 0.01, 0.0, 0.0]) == 1           # exactly 20 mm
    assert _success(s, X, [0.015, 0.004, 0.0, 0.0]) == 0         # 19 mm
    assert _success(s, X, [0.017, 0.004, 0.0, 0.0]) == 1         # 21 mm, unevenly
    assert _success(s, X, [0.002, 0.017, 0.0, 0.0]) == 0         # 19 mm, unevenly


def test_its_pose_input_connects_to_a_pose_output_in_a_diagram():
    """The X_WC input takes a RigidTransform from another system (the controller's
    X_WC in the task diagrams): 4 mm above a bottom at 0 is a success."""
    builder = DiagramBuilder()
    source = builder.AddSystem(ConstantValueSource(AbstractValue.Make(RigidTransform([0.5, 0.0, 0.004]))))
    s = builder.AddSystem(MeasuredInsertion(0.0))
    builder.Connect(source.get_output_port(), s.GetInputPort("X_WC"))
    diagram = builder.Build()
    ctx = diagram.CreateDefaultContext()
    assert s.GetOutputPort("success").Eval(s.GetMyContextFromRoot(ctx))[0] == 1
