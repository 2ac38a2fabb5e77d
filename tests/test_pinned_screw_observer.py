"""The screw task's observer, every output by hand (docs/testing.md, "Mutation testing"):
success (done, and the nut within seat_tolerance = 0.02 rad of the target, at most),
done, reward = -|angle - target| / 2 pi, turns = (start - angle) / 2 pi, the peak
contact torque updated every time_step = 1 ms, the refusals."""

import math
import re

import numpy as np
import pytest
from pydrake.systems.analysis import Simulator

from systems.screw.screw_observer import ScrewObserver


def _outputs(obs, angle, done, start=12.0, target=None, rate=-3.0, torque=0.0):
    ctx = obs.CreateDefaultContext()
    if target is None:
        obs.SetEpisode(ctx, start)
    else:
        obs.SetEpisode(ctx, start, target)
    obs.GetInputPort("nut_state").FixValue(ctx, [angle, rate])
    obs.GetInputPort("nut_contact_torque").FixValue(ctx, [torque])
    obs.GetInputPort("done").FixValue(ctx, [done])
    return {n: obs.GetOutputPort(n).Eval(ctx)[0] for n in ("success", "done", "reward", "turns")}


def test_success_is_done_within_the_seat_tolerance_at_most():
    obs = ScrewObserver()                                   # 0.02 rad, target 0 by default
    assert _outputs(obs, 0.02, 1.0)["success"] == 1         # exactly at the tolerance
    assert _outputs(obs, 0.03, 1.0)["success"] == 0
    assert _outputs(obs, 0.0, 0.0)["success"] == 0          # seated, but not done
    assert _outputs(obs, 0.51, 1.0, target=0.5)["success"] == 1
    assert _outputs(obs, 0.53, 1.0, target=0.5)["success"] == 0


def test_done_is_the_policys_done_above_zero():
    obs = ScrewObserver()
    assert _outputs(obs, 1.0, 0.0)["done"] == 0
    assert _outputs(obs, 1.0, 0.5)["done"] == 1


def test_reward_is_minus_the_turns_left_and_turns_are_the_turns_done():
    obs = ScrewObserver()
    o = _outputs(obs, 0.5 + 2 * math.pi, 0.0, start=12.0, target=0.5)
    assert o["reward"] == pytest.approx(-1.0, abs=1e-12)
    assert o["turns"] == pytest.approx((12.0 - 0.5) / (2 * math.pi) - 1.0, abs=1e-12)
    o = _outputs(obs, 12.0 - 4 * math.pi, 0.0, start=12.0)
    assert o["turns"] == pytest.approx(2.0, abs=1e-12)
    assert o["reward"] == pytest.approx(-abs(12.0 - 4 * math.pi) / (2 * math.pi), abs=1e-12)   # target 0


def test_the_peak_torque_is_updated_every_millisecond():
    obs = ScrewObserver()
    ctx = obs.CreateDefaultContext()
    obs.SetEpisode(ctx, 1.0)
    obs.GetInputPort("nut_state").FixValue(ctx, [1.0, 0.0])
    obs.GetInputPort("nut_contact_torque").FixValue(ctx, [-3.0])
    obs.GetInputPort("done").FixValue(ctx, [0.0])
    simulator = Simulator(obs, ctx)
    simulator.AdvanceTo(0.0015)                               # updates at 0, 1 ms
    assert obs.GetOutputPort("peak_torque").Eval(ctx)[0] == 3.0
    obs.GetInputPort("nut_contact_torque").FixValue(ctx, [5.0])
    simulator.AdvanceTo(0.0019)                               # none since 1 ms
    assert obs.GetOutputPort("peak_torque").Eval(ctx)[0] == 3.0
    simulator.AdvanceTo(0.0021)                               # the one at 2 ms
    assert obs.GetOutputPort("peak_torque").Eval(ctx)[0] == 5.0
    obs.GetInputPort("nut_contact_torque").FixValue(ctx, [1.0])
    simulator.AdvanceTo(0.0041)                               # a peak, not the latest
    assert obs.GetOutputPort("peak_torque").Eval(ctx)[0] == 5.0


@pytest.mark.parametrize("kw", [dict(seat_tolerance=0.0), dict(seat_tolerance=-0.01), dict(time_step=0.0),
                                dict(time_step=-0.001)])
def test_the_refusals(kw):
    message = "seat_tolerance (rad) and time_step (s) must be positive"
    with pytest.raises(ValueError, match="^" + re.escape(message) + "$"):
        ScrewObserver(**kw)
