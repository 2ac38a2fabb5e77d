"""The command gate's checks, each fault code at and beyond its limit, by hand from the
datasheet limits in models.panda (docs/testing.md, "Mutation testing"): status timeout
0.02 s, wrong joint count, non-finite inputs, joint position, velocity, torque, torque
rate (1000 Nm/s x 1 ms = 1 Nm a period), the workspace box; the latch; the refusals;
the wall clock's restamp."""

import re
import time

import numpy as np
import pytest
from drake import lcmt_panda_command
from pydrake.lcm import DrakeLcm
from pydrake.systems.analysis import Simulator

from diagrams.scenario import Scenario
from diagrams.station import TOOL_FRAME, MakeControllerPlant, MakeStation
from models.panda import (ARM_EFFORT_LIMITS, ARM_POSITION_LOWER, ARM_POSITION_UPPER,
                          ARM_TORQUE_RATE_LIMIT, ARM_VELOCITY_LIMITS)
from systems.hardware.lcm_codec import PANDA_COMMAND_SERIALIZER
from systems.hardware.panda_command_gate import PandaCommandGate

Q0 = np.array(Scenario().robot.q0)


@pytest.fixture(scope="module")
def plant():
    scenario = Scenario()
    return MakeControllerPlant(scenario, MakeStation(scenario).scene)


def _gate(plant, **kw):
    return PandaCommandGate(DrakeLcm("memq://gate"), "PANDA_COMMAND", plant, **kw)


def _context(gate, q=Q0, v=np.zeros(7), tau=np.zeros(7), valid=1.0, utime=1000.0, t=0.0):
    ctx = gate.CreateDefaultContext()
    gate.GetInputPort("panda_state").FixValue(ctx, np.concatenate([q, v]))
    gate.GetInputPort("tau").FixValue(ctx, tau)
    gate.GetInputPort("status_valid").FixValue(ctx, [valid])
    gate.GetInputPort("status_utime").FixValue(ctx, [utime])
    command = PANDA_COMMAND_SERIALIZER().CreateDefaultValue()
    msg = lcmt_panda_command()
    msg.utime = 7
    PANDA_COMMAND_SERIALIZER().Deserialize(msg.encode(), command)
    gate.GetInputPort("lcmt_panda_command").FixValue(ctx, command)
    ctx.SetTime(t)
    return ctx


def _fault(gate, **kw):
    return int(gate.GetOutputPort("fault").Eval(_context(gate, **kw))[0])


def test_safe_inputs_and_the_joint_limits_at_and_beyond(plant):
    g = _gate(plant)
    assert _fault(g) == 0
    lo, hi = np.array(ARM_POSITION_LOWER), np.array(ARM_POSITION_UPPER)
    for j in (0, 3, 6):
        for q_j, code in ((lo[j], 0), (lo[j] - 0.01, 3), (hi[j], 0), (hi[j] + 0.01, 3)):
            q = Q0.copy()
            q[j] = q_j
            assert _fault(g, q=q) == code, (j, q_j)


def test_the_velocity_and_torque_limits_at_and_beyond(plant):
    g = _gate(plant)
    v_max, tau_max = np.array(ARM_VELOCITY_LIMITS), np.array(ARM_EFFORT_LIMITS)
    assert _fault(g, v=-v_max) == 0
    assert _fault(g, v=np.where(np.arange(7) == 4, 1.01 * v_max, 0.0)) == 4
    assert _fault(g, tau=-tau_max) == 0
    assert _fault(g, tau=tau_max + 1e-9) == 0                      # its 1e-9 Nm of rounding
    assert _fault(g, tau=np.where(np.arange(7) == 5, tau_max + 0.5, 0.0)) == 5


def test_non_finite_state_or_torque(plant):
    g = _gate(plant)
    v = np.zeros(7)
    v[2] = np.nan
    assert _fault(g, v=v) == 8
    tau = np.zeros(7)
    tau[6] = np.inf
    assert _fault(g, tau=tau) == 8


def test_the_status_timeout_and_the_wrong_joint_count(plant):
    g = _gate(plant)                                            # status_timeout 0.02 s
    # A status arrived at t = 0 (utime 1000, new); checked at t with the same utime.
    memory = np.concatenate([[1000.0, 0.0, 0.0, 0.0], np.zeros(7)])
    for t, code in ((0.02, 0), (0.02 + 1e-9, 0), (0.0205, 1)):
        assert g.check(_context(g, t=t), memory) == code, t
    assert _fault(g, valid=0.0, utime=5.0) == 2                 # a status refused
    assert _fault(g, valid=0.0, utime=0.0, t=0.01) == 0         # none yet, within the timeout
    assert _fault(g, valid=0.0, utime=0.0, t=0.03) == 1         # none within it


def test_the_torque_rate_per_period(plant):
    """1000 Nm/s x 1 ms: at most 1 Nm (+ 1e-6 rounding) from the previous command."""
    g = _gate(plant)
    assert ARM_TORQUE_RATE_LIMIT == 1000.0
    prev = np.full(7, 0.8)
    memory = np.concatenate([[1000.0, 0.0, 0.0, 1.0], prev])
    step = np.zeros(7)
    for d, code in ((0.0, 0), (1.0, 0), (1.5, 6), (-1.5, 6)):
        step[0] = d
        assert g.check(_context(g, tau=prev + step), memory) == code, d
    memory[3] = 0.0                                              # no previous command yet
    assert g.check(_context(g, tau=prev + 5.0), memory) == 0
    memory = np.concatenate([[1000.0, 0.0, 0.0, 1.0], np.zeros(7)])
    assert g.check(_context(g, tau=np.where(np.arange(7) == 0, 1.5, 0.0)), memory) == 6


