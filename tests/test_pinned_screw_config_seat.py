"""The screw config's seat torque against the scene's running torque, by hand
(docs/testing.md, "Tenth pass"): the seat detector must exceed the torque the running
thread needs (NutBoltScene.running_torque, 0.3 N m by default; 0.5 N m here), or be
null; the refusal is one whole message."""

import dataclasses
import re

import pytest

from diagrams.screw import ScrewConfig


def _with(seat, running=0.5):
    c = ScrewConfig()
    scenario = dataclasses.replace(c.scenario, scene=dataclasses.replace(c.scene,
                                                                         running_torque=running))
    return dataclasses.replace(c, scenario=scenario,
                               policy=dataclasses.replace(c.policy, seat_torque=seat))


@pytest.mark.parametrize("seat", [0.5, 0.4])
def test_a_seat_torque_at_or_below_the_running_torque_is_refused_whole(seat):
    message = (f"ScrewConfig.policy.seat_torque = {seat!r}: must exceed the scene's "
               "running_torque (0.5 N m: the running thread would read as the seat) or be null")
    with pytest.raises(ValueError, match="^" + re.escape(message) + "$"):
        _with(seat).validate()


def test_a_seat_torque_above_the_running_torque_or_none_is_accepted():
    _with(0.5000001).validate()
    _with(None).validate()
    assert ScrewConfig().scene.running_torque == 0.3 and ScrewConfig().policy.seat_torque == 0.6
    ScrewConfig().validate()
