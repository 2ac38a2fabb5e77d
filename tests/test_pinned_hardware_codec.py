"""systems/hardware/lcm_codec.py's checks and PandaStatusCheck where mutation testing
found them unchecked (docs/testing.md, "Mutation testing"): the default joint count
(the Panda's 7), every array checked, the command's torque count and array both
checked, an invalid status replaced by an empty one, another joint count honoured."""

from drake import lcmt_panda_command, lcmt_panda_status

from systems.hardware.lcm_codec import (PANDA_STATUS_SERIALIZER, STATUS_ARRAYS, command_is_valid,
                                        status_is_valid)
from systems.hardware.panda_status_check import PandaStatusCheck


def _status(n=7, short=None):
    msg = lcmt_panda_status()
    msg.utime, msg.num_joints = 1000, n
    for name in STATUS_ARRAYS:
        setattr(msg, name, [0.1] * (n - 1 if name == short else n))
    return msg


def _command(num_joint_torque, length):
    msg = lcmt_panda_command()
    msg.num_joint_torque, msg.joint_torque = num_joint_torque, [0.0] * length
    msg.control_mode_expected = lcmt_panda_status.CONTROL_MODE_TORQUE
    return msg


def test_a_status_has_seven_joints_in_every_array_by_default():
    assert status_is_valid(_status())
    for name in STATUS_ARRAYS:
        assert not status_is_valid(_status(short=name)), name
    assert not status_is_valid(_status(6))


def test_a_command_needs_its_count_and_its_array_to_agree():
    assert command_is_valid(_command(7, 7))
    assert not command_is_valid(_command(6, 7))
    assert not command_is_valid(_command(7, 6))


def _check(system, msg):
    """(valid, the message passed on) for a status message fixed at the input."""
    serializer = PANDA_STATUS_SERIALIZER()
    value = serializer.CreateDefaultValue()
    serializer.Deserialize(msg.encode(), value)
    ctx = system.CreateDefaultContext()
    system.GetInputPort("lcmt_panda_status").FixValue(ctx, value)
    out = system.GetOutputPort("lcmt_panda_status").EvalAbstract(ctx)
    return system.GetOutputPort("valid").Eval(ctx)[0], lcmt_panda_status.decode(serializer.Serialize(out))


def test_the_status_check_passes_a_valid_status_and_empties_an_invalid_one():
    valid, passed = _check(PandaStatusCheck(), _status())
    assert valid == 1 and passed.num_joints == 7 and passed.utime == 1000
    valid, passed = _check(PandaStatusCheck(), _status(6))                # 6 joints, 7 expected
    assert valid == 0 and passed.num_joints == 0 and passed.utime == 0


def test_the_status_check_honours_another_joint_count():
    valid, passed = _check(PandaStatusCheck(num_joints=6), _status(6))
    assert valid == 1 and passed.num_joints == 6
