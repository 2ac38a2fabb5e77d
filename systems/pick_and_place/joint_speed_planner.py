"""How long a straight move of the hand must take for the arm's joints to stay
within their datasheet speeds, and its set-point within the datasheet's
Cartesian accelerations: the timing of pick-and-place's moves."""

import math

import numpy as np
from pydrake.math import RollPitchYaw, RotationMatrix
from pydrake.multibody.tree import JacobianWrtVariable
from pydrake.systems.framework import LeafSystem

from systems.control.cartesian_impedance_controller import rotation_vector
from systems.control.trajectory_substepper import clip_action, moving_ticks, ramp_fraction

_ORIGIN = np.zeros(3)


def joint_rates_along(plant, frame_C, q0, V_WC, samples: int = 16):
    """|dq/ds| (rad per unit s) along the straight move s in [0, 1] of frame C
    whose spatial displacement in W is ``V_WC`` = (rotation vector rad,
    translation m): the slerp's angular velocity and the line's velocity are
    constant in W, so dX_WC/ds = V_WC along the whole move. The joints follow
    it as the impedance controller moves them once its posture damping has
    acted: that damping (a joint-space -d v projected by N^T) drains every
    joint velocity with a component N^T v != 0, so the arm settles on the
    joint velocity in the range of J^T, the pseudo-inverse's minimum-norm one
    (our reading of the law; the measured speeds bear it out, below): dq/ds = J^+(q) V_WC,
    J^+ = J^T (J J^T)^-1, integrated from ``q0`` (rad)
    by the midpoint rule over ``samples`` steps. Returns (s: samples + 1 points
    from 0 to 1, q there (rad) and |dq/ds| there: (samples + 1) x 7 each). A
    move at constant speed that takes T seconds turns joint j at |dq_j/ds| / T."""
    context = plant.CreateDefaultContext()
    V = np.asarray(V_WC, float)
    world = plant.world_frame()

    def rate(q):
        plant.SetPositions(context, q)
        J = plant.CalcJacobianSpatialVelocity(context, JacobianWrtVariable.kV, frame_C,
                                              _ORIGIN, world, world)
        return J.T @ np.linalg.solve(J @ J.T, V)

    q = np.asarray(q0, float).copy()
    h = 1.0 / samples
    path, rates = [q], []
    for _ in range(samples):
        f1 = rate(q)
        rates.append(np.abs(f1))
        q = q + h * rate(q + 0.5 * h * f1)
        path.append(q)
    rates.append(np.abs(rate(q)))
    return np.linspace(0.0, 1.0, samples + 1), np.array(path), np.array(rates)


def peak_joint_speeds(s, rates, cruise_ticks: int, ramp_ticks: int, time_step: float):
    """Peak speed (rad/s, 7) of each joint over a move whose progress follows
    the sub-stepper's profile (systems.control.trajectory_substepper.
    ramp_fraction: ``cruise_ticks`` at the linear speed, cosine ramps of
    ``ramp_ticks``), the joint rates |dq/ds| (``rates`` at ``s``, linearly
    interpolated) times the progress's speed in each tick."""
    total = moving_ticks(cruise_ticks, ramp_ticks)
    progress = np.array([ramp_fraction(k, cruise_ticks, ramp_ticks) for k in range(total + 1)])
    speed = np.diff(progress) / time_step
    middle = 0.5 * (progress[1:] + progress[:-1])
    return np.array([np.max(np.interp(middle, s, rates[:, j]) * speed)
                     for j in range(rates.shape[1])])


def least_ramped_ticks(length: float, max_acceleration: float, ramp_ticks: int,
                       time_step: float) -> int:
    """The least cruise ticks C (at least 1) of a move of ``length`` (m, or rad)
    whose set-point follows the sub-stepper's ramped profile
    (systems.control.trajectory_substepper.ramp_fraction: cosine ramps of
    r = min(``ramp_ticks``, C) ticks around a cruise of length / C per tick)
    for which its peak acceleration, pi / 2 x (length / (C dt)) / (r dt),
    stays within ``max_acceleration`` (m/s^2, or rad/s^2). A move at least
    as long as its ramp peaks at pi length / (2 C R dt^2); a shorter one
    ramps over its own length and peaks at pi length / (2 C^2 dt^2), which
    grows as the move shrinks (a 45 mm move at 0.67 m/s with 150-tick ramps,
    68 ticks: 15.3 m/s^2, where the full ramp makes 7.0). 0 with nothing to move or
    without a ramp (a linear profile's speed jumps at its ends: no
    acceleration bound applies)."""
    if length <= 0 or ramp_ticks <= 0:
        return 0
    x = 0.5 * math.pi * length / (max_acceleration * time_step ** 2)   # C * r needed
    short = math.ceil(math.sqrt(x) - 1e-9)          # r = C: C^2 >= x
    if short <= ramp_ticks:
        return max(1, short)
    return math.ceil(x / ramp_ticks - 1e-9)         # r = R: C R >= x


