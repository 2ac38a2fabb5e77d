"""The nominal pick-and-place policy: a state machine with declared state."""

import math

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.math import RigidTransform, RollPitchYaw
from pydrake.systems.framework import (BasicVector, LeafSystem, NumericParameterIndex,
                                       ValueProducer)

from systems.control.pose_math import R_down, hand_yaw, wrap

# Phases, in order.
(APPROACH, DESCEND, CLOSE, REGRIP_OPEN, REGRIP_TURN, REGRIP_LOWER, REGRIP_CLOSE, LIFT,
 TRANSPORT, LOWER, RELEASE, RETREAT, DONE) = range(13)
PHASES = ("approach", "descend", "close", "regrip_open", "regrip_turn", "regrip_lower",
          "regrip_close", "lift", "transport", "lower", "release", "retreat", "done")
#: Phases in which the object should be between the fingers.
HOLDING = (LIFT, TRANSPORT, LOWER)
OPEN_WIDTH = 0.08       # m


def nearest_equivalent(yaw: float, reference: float, symmetry: float) -> float:
    """The yaw + k * symmetry (rad) closest to ``reference``."""
    k = round((reference - yaw) / symmetry)
    return yaw + k * symmetry


class PickPlacePolicy(LeafSystem):
    """Inputs: ``X_WC`` (measured pose of the tool frame C between the finger
    pads, abstract RigidTransform), ``gripper_state`` (4: finger openings m,
    their rates m/s).
    Numeric parameter ``estimates`` (8): the object's estimated centre
    (x, y, z; m, world) and yaw (rad) where it rests, then the place target's
    (x, y, z of the object centre once placed; yaw): set at reset.
    Outputs: ``action`` (6: dx, dy, dz in m and roll, pitch, yaw in rad, world
    frame: the displacement of C toward the phase's target, for the
    sub-stepper to clip; zero in the timed phases, the closes and opens,
    where the hand holds still: steps of a fixed length there, so that the
    move after a timed phase starts at the same step boundary whether C sat
    a millimetre higher or lower, as on the hardware path, docs/hardware.md;
    the task's sub-stepper ends such a hold on the tick the next phase asks
    for its move, SubstepperConfig.end_holds_on_move),
    ``gripper_command`` (width m, force N), ``phase``, ``done`` (1 in the
    last phase).

    Discrete state: (phase, ticks spent in it), updated every ``time_step``.
    With the hand pointing down its yaw is joint 1's angle (the arm turned
    toward a point at azimuth atan2(y, x) from the base) less joint 7's, so
    the yaws are chosen to keep joint 7 from turning against joint 1 (which
    drove it past its 2.61 rad/s): the grasp yaw is the object's estimated yaw
    plus the multiple of 90 degrees (a cube's symmetry; the hand's own is 180)
    nearest ``home_yaw`` (the hand's yaw at the start; default
    ``reference_yaw``) turned by the object's azimuth, joint 7 then within 45
    degrees of where it starts; the regrip a quarter turn toward
    ``reference_yaw`` (the hand yaw at which joint 7 is mid-range, 0 rad, at
    azimuth 0) turned by the azimuth; the place yaw puts the object at its
    target yaw, again modulo 90 degrees, with joint 7 within 45 degrees of
    where the regrip left it. Joint 7 stays within about 2.4 rad of
    mid-range (its limits are 2.9 rad).

    Regrip: the first squeeze centres the object between the pads along the
    closing axis only; along the pads it stays where the estimate put the
    hand (up to the estimate error off). So the hand opens, rises
    ``regrip_lift`` (the open pads would otherwise sweep the cube's corners),
    turns 90 degrees about the vertical, comes down and squeezes again, which
    centres it along the other axis as well: the place error is then the
    place estimate's alone."""

    def __init__(self, *, reference_yaw: float, approach_height: float = 0.08,
                 place_clearance: float = 0.003, position_tolerance: float = 0.003,
                 yaw_tolerance: float = 0.03, close_time: float = 0.1,
                 release_time: float = 0.08, blocked_time: float = 1.5,
                 squeeze_force: float = 40.0, symmetry: float = math.pi / 2,
                 regrip_lift: float = 0.045, time_step: float = 0.001,
                 home_yaw: float | None = None):
        super().__init__()
        self._home = float(reference_yaw if home_yaw is None else home_yaw)
        if min(approach_height, position_tolerance, yaw_tolerance, close_time,
               release_time, blocked_time, squeeze_force, time_step) <= 0:
            raise ValueError("heights, tolerances, times and the force must be positive")
        self._ref = float(reference_yaw)
        self._h, self._clear = float(approach_height), float(place_clearance)
        self._tol_p, self._tol_yaw = float(position_tolerance), float(yaw_tolerance)
        self._ticks = {CLOSE: round(close_time / time_step),
                       REGRIP_OPEN: round(release_time / time_step),
                       REGRIP_CLOSE: round(close_time / time_step),
                       RELEASE: round(release_time / time_step)}
        self._blocked = round(blocked_time / time_step)
        self._force, self._symmetry = float(squeeze_force), float(symmetry)
        self._lift = float(regrip_lift)
        self._X_WC = self.DeclareAbstractInputPort("X_WC", AbstractValue.Make(RigidTransform()))
        self._gripper = self.DeclareVectorInputPort("gripper_state", 4)
        self._estimates = self.DeclareNumericParameter(BasicVector(np.zeros(8)))
        #: The numeric parameter of the estimates (p_WO, yaw_O, p_WTarget, yaw_Target).
        self.estimate_parameter = self._estimates
        # Every phase's target (p_WC, hand yaw), a function of the estimates
        # alone: computed when they change (at reset), not at every tick's
        # update (a fifth of the task's Python time per tick, profiled).
        self._targets = self.DeclareCacheEntry(
            description="each phase's target (p_WC m, hand yaw rad)",
            value_producer=ValueProducer(
                allocate=lambda: AbstractValue.Make(()), calc=self._CalcTargets),
            prerequisites_of_calc={self.numeric_parameter_ticket(
                NumericParameterIndex(self._estimates))})
        self._state = self.DeclareDiscreteState(2)          # phase, ticks in phase
        self.DeclarePeriodicDiscreteUpdateEvent(period_sec=time_step, offset_sec=0.0,
                                                update=self._Update)
        self.DeclareVectorOutputPort("action", 6, self._CalcAction)
        self.DeclareVectorOutputPort("gripper_command", 2, self._CalcGripper)
        self.DeclareVectorOutputPort("phase", 1, lambda c, o: o.SetFromVector([self.phase(c)]))
        self.DeclareVectorOutputPort(
            "done", 1, lambda c, o: o.SetFromVector([float(self.phase(c) == DONE)]))

    # -- parameters and state ---------------------------------------------
    def SetEstimates(self, context, p_WO, yaw_O, p_WTarget, yaw_Target):
        """The object's and the place target's estimated centres (m) and yaws (rad)."""
        context.get_mutable_numeric_parameter(self._estimates).SetFromVector(
            np.concatenate([p_WO, [yaw_O], p_WTarget, [yaw_Target]]))

    def phase(self, context) -> int:
        return int(context.get_discrete_state(self._state).get_value()[0])

    def reference_at(self, p_W) -> float:
        """The hand yaw (rad) at which joint 7 is mid-range with the hand over
        ``p_W``: ``reference_yaw`` turned by the base's azimuth of the point
        (joint 1 turns the arm toward it; the Panda's base is at W's origin)."""
        return self._ref + math.atan2(p_W[1], p_W[0])

    def yaws(self, context):
        """(first grasp hand yaw, regrip hand yaw, place hand yaw) in rad: the
        regrip is a quarter turn toward the reference yaw over the object."""
        e = context.get_numeric_parameter(self._estimates).get_value()
        ref_pick, ref_place = self.reference_at(e[0:3]), self.reference_at(e[4:7])
        # The grasp nearest the hand yaw that keeps joint 7 where it starts
        # (home_yaw turned by the object's azimuth): the approach turns the hand
        # with joint 1 (nearest the mid-range reference, joint 7 ran to 2.95
        # rad/s in the approach).
        grasp = nearest_equivalent(e[3], self._home + math.atan2(e[1], e[0]), self._symmetry)
        regrip = grasp + math.copysign(0.5 * math.pi, ref_pick - grasp)
        # Joint 7 about where it was at the regrip (within 45 degrees): the
        # transport turns the hand with joint 1, not against it (nearest the
        # place's own reference, joint 7 ran to 3.1-3.3 rad/s in transport).
        place = nearest_equivalent(e[7] + (regrip - e[3]), ref_place + (regrip - ref_pick),
                                   self._symmetry)
        return grasp, regrip, place

    def target_position_yaw(self, context, phase: int):
        """(p_WC m, hand yaw rad) the phase drives the tool frame to (the
        cached value: read-only)."""
        return self._targets.Eval(context)[phase]

    def _CalcTargets(self, context, value):
        targets = []
        for phase in range(len(PHASES)):
            p, yaw = self._phase_target(context, phase)
            p = np.array(p)
            p.flags.writeable = False
            targets.append((p, yaw))
        value.set_value(tuple(targets))

    def _phase_target(self, context, phase: int):
        """(p_WC m, hand yaw rad) the phase drives the tool frame to, from
        the estimates."""
        e = context.get_numeric_parameter(self._estimates).get_value()
        p_pick, p_place = e[0:3], e[4:7]
        grasp, regrip, place = self.yaws(context)
        up = np.array([0, 0, 1.0])
        if phase <= REGRIP_CLOSE:                            # at the object
            rise = {APPROACH: self._h, REGRIP_TURN: self._lift}.get(phase, 0.0)
            return p_pick + rise * up, grasp if phase <= REGRIP_OPEN else regrip
        if phase in (LIFT, TRANSPORT):                       # at the travel height
            # One smooth move from the grasp to above the place (LIFT ends
            # there, TRANSPORT is then reached at once): the cube rises off its
            # rest at once, and the line clears the other support's top (both
            # at most 60 mm high, at least 0.15 m apart: the cube's bottom passes
            # its near edge 15 mm above at worst).
            z_travel = max(p_pick[2], p_place[2]) + self._h
            return np.array([p_place[0], p_place[1], z_travel]), place
        rise = self._clear if phase in (LOWER, RELEASE) else self._h
        return p_place + rise * up, place

    def target(self, context, phase: int) -> RigidTransform:
        """X_WC the phase drives the tool frame to."""
        p, yaw = self.target_position_yaw(context, phase)
        return RigidTransform(R_down(yaw), p)

    def reached(self, context, phase: int, X_WC: RigidTransform) -> bool:
        p, yaw = self.target_position_yaw(context, phase)
        d = p - X_WC.translation()
        dp = math.sqrt(d @ d)             # np.linalg.norm's sum, without its wrapper
        dyaw = abs(wrap(yaw - hand_yaw(X_WC.rotation())))
        return bool(dp < self._tol_p and dyaw < self._tol_yaw)

    def next_phase(self, context, phase: int, ticks: int) -> int:
        """The phase after this tick (a pure function of the inputs and state)."""
        if phase == DONE:
            return DONE
        if phase in self._ticks:
            return phase + 1 if ticks >= self._ticks[phase] else phase
        X_WC = self._X_WC.Eval(context)
        if self.reached(context, phase, X_WC):
            return phase + 1
        if phase in (DESCEND, LOWER) and ticks >= self._blocked:   # blocked by contact
            return phase + 1
        return phase

    def _Update(self, context, discrete_state):
        phase, ticks = (int(v) for v in context.get_discrete_state(self._state).get_value().tolist())
        new = self.next_phase(context, phase, ticks)
        discrete_state.set_value(self._state, np.array([new, 0 if new != phase else ticks + 1], float))

    # -- outputs ----------------------------------------------------------
    def _CalcAction(self, context, output):
        phase = self.phase(context)
        if phase in self._ticks:                     # timed: hold still
            output.SetFromVector(np.zeros(6))
            return
        X_WC = self._X_WC.Eval(context)
        X = self.target(context, phase)
        rpy = RollPitchYaw(X.rotation() @ X_WC.rotation().inverse()).vector()
        output.SetFromVector(np.concatenate([X.translation() - X_WC.translation(), rpy]))

    def _CalcGripper(self, context, output):
        phase = self.phase(context)
        closed = phase == CLOSE or REGRIP_CLOSE <= phase < RELEASE
        output.SetFromVector([0.0 if closed else OPEN_WIDTH, self._force])
