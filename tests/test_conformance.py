"""One generic check over every LeafSystem: named ports of the right sizes,
feedthrough as intended, and a short run inside a Simulator."""

import numpy as np
import pytest
from pydrake.math import RigidTransform
from pydrake.systems.analysis import Simulator

from diagrams.station import MakeControllerPlant, StationConfig
from systems.body_frame_pose import BodyFramePose
from systems.cartesian_impedance_controller import CartesianImpedanceController
from systems.lambda_mixer import LambdaMixer
from systems.nominal_region_policy import NominalRegionPolicy
from systems.peg_hole_observer import PegHoleObserver
from systems.trajectory_substepper import TrajectorySubstepper

PLANT = MakeControllerPlant(StationConfig())
Q = np.array(StationConfig().q0)

CASES = {
    "controller": (lambda: CartesianImpedanceController(PLANT, "P"),
                   {"panda_state": np.concatenate([Q, np.zeros(7)]),
                    "X_WC_desired": PLANT.GetFrameByName("P").CalcPoseInWorld(PLANT.CreateDefaultContext()),
                    "V_WC_desired": np.zeros(6)},
                   {"tau": 7, "diagnostics": 21, "X_WC": None}, {("panda_state", "tau"): False}),
    "substepper": (lambda: TrajectorySubstepper(),
                   {"action": np.zeros(6), "X_WP": RigidTransform()},
                   {"X_WP_desired": None, "X_WP_goal": None, "step_done": 1, "step_count": 1},
                   {("action", "X_WP_desired"): False}),
    "nominal": (lambda: NominalRegionPolicy(hole_depth=0.13), {"p_HP": [0.1, 0, 0.05]},
                {"a_n": 6, "region": 1}, {("p_HP", "a_n"): True}),
    "mixer": (lambda: LambdaMixer(), {"a_n": np.zeros(6), "a_l": np.zeros(6), "region": [1],
                                      "p_HP": np.zeros(3)},
              {"a_t": 6, "lambda": 1}, {("a_l", "a_t"): True}),
    "observer": (lambda: PegHoleObserver(RigidTransform()),
                 {"X_WP_goal": RigidTransform(), "X_WP": RigidTransform(), "X_WP_true": RigidTransform()},
                 {"observations": 10, "p_HP_estimated": 3, "reward": 1, "success": 1, "slipped": 1},
                 {}),
    "body_frame_pose": (lambda: BodyFramePose(0), {"body_poses": [RigidTransform()]},
                        {"X_WF": None}, {}),
}


@pytest.mark.parametrize("name", sorted(CASES))
def test_system_conformance(name):
    make, inputs, outputs, feedthrough = CASES[name]
    system = make()
    assert {system.get_input_port(i).get_name() for i in range(system.num_input_ports())} == set(inputs)
    assert {system.get_output_port(i).get_name() for i in range(system.num_output_ports())} == set(outputs)
    for port, size in outputs.items():
        if size is not None:
            assert system.GetOutputPort(port).size() == size
    for (i, o), expected in feedthrough.items():
        assert system.HasDirectFeedthrough(system.GetInputPort(i).get_index(),
                                           system.GetOutputPort(o).get_index()) == expected
    context = system.CreateDefaultContext()
    for port, value in inputs.items():
        system.GetInputPort(port).FixValue(context, value)
    sim = Simulator(system, context)
    sim.AdvanceTo(0.01)
    for port in outputs:
        system.GetOutputPort(port).Eval(context)
