"""A test helper: the screw policy's outputs at a hand-set state and time."""


def gripper_at(policy, s, t):
    """The gripper command (width m, force N) of state ``s`` at time ``t`` (s)."""
    c = policy.CreateDefaultContext()
    c.SetDiscreteState(s)
    c.SetTime(t)
    return list(policy.GetOutputPort("gripper_command").Eval(c))
