"""The simulated drake-franka-driver where mutation testing found it unchecked
(docs/testing.md, "Mutation testing"): the applied command on ``torque_commanded``, the
expiry (0.1 s by default, "older than": a command exactly that old still applies), the
two clocks, the refusals. By hand: the driver applies tau_cmd + (-g(q)) while fresh,
else -kd v - g(q)."""

import re
import time

import numpy as np
import pytest
from drake import lcmt_panda_command, lcmt_panda_status
from pydrake.multibody.plant import MultibodyPlant
from pydrake.multibody.tree import SpatialInertia

from diagrams.scenario import Scenario
from diagrams.station import MakeControllerPlant, MakeStation
from systems.hardware.franka_torque_driver import FrankaTorqueDriver

TAU = np.array([1.0, -2.0, 3.0, -4.0, 0.5, -0.25, 0.125])      # Nm


@pytest.fixture(scope="module")
def plant():
    scenario = Scenario()
    return MakeControllerPlant(scenario, MakeStation(scenario).scene)


def _driver_context(driver, t, utime=0):
    msg = lcmt_panda_command()
    msg.utime, msg.num_joint_torque, msg.joint_torque = utime, 7, list(TAU)
    msg.control_mode_expected = lcmt_panda_status.CONTROL_MODE_TORQUE
    ctx = driver.CreateDefaultContext()
    driver.GetInputPort("lcmt_panda_command").FixValue(ctx, msg)
    driver.GetInputPort("panda_state").FixValue(ctx, np.concatenate([np.array(Scenario().robot.q0), np.full(7, 0.2)]))
    ctx.SetTime(t)
    return ctx


def _outputs(driver, ctx):
    return {name: driver.GetOutputPort(name).Eval(ctx).copy()
            for name in ("actuation", "command_ok", "torque_commanded")}


def test_a_fresh_command_is_applied_and_reported_and_expires_after_a_tenth_of_a_second(plant):
    driver = FrankaTorqueDriver(plant)
    fresh = _outputs(driver, _driver_context(driver, 0.09))
    assert fresh["command_ok"][0] == 1
    np.testing.assert_array_equal(fresh["torque_commanded"], TAU)
    old = _outputs(driver, _driver_context(driver, 0.11))
    assert old["command_ok"][0] == 0
    np.testing.assert_array_equal(old["torque_commanded"], np.zeros(7))
    # Same posture, so the same -g(q): the difference is TAU against -kd v.
    kd = np.array([37.5, 50.0, 37.5, 25.0, 5.0, 3.75, 2.5])
    np.testing.assert_allclose(fresh["actuation"] - old["actuation"], TAU + kd * 0.2, rtol=1e-12)


def test_a_command_exactly_expire_sec_old_still_applies_and_one_microsecond_half_more_not(plant):
    driver = FrankaTorqueDriver(plant, expire_sec=0.1)
    assert _outputs(driver, _driver_context(driver, 0.1))["command_ok"][0] == 1
    driver = FrankaTorqueDriver(plant, expire_sec=1.0)
    assert _outputs(driver, _driver_context(driver, 1.0000005))["command_ok"][0] == 0


def test_the_clocks(plant):
    driver = FrankaTorqueDriver(plant)
    ctx = driver.CreateDefaultContext()
    ctx.SetTime(2.0)
    assert driver.now_us(ctx) == 2.0e6
    wall = FrankaTorqueDriver(plant, clock="wall")
    assert abs(wall.now_us(ctx) - time.time() * 1e6) < 1e6                # within a second


@pytest.mark.parametrize("kw", [dict(expire_sec=0.0), dict(expire_sec=-0.1), dict(clock="steady")])
def test_the_refusals(plant, kw):
    message = "expire_sec must be positive (s); clock simulation or wall"
    with pytest.raises(ValueError, match="^" + re.escape(message) + "$"):
        FrankaTorqueDriver(plant, **kw)


def test_a_plant_that_is_not_the_arm_is_refused():
    free = MultibodyPlant(0.0)
    free.AddRigidBody("C", SpatialInertia.SolidSphereWithMass(1.0, 0.1))
    free.Finalize()
    with pytest.raises(ValueError, match=r"^gravity_plant must have the 7 arm DoFs only$"):
        FrankaTorqueDriver(free)