def test_the_workspace_box(plant):
    pc = plant.CreateDefaultContext()
    plant.SetPositions(pc, Q0)
    p = plant.GetFrameByName(TOOL_FRAME).CalcPoseInWorld(pc).translation()
    assert _fault(_gate(plant, workspace_min=p - 0.01, workspace_max=p + 0.01)) == 0
    assert _fault(_gate(plant, workspace_min=p, workspace_max=p)) == 0      # on the faces
    assert _fault(_gate(plant, workspace_min=p + [0, 0, 0.01], workspace_max=p + 1.0)) == 7
    assert _fault(_gate(plant, workspace_min=p - 1.0, workspace_max=p - [0.01, 0, 0])) == 7


def test_a_fault_latches_and_the_previous_command_is_a_valid_statuss(plant):
    g = _gate(plant)
    ctx = _context(g)
    simulator = Simulator(g, ctx)
    simulator.AdvanceTo(0.0005)                                  # the update at t = 0
    g.GetInputPort("tau").FixValue(ctx, np.where(np.arange(7) == 0, 1.5, 0.0))
    assert g.GetOutputPort("fault").Eval(ctx)[0] == 6            # 1.5 Nm in a period
    g.GetInputPort("tau").FixValue(ctx, np.where(np.arange(7) == 0, np.nan, 0.0))
    g.GetInputPort("status_utime").FixValue(ctx, [2000.0])
    simulator.AdvanceTo(0.0015)                                  # the update at 1 ms latches 8
    g.GetInputPort("tau").FixValue(ctx, np.zeros(7))
    assert g.GetOutputPort("fault").Eval(ctx)[0] == 8
    # Before any valid status, the torque is not a previous command.
    g = _gate(plant)
    ctx = _context(g, valid=0.0, utime=0.0)
    Simulator(g, ctx).AdvanceTo(0.0005)
    g.GetInputPort("status_valid").FixValue(ctx, [1.0])
    g.GetInputPort("status_utime").FixValue(ctx, [1000.0])
    g.GetInputPort("tau").FixValue(ctx, np.where(np.arange(7) == 0, 1.5, 0.0))
    assert g.GetOutputPort("fault").Eval(ctx)[0] == 0


@pytest.mark.parametrize("kw, message", [
    (dict(period=0.0), "period and status_timeout must be positive (s)"),
    (dict(status_timeout=0.0), "period and status_timeout must be positive (s)"),
    (dict(clock="steady"), "clock = 'steady': must be simulation or wall")])
def test_the_refusals(plant, kw, message):
    with pytest.raises(ValueError, match="^" + re.escape(message) + "$"):
        _gate(plant, **kw)


def test_the_wall_clock_restamps_the_command(plant):
    g = _gate(plant)
    assert lcmt_panda_command.decode(g.encoded(_context(g))).utime == 7
    wall = _gate(plant, clock="wall")
    utime = lcmt_panda_command.decode(wall.encoded(_context(wall))).utime
    assert abs(utime - time.time() * 1e6) < 1e6


def test_by_default_the_gate_publishes_every_period_what_it_is_given(plant):
    """Through LCM in this process (memq://, nothing on the network): a gate built without
    ``dry_run`` sends, with safe inputs and a valid status, one command a period (1 ms): at
    0, 1, 2 and 3 ms over 3.5 ms, each the given message (utime 7); with dry_run=True none."""
    for kw, expected in (({}, 4), (dict(dry_run=True), 0)):
        lcm = DrakeLcm("memq://gate_publishes")
        received = []
        lcm.Subscribe("PANDA_COMMAND", received.append)
        g = PandaCommandGate(lcm, "PANDA_COMMAND", plant, **kw)
        Simulator(g, _context(g)).AdvanceTo(0.0035)
        lcm.HandleSubscriptions(0)
        assert len(received) == expected, kw
        assert [lcmt_panda_command.decode(data).utime for data in received] == [7] * expected


def test_a_first_status_stamped_1_us_is_new(plant):
    """No status for 15 ms (within the 20 ms timeout), then one stamped utime 1 (a driver
    counting from its start), held. The update at 15 ms counts it as new: at 25.5 ms it is
    10.5 ms old, safe; at 35.5 ms 20.5 ms old, timed out (1). (Had the 'none yet' marker
    been utime 1, it would not count, and the gate would time out at 21 ms.)"""
    g = _gate(plant)
    ctx = _context(g, valid=0.0, utime=0.0)
    simulator = Simulator(g, ctx)
    simulator.AdvanceTo(0.0145)                                   # updates at 0 to 14 ms
    g.GetInputPort("status_valid").FixValue(ctx, [1.0])
    g.GetInputPort("status_utime").FixValue(ctx, [1.0])
    simulator.AdvanceTo(0.0255)
    assert g.GetOutputPort("fault").Eval(ctx)[0] == 0
    simulator.AdvanceTo(0.0355)
    assert g.GetOutputPort("fault").Eval(ctx)[0] == 1


def test_the_torque_rate_limit_holds_at_its_last_bit(plant):
    """"At most" 1 Nm + its 1e-6 Nm of rounding a period (as the torque limit is at most
    tau_max + 1e-9): a step of exactly 1.0 + 1e-6 Nm is safe either way, the next float above
    it is not."""
    g = _gate(plant)
    limit = 1.0 + 1e-6
    memory = np.concatenate([[1000.0, 0.0, 0.0, 1.0], np.zeros(7)])
    for d, code in ((limit, 0), (-limit, 0), (np.nextafter(limit, 2.0), 6)):
        assert g.check(_context(g, tau=np.where(np.arange(7) == 3, d, 0.0)), memory) == code, d
