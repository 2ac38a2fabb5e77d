"""The thesis's trajectory generator: one learning-step displacement is split
into small sub-set-points that the impedance controller tracks in turn."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.common.eigen_geometry import Quaternion
from pydrake.math import RigidTransform, RollPitchYaw, RotationMatrix
from pydrake.systems.framework import LeafSystem

def clip_action(a, max_translation: float, max_rotation: float):
    """Scale the translation (m) and rotation (rad) parts to their norm limits
    (the scenario's SubstepperConfig.max_translation and max_rotation)."""
    a = np.asarray(a, dtype=float).copy()
    for sl, limit in ((slice(0, 3), max_translation), (slice(3, 6), max_rotation)):
        n = np.linalg.norm(a[sl])
        if n > limit:
            a[sl] *= limit / n
    return a


@dataclass(frozen=True)
class Plan:
    """A learning step: from X_start to X_goal in ``n`` sub-set-points, each
    held ``ticks_per_substep`` ticks, then ``settle_ticks`` ticks at X_goal.
    With ``ramp_ticks`` > 0 the set-point instead moves continuously, its speed
    rising and falling over cosine ramps of that many ticks (see ramp_fraction):
    the move then lasts ``ramp_ticks`` longer."""
    X_start: RigidTransform
    X_goal: RigidTransform
    n: int
    ticks_per_substep: int
    settle_ticks: int
    tick: int          # ticks elapsed since the plan started
    count: int         # learning steps started so far
    ramp_ticks: int = 0
    hold: bool = False  # started from a zero action (the hand holds still)

    @property
    def moving_ticks(self) -> int:
        return moving_ticks(self.n * self.ticks_per_substep, self.ramp_ticks)

    @property
    def total_ticks(self) -> int:
        return self.moving_ticks + self.settle_ticks

    @property
    def done(self) -> bool:
        return self.tick >= self.total_ticks


def moving_ticks(cruise_ticks: int, ramp_ticks: int) -> int:
    """Ticks of a move that the linear profile makes in ``cruise_ticks``: the
    same with no ramp, else that plus the ramp (a move shorter than its ramp
    ramps over its own length: twice as long)."""
    if ramp_ticks <= 0 or cruise_ticks <= 0:
        return cruise_ticks
    return cruise_ticks + min(ramp_ticks, cruise_ticks)


def ramp_fraction(tick: float, cruise_ticks: int, ramp_ticks: int) -> float:
    """Fraction (0..1) of the move made after ``tick`` ticks of a move whose
    speed rises as (1 - cos(pi t / R)) / 2 over R ticks, cruises at the linear
    profile's speed 1 / ``cruise_ticks`` per tick and falls symmetrically (R the
    ramp, at most ``cruise_ticks``): speed and acceleration are continuous, the
    peak acceleration is pi / (2 R) times the cruise speed per tick."""
    r = min(ramp_ticks, cruise_ticks)
    total = cruise_ticks + r
    v = 1.0 / cruise_ticks

    def rise(u):
        return 0.5 * v * (u - r / math.pi * math.sin(math.pi * u / r))
    if tick <= 0:
        return 0.0
    if tick >= total:
        return 1.0
    if tick < r:
        return rise(tick)
    if tick > total - r:
        return 1.0 - rise(total - tick)
    return v * (tick - 0.5 * r)


# The plan lives in a discrete state vector (cheap to copy, unlike an abstract
# Python object): p_start 3, quaternion_start 4 (w x y z), p_goal 3,
# quaternion_goal 4, n, tick, count, hold (1: the plan's action was zero).
_STATE_SIZE = 18


def _pose_to_vector(X: RigidTransform) -> np.ndarray:
    q = X.rotation().ToQuaternion()
    return np.concatenate([X.translation(), [q.w(), q.x(), q.y(), q.z()]])


def _vector_to_pose(x) -> RigidTransform:
    return RigidTransform(Quaternion(x[3:7] / np.linalg.norm(x[3:7])), x[:3])


def _slerp(q0, q1, s) -> np.ndarray:
    """Unit-quaternion slerp (w x y z) along the shortest path."""
    return np.array(_slerp_scalars(list(q0), list(q1), s))


def _slerp_scalars(q0: list, q1: list, s: float) -> list:
    """``_slerp`` on Python floats (4-lists), what the set-point runs every
    tick: the same operations in the same order as numpy's on 4-vectors
    (elementwise IEEE arithmetic; the dot products summed left to right, as
    OpenBLAS's ddot does for 4 entries), at a fifth of the numpy calls' cost."""
    if s <= 0.0 or s >= 1.0:                  # the ends: no trigonometry
        q = q0 if s <= 0.0 else q1
    else:
        d = q0[0] * q1[0] + q0[1] * q1[1] + q0[2] * q1[2] + q0[3] * q1[3]
        if d < 0:
            q1, d = [-c for c in q1], -d
        if d > 1.0 - 1e-12:
            q = [a + s * (b - a) for a, b in zip(q0, q1)]
        else:
            th = math.acos(d)
            s0, s1, st = math.sin((1 - s) * th), math.sin(s * th), math.sin(th)
            q = [(s0 * a + s1 * b) / st for a, b in zip(q0, q1)]
    norm = math.sqrt(q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3])
    return [c / norm for c in q]


