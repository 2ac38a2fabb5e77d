"""Bytes of Drake's C++ LCM messages, for Python systems beside Drake's.

Drake's ``PandaStatusReceiver``/``PandaCommandSender`` exchange C++ message
objects that Python cannot read; their serializers turn them into the wire
bytes, which the Python message classes decode."""

import pydrake.systems.lcm as _lcm
from drake import lcmt_panda_command, lcmt_panda_status

PANDA_STATUS_SERIALIZER = getattr(_lcm, "_Serializer_𝓣lcmt_panda_status𝓤")
PANDA_COMMAND_SERIALIZER = getattr(_lcm, "_Serializer_𝓣lcmt_panda_command𝓤")

#: The arrays of a lcmt_panda_status, each num_joints long.
STATUS_ARRAYS = ("joint_position", "joint_position_desired", "joint_velocity",
                 "joint_velocity_desired", "joint_acceleration_desired", "joint_torque",
                 "joint_torque_desired", "joint_torque_external")


def status_is_valid(msg: lcmt_panda_status, num_joints: int = 7) -> bool:
    """num_joints as expected and every array that long."""
    return msg.num_joints == num_joints and all(
        len(getattr(msg, name)) == num_joints for name in STATUS_ARRAYS)


def command_is_valid(msg: lcmt_panda_command, num_joints: int = 7) -> bool:
    """A torque-mode command: num_joint_torque torques, no positions or
    velocities, control_mode_expected torque (drake-franka-driver's checks)."""
    return (msg.control_mode_expected == lcmt_panda_status.CONTROL_MODE_TORQUE
            and msg.num_joint_position == 0 and msg.num_joint_velocity == 0
            and msg.num_joint_torque == num_joints and len(msg.joint_torque) == num_joints)