class JointSpeedPlanner(LeafSystem):
    """Inputs: ``action`` (6: the sub-stepper's action, dx, dy, dz m and roll,
    pitch, yaw rad in the action frame A, R_WA given) and ``panda_state``
    (14: the arm's q rad, v rad/s).
    Output ``move_time`` (1, s): the least cruise time of the straight move
    that the action asks for (clipped as the sub-stepper clips it, from where
    C is now) for which every joint j's predicted speed stays within
    ``margin`` x ``velocity_limits[j]`` (rad/s; the Panda's datasheet,
    models.panda). The prediction: the joint rates |dq_j/ds| along the move
    (``joint_rates_along`` on ``plant``, the controller's model of the arm,
    read only) times the progress's speed of the sub-stepper's ramped profile
    (``peak_joint_speeds``, ``ramp_ticks`` and ``time_step`` as the
    sub-stepper's); the least whole number of ticks found by bisection (the
    peak falls as the move lengthens). The sub-stepper's move_time input reads
    it when a plan starts, so a move is as fast as the set-point's rates allow
    where the arm's kinematics allow it and slower only where a joint would run
    ahead (joint 7 when the hand passes near the base's axis). And at least
    long enough that the set-point's peak acceleration stays within
    ``max_acceleration`` (m/s^2) and ``max_angular_acceleration`` (rad/s^2;
    the Panda's Cartesian datasheet limits, models.panda), ``least_ramped_ticks``:
    diagrams.scenario.check_motion_limits checks a full ramp's, but a move
    shorter than its ramp ramps over its own length, faster. Such moves (the
    regrip's 45 mm descent, the few-millimetre corrections after a move) had
    asked the impedance controller for torques changing faster than the
    Panda's 1000 N m/s, so its command ran at that rate limit for tens of
    ticks, where the hardware path's one-tick LCM delay parted the two
    paths by millimetres (docs/hardware.md, "The rate limit"). Default: no
    acceleration bound. Measured
    against the plant's joint speeds over seeded episodes (docs/throughput.md,
    "Planned joint speeds"): the largest share of each free move (the
    approach, the regrip turn, the transport) within 0.05 of the prediction,
    smaller ones up to 0.23 off; the dynamically consistent inverse (M^-1 J^T (J M^-1 J^T)^-1), which the
    controller's accelerations follow, put joint 3's share at 0.9 in a
    transport where it reached 0.22.

    No state: a pure function of the inputs, evaluated by its reader at the
    start of a move only."""

    def __init__(self, plant, frame_C, *, velocity_limits, margin: float,
                 max_translation: float, max_rotation: float, ramp_ticks: int,
                 time_step: float, R_WA=RotationMatrix(), samples: int = 16,
                 max_acceleration: float = math.inf, max_angular_acceleration: float = math.inf):
        super().__init__()
        limits = np.asarray(velocity_limits, float)
        if not 0 < margin <= 1 or limits.shape != (7,) or np.any(limits <= 0) or samples < 1 \
                or ramp_ticks < 0 or time_step <= 0:
            raise ValueError("margin in (0, 1], 7 positive velocity limits (rad/s), "
                             "samples >= 1, ramp_ticks >= 0, time_step > 0")
        if not (max_acceleration > 0 and max_angular_acceleration > 0):
            raise ValueError("max_acceleration (m/s^2) and max_angular_acceleration (rad/s^2) "
                             "must be positive")
        self._accel = (float(max_angular_acceleration), float(max_acceleration))
        self._plant, self._frame_C = plant, frame_C
        self._speed = margin * limits
        self._max_t, self._max_r = float(max_translation), float(max_rotation)
        self._ramp, self._dt = int(ramp_ticks), float(time_step)
        self._R_WA = RotationMatrix(R_WA)
        self._samples = int(samples)
        self._action = self.DeclareVectorInputPort("action", 6)
        self._state = self.DeclareVectorInputPort("panda_state", 14)
        self.DeclareVectorOutputPort(
            "move_time", 1, self._CalcMoveTime,
            prerequisites_of_calc={self._action.ticket(), self._state.ticket()})

    def displacement(self, action) -> np.ndarray:
        """The move's spatial displacement V_WC (rotation vector rad,
        translation m; W) for ``action``, as the sub-stepper's goal makes it:
        R_goal = R_WA R_A R_WA^T R_WC, p_goal = p_WC + R_WA dp_A."""
        a = clip_action(action, self._max_t, self._max_r)
        R_A = RotationMatrix(RollPitchYaw(a[3:])).matrix()
        R_WA = self._R_WA.matrix()
        return np.concatenate([rotation_vector(R_WA @ R_A @ R_WA.T), R_WA @ a[:3]])

    def acceleration_ticks(self, V) -> int:
        """The least cruise ticks of the move V (rotation vector rad,
        translation m) for which its set-point's peak angular and linear
        accelerations stay within their bounds (``least_ramped_ticks``)."""
        return max(least_ramped_ticks(float(np.linalg.norm(V[3 * i:3 * i + 3])), a, self._ramp,
                                      self._dt) if math.isfinite(a) else 0
                   for i, a in enumerate(self._accel))

    def move_time(self, action, q) -> float:
        """The least cruise time (s, whole ticks) of the move ``action`` asks
        for from q (rad): its joints' speeds and its set-point's accelerations
        within their bounds."""
        V = self.displacement(action)
        if not np.any(V):
            return 0.0
        return max(self.joint_speed_ticks(V, q), self.acceleration_ticks(V)) * self._dt

    def joint_speed_ticks(self, V, q) -> int:
        """The least cruise ticks of the move V from q (rad) that keep every
        joint's predicted speed within its share of the limit."""
        s, _, rates = joint_rates_along(self._plant, self._frame_C, q, V, self._samples)

        def fast(ticks):
            return np.any(peak_joint_speeds(s, rates, ticks, self._ramp, self._dt) > self._speed)
        # At constant speed over the whole move (no ramp) the peak is the
        # largest rate over the cruise time: that many ticks always suffice.
        hi = max(1, int(np.ceil(np.max(rates / self._speed) / self._dt)))
        lo = 0                        # fast(lo) or lo == 0
        while hi - lo > 1:
            mid = (lo + hi) // 2
            lo, hi = (mid, hi) if fast(mid) else (lo, mid)
        return hi

    def _CalcMoveTime(self, context, output):
        output.SetFromVector([self.move_time(self._action.Eval(context),
                                             self._state.Eval(context)[:7])])