def _plan_vector(X_start, X_goal, n, tick, count, hold=False) -> np.ndarray:
    return np.concatenate([_pose_to_vector(X_start), _pose_to_vector(X_goal),
                           [n, tick, count, float(hold)]])


class TrajectorySubstepper(LeafSystem):
    """Input ``action`` (dx, dy, dz, droll, dpitch, dyaw; m and rad, expressed
    in the action frame A, default the hole frame) and ``X_WC`` (measured pose
    of the controlled frame). When the current plan is done, the next tick
    starts a new one with the clipped action, from the measured pose, or from
    the previous goal while the measured pose is within ``continue_threshold``
    (m) of it.
    Outputs: ``X_WC_desired`` (the current sub-set-point), ``X_WC_goal`` (the
    plan's end), ``step_done`` (1 once the plan and its settle time are over),
    ``step_count``.

    A degree of rotation takes ``substeps_per_degree`` sub-set-points (0, the
    default: ``substeps_per_mm``, one degree counts as one millimetre, the
    thesis's rule); a task that turns at another rate than it translates sets
    its own (SubstepperConfig.substeps_per_degree).
    ``ramp_ticks`` 0 (the default) holds each of the ``n`` sub-set-points
    ``ticks_per_substep`` ticks; above 0 the set-point moves continuously along
    the same path with cosine speed ramps of that many ticks at both ends
    (``ramp_fraction``), so that a large step starts and ends without a jump
    in the set-point's speed.

    Optional input ``move_time`` (1, s): when connected, a plan started then
    cruises at least that long (its ``n`` at least move_time / (ticks_per_substep
    x time_step)): a task that predicts how fast a move may go (the arm's joint
    speeds along it) slows that move alone; unconnected, the rates above alone
    set ``n``.

    ``end_holds_on_move`` (default False): a hold, a plan started from a zero
    action (all six components 0: the hand holds still, e.g. while the
    fingers close), then ends on the first tick whose action is not zero, and
    that tick starts the move's plan (``step_count`` + 1, the hold's
    ``step_done`` never 1). Off, a hold runs its full length (the one
    sub-set-point, its ramp and the settle ticks) like any plan, so a move
    asked for during it waits for its end: a timed phase's end is then rounded
    up to the holds' grid, and a one-tick earlier or later end of the phase
    before it can become a whole hold's difference (docs/hardware.md, "The
    rate limit"). Pick-and-place turns it on (SubstepperConfig.
    end_holds_on_move)."""

    def __init__(self, *, R_WA=RotationMatrix(), substeps_per_mm: float = 10.0,
                 ticks_per_substep: int = 1, settle_ticks: int = 30,
                 min_substeps: int = 1, time_step: float = 0.001,
                 X_WC_initial=RigidTransform(),
                 max_translation: float, max_rotation: float,
                 continue_threshold: float = 0.0, substeps_per_degree: float = 0.0,
                 ramp_ticks: int = 0, end_holds_on_move: bool = False):
        super().__init__()
        self.end_holds_on_move = bool(end_holds_on_move)
        if substeps_per_degree < 0 or ramp_ticks < 0:
            raise ValueError("substeps_per_degree >= 0 (0: substeps_per_mm), ramp_ticks >= 0")
        self._per_deg = float(substeps_per_degree or substeps_per_mm)
        self._ramp = int(ramp_ticks)
        self._continue = float(continue_threshold)
        if substeps_per_mm <= 0 or ticks_per_substep < 1 or settle_ticks < 0 or min_substeps < 1:
            raise ValueError("substeps_per_mm > 0, ticks_per_substep >= 1, settle_ticks >= 0, min_substeps >= 1")
        self._R_WA = RotationMatrix(R_WA)
        self._per_mm = float(substeps_per_mm)
        self._tps = int(ticks_per_substep)
        self._settle = int(settle_ticks)
        self._min_substeps = int(min_substeps)
        self._max_t, self._max_r = float(max_translation), float(max_rotation)
        self._action = self.DeclareVectorInputPort("action", 6)
        self._X_WC = self.DeclareAbstractInputPort("X_WC", AbstractValue.Make(RigidTransform()))
        self._move_time = self.DeclareVectorInputPort("move_time", 1)
        self._substep_time = self._tps * float(time_step)
        # A finished, empty plan (tick = settle) holds X_WC_initial.
        self._plan = self.DeclareDiscreteState(
            _plan_vector(X_WC_initial, X_WC_initial, 0, self._settle, 0))
        self.DeclarePeriodicDiscreteUpdateEvent(
            period_sec=time_step, offset_sec=0.0, update=self._Update)
        ticket = {self.discrete_state_ticket(self._plan)}
        self.DeclareAbstractOutputPort(
            "X_WC_desired", lambda: AbstractValue.Make(RigidTransform()),
            self._CalcSetpoint, prerequisites_of_calc=ticket)
        self.DeclareAbstractOutputPort(
            "X_WC_goal", lambda: AbstractValue.Make(RigidTransform()),
            lambda c, out: out.set_value(self.plan(c).X_goal), prerequisites_of_calc=ticket)
        self.DeclareVectorOutputPort(
            "step_done", 1, lambda c, out: out.SetFromVector([float(self.plan(c).done)]),
            prerequisites_of_calc=ticket)
        self.DeclareVectorOutputPort(
            "step_count", 1, lambda c, out: out.SetFromVector([float(self.plan(c).count)]),
            prerequisites_of_calc=ticket)

    def _CalcSetpoint(self, context, output):
        # On Python floats (one tolist): the same arithmetic as on numpy's
        # slices, a third of the cost per tick.
        x = context.get_discrete_state(self._plan).get_value().tolist()
        n, tick = int(x[14]), int(x[15])
        if self._ramp > 0 and n > 0:
            s = ramp_fraction(tick + 1, n * self._tps, self._ramp)
        else:
            i = min(n, tick // self._tps + 1) if n > 0 else 0
            s = i / n if n > 0 else 1.0
        r = 1 - s
        # p as an array: a list sends pybind through RigidTransform's other
        # overloads first (9 us instead of 4).
        p = np.array([r * x[0] + s * x[7], r * x[1] + s * x[8], r * x[2] + s * x[9]])
        w, qx, qy, qz = _slerp_scalars(x[3:7], x[10:14], s)
        output.set_value(RigidTransform(Quaternion(w, qx, qy, qz), p))

    def plan(self, context) -> Plan:
        x = context.get_discrete_state(self._plan).get_value()
        return Plan(_vector_to_pose(x[:7]), _vector_to_pose(x[7:14]), int(x[14]), self._tps,
                    self._settle, int(x[15]), int(x[16]), self._ramp, bool(x[17]))

    def num_substeps(self, action) -> int:
        a = clip_action(action, self._max_t, self._max_r)
        mm = 1000.0 * np.linalg.norm(a[:3])
        # Rotation is slerped over the same sub-steps, at its own rate per degree.
        deg = math.degrees(np.linalg.norm(a[3:]))
        return max(self._min_substeps,
                   int(math.ceil(max(mm * self._per_mm, deg * self._per_deg) - 1e-9)))

    def step_ticks(self, action) -> int:
        """Ticks that a learning step with this action lasts, settle included."""
        return moving_ticks(self.num_substeps(action) * self._tps, self._ramp) + self._settle

    def goal(self, X_WC: RigidTransform, action) -> RigidTransform:
        a = clip_action(action, self._max_t, self._max_r)
        p = X_WC.translation() + self._R_WA @ a[:3]
        R_A = RotationMatrix(RollPitchYaw(a[3:]))
        R = self._R_WA @ R_A @ self._R_WA.inverse() @ X_WC.rotation()
        return RigidTransform(R, p)

    def _Update(self, context, discrete_state):
        x = context.get_discrete_state(self._plan).get_value()
        n, tick, count = int(x[14]), int(x[15]), int(x[16])
        done = tick >= moving_ticks(n * self._tps, self._ramp) + self._settle
        action = None
        if not done and self.end_holds_on_move and x[17]:   # a hold: cut short by a move?
            action = self._action.Eval(context)
            done = bool(np.any(action != 0.0))
        if done:                                           # the next plan starts
            if action is None:
                action = self._action.Eval(context)
            X = RigidTransform(self._X_WC.Eval(context))   # copy: Eval aliases the cache
            # Continue from the last goal while tracking it closely (no lag is
            # lost); restart from the measured pose once blocked (no windup).
            if count > 0 and np.linalg.norm(x[7:10] - X.translation()) < self._continue:
                X = _vector_to_pose(x[7:14])
            n = self.num_substeps(action)
            if self._move_time.HasValue(context):      # read at a plan's start only
                n = max(n, int(math.ceil(self._move_time.Eval(context)[0] / self._substep_time
                                         - 1e-9)))
            new = _plan_vector(X, self.goal(X, action), n, 0, count + 1,
                               hold=not np.any(np.asarray(action) != 0.0))
        else:
            new = x.copy()
            new[15] = tick + 1
        discrete_state.set_value(self._plan, new)

    def Hold(self, context, X_WC: RigidTransform):
        """Reset: hold X_WC with a finished plan (step_count 0)."""
        context.SetDiscreteState(self._plan, _plan_vector(X_WC, X_WC, 0, self._settle, 0))
