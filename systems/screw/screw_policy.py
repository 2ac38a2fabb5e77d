"""The nominal screw policy: a state machine that turns a nut down its bolt
with the two fingers, in chunks that joint 7 can make, regrasping between.

Phases (output ``phase``):
  INIT       first tick: latch the measured yaw (the yaw is tracked unwrapped).
  APPROACH   fingers open, C (fingertip centre) ``approach_height`` above the
             grasp point, yawed so that the fingers face two opposite flats.
  DESCEND    down to the grasp point (``grasp_depth`` below the nut's top).
  CLOSE      first ``touch_time`` closing to just inside the flats (``across_flats``
             - ``touch_gap``: the pads land on the flats at about 0.1 m/s),
             then squeeze with ``grasp_force``; after ``close_time`` (from the
             phase's start), if the fingers
             hold the nut (width at most ``across_flats`` + ``slip_width``:
             pads on two flats, about 30 mm, or each pad straddling a corner
             between its contact points, about 26 mm, below
             ``straddle_width``) turn, if they closed past it (below
             ``across_flats`` - 7 mm; the bolt is 20 mm) open and approach
             again; if after ``close_timeout`` they still stand on the
             corners, open and regrasp 30 degrees on (or, right after a slip,
             take it as the seat and retreat).
  TURN       turn C clockwise about the vertical through C (tightening a
             right-hand thread) by one chunk, following the nut down by
             pitch x turned / 2 pi. Ends when the chunk is done, when joint 7
             reaches its budget, when the fingers are cammed open by the
             hex's corners, when the turn stalls (the nut stopped: seated,
             or a slip), or when the seat is felt: the external torque about
             the bolt axis above ``seat_torque`` (the thread's friction holds
             it at the running torque while the nut runs; the hard stop
             takes more): then OPEN and RETREAT.
  OPEN       after a turn, first ``release_time`` with the pads still closed
             and the target at the measured pose (the yaw turned meanwhile
             counted), so that the controller lets go of the turn's lead
             before the grasp does (no spring-back into the nut); then open
             the fingers (``open_width``), holding that pose, until they are
             open and ``open_time`` has passed.
  TURN_BACK  turn counter-clockwise, fingers open, to the next grasp yaw, at
             the nut's new height, then CLOSE again (a regrasp).
  RETREAT    open, lift ``approach_height`` straight up (no yaw); ends when C
             is within 5 mm of that height or after ``retreat_timeout``.
  DONE       hold; ``done`` = 1.

Grasp yaw. The hand's closing axis (its y) must lie along a flat normal, so
the hand's yaw (its x axis about W's z, the hand pointing down) is the nut's
yaw + 30 degrees + k x 60 degrees (the hex's symmetry with the hand's own
180 degrees included). With the hand pointing down joint 7 turns the hand about
-z_W: q7 rises as the yaw falls, so q7 at a candidate yaw is predicted as
q7_now - (yaw - yaw_now) along the rotation the policy will command, and the
candidate chosen is the lowest q7 at or above q7_min + ``q7_margin``: tightening
(q7 rising) then has the whole range less at most 60 degrees in front of it.
The prediction is conservative: in closed loop (the screw task's diagram)
the impedance controller let the other joints take about 15 % of a chunk's
yaw, so joint 7 moved less than predicted; the measured ``q7`` also stops a
turn at the budget.
The chunk is min(``turn_chunk``, (q7_max - q7_margin - q7 at the grasp) /
``q7_share``, the turns left to the target). With ``aim_margin`` set, a
regrasp (and the first grasp) takes instead the highest grasp yaw from which
the turn still to go by the estimates (to the seat or the target, plus the
margin; joint 7 making ``q7_share`` of it) fits below q7_max: the turn back is
then only as long as the rest needs. Within ``seat_zone`` of the seat a
learning step turns at most ``seat_step`` (and a step outside ends at the
zone's edge), so that the nut meets its seat slowly.

Wrist count. The policy does not see the nut: its angle is estimated as the
reset estimate less the clockwise yaw the hand turned while closed (the
robot's own wrist turns), its top as the reset estimate less
pitch x turns. A slip is seen as the fingers opening past ``slip_width``
(the corners push them apart before the nut can turn inside the grasp), a
stall as the hand's yaw progressing less than ``stall_angle`` in
``stall_time`` while turning (the controller's torque below what cams the
pads open); either ends the chunk. Within ``seat_window`` turns of the seat
(per the estimates), with no seat given, or the second chunk in a row to
end so, that is the seat: RETREAT; elsewhere it is counted and regrasped.
Each grasp also measures the nut's yaw modulo 60 degrees (pads flat on the
flats: the hand's yaw less 30 degrees; pads straddling corners: the hand's
yaw) and the estimate takes it, so the yaw errors of the reset estimate and
of slips do not carry over to the regrasps.

Why this command path. The action is a displacement of C in the world frame
(R_WA = identity) through the trajectory sub-stepper, whose goal
R = R_action R_WC rotates C about its own origin. At the grasp C is the
fingertip centre, on the bolt axis, so a yaw action is a rotation about the
bolt axis: the impedance controller's task-frame stiffness keeps C on the
axis and the pads level while the nut advances, the follow-down is a plain
dz in the same action, and the same controller, sub-stepper, observer and
residual interface as the other tasks serve (a residual can correct a yaw
like any rotation). A wrist-joint command would turn about joint 7's axis,
which coincides with the bolt axis only if the arm's other six joints hold
still, and would bypass the Cartesian compliance that absorbs the estimate
errors. The sub-stepper slerps each step, so a chunk larger than 180 degrees
goes the commanded way, not the shortest-path way; the task must configure
its rotation clip (150 degrees a step in the shipped scenario) larger than peg-in-hole's pi/50.
The actions are displacements from the measured pose, so each step must
start there (the sub-stepper's ``continue_threshold`` 0, as diagrams/screw.py
configures): continued from the last goal, a step adds the hand's lag to the
goal, and while the nut resists the goal runs away (1.5 rad ahead at the
seat, docs/screw.md); from the measured pose the lead is at most one step.
Joint 7 is read to keep the chunk in its range and to cap each turning
step's yaw short of joint 7's limit (``q7_stop_margin``).

Ports (SI units; W the world frame, z up; C the fingertip centre frame on the
hand, its axes the hand's):
  inputs  ``X_WC``          abstract RigidTransform, measured pose of C in W;
          ``nut_estimate``  4: x, y, z of the nut's top centre in W (m), yaw of
                            its flat normal about z_W (rad), drawn at reset;
          ``finger_width``  1: distance between the finger pads (m);
          ``q7``            1: measured panda_joint7 angle (rad);
          ``F_C_W``         6: the external wrench on C in W (N m, then N;
                            diagrams: the wrench estimator from the arm's
                            external joint torques), its torque about z_W
                            read while turning (the seat detector).
  outputs ``action``        6: dx, dy, dz (m), droll, dpitch, dyaw (rad) of C,
                            in W, for one learning step (unclipped);
          ``gripper_command`` 2: target width (m), max force per finger (N);
          ``phase``         1: the phase's number (constants below);
          ``done``          1: 1 once finished;
          ``counts``        3: turns done (wrist count), regrasps, slips.
"""

import dataclasses
import math
from dataclasses import dataclass

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.math import RigidTransform
from pydrake.systems.framework import BasicVector, LeafSystem

from systems.control.pose_math import hand_yaw, wrap

INIT, APPROACH, DESCEND, CLOSE, TURN, OPEN, TURN_BACK, RETREAT, DONE = range(9)
PHASE_NAMES = ("init", "approach", "descend", "close", "turn", "open", "turn_back",
               "retreat", "done")
SIXTH = math.pi / 3
# The last chunk toward a target number of turns ends within this fraction of
# the yaw tolerance of its end (0.4 degrees at the default 2).
FINAL_YAW_FRACTION = 0.2
Q7_LIMITS = (-2.8973, 2.8973)          # panda_joint7 (rad), panda.urdf
# After OPEN, go to:
_NEXT_TURN_BACK, _NEXT_APPROACH, _NEXT_RETREAT = 0, 1, 2
# Discrete state layout.
(_PHASE, _T0, _YAW, _TARGET_YAW, _TURN_START, _TURNED, _REGRASPS, _SLIPS,
 _HX, _HY, _HZ, _NEXT, _PROGRESS_YAW, _PROGRESS_T, _YAW_CORRECTION, _STREAK,
 _RELEASING, _SEAT_FELT, _Q7_START) = range(19)
_STATE_SIZE = 19
# Joint 7's share of the yaw is measured over a turn once it has turned this
# much (rad): over the first ticks the lag and the squeeze's settling dominate.
SHARE_MIN_TURN = 0.2


def wrap_sixth(angle: float) -> float:
    """Angle in [-30, 30) degrees (rad): the hex's symmetry."""
    return (angle + 0.5 * SIXTH) % SIXTH - 0.5 * SIXTH


def choose_grasp_yaw(nut_yaw: float, yaw_now: float, q7_now: float, q7_low: float,
                     needed: float | None = None, q7_high: float | None = None,
                     share: float = 1.0):
    """The grasp yaw (rad, unwrapped: yaw_now plus the rotation to command)
    that puts the closing axis along a flat normal with the lowest predicted
    joint 7 at or above ``q7_low``; returns (yaw, predicted q7).

    Given the turn still ``needed`` (rad) and joint 7's ``q7_high``: the
    highest such grasp from which that turn still fits below ``q7_high`` (the
    shortest turn back to it), or the lowest where none fits. Each grasp's q7
    is predicted with joint 7 making all of the yaw (conservative: the other
    joints take some), the turn still needed with joint 7 making ``share`` of
    it (the turn ends where the measured q7 or the seat stops it either way)."""
    yaw0 = yaw_now + wrap(nut_yaw + 0.5 * SIXTH - yaw_now)     # an equivalent near yaw_now
    q7_0 = q7_now - (yaw0 - yaw_now)
    k = math.floor((q7_0 - q7_low) / SIXTH)                   # q7_0 - k sixth >= q7_low
    yaw = yaw0 + k * SIXTH
    q7 = q7_now - (yaw - yaw_now)
    if needed is not None and q7_high is not None:
        j = max(0, math.floor((q7_high - share * needed - q7) / SIXTH))
        yaw, q7 = yaw - j * SIXTH, q7 + j * SIXTH
    return yaw, q7


def tilt_correction(X_WC: RigidTransform) -> np.ndarray:
    """Small rotation (rad, about x_W and y_W) that brings C's z to -z_W."""
    z = X_WC.rotation().matrix()[:, 2]
    w = np.cross(z, [0.0, 0.0, -1.0])
    return w[:2]


@dataclass
class ScrewTuning:
    """The screw policy's tuning, one typed config (diagrams.screw.ScrewConfig.policy,
    settable from the scenario YAML): grasp depth below the nut top, approach
    height above it, open width (m), the open squeeze (N), the largest turn a
    grasp (rad), the seat window (turns), joint 7's margin from its limits
    (rad), position (m) and yaw (rad) tolerances, close and open times (s),
    the slip width (m: the fingers closed past the flats by it), stall time (s)
    and angle (rad), close timeout, release time and retreat timeout (s), and
    the straddle width (m); how the regrasps aim, the seat zone and joint 7's
    share of the yaw (below). The times are the cycle-time tuning of issue 24
    (docs/throughput.md); the first version's (docs/screw.md) were open width
    0.05 m, a 240-degree chunk, close 0.3 s, open 0.2 s, stall 1.0 s, release
    0.4 s, every regrasp back to the lowest joint 7, no seat zone, q7 share 1,
    no touch before the squeeze (issue 23 added it: ``touch_time``), no seat
    detector (issue 23: ``seat_torque``)."""
    grasp_depth: float = 0.00725
    approach_height: float = 0.03
    # 4 mm beyond the corners (34.6 mm): the least opening that clears them.
    open_width: float = 0.042
    open_force: float = 20.0
    # Larger than joint 7's range: a chunk ends at joint 7's budget or the seat.
    turn_chunk: float = 5.5
    seat_window: float = 1.0
    q7_margin: float = 0.1
    position_tolerance: float = 0.002
    yaw_tolerance: float = 0.03490658503988659      # 2 degrees
    close_time: float = 0.12
    #: After the release the fingers open within 0.05 s; the hand's status
    #: comes every 0.1 s on the hardware path (franka_hand_driver), so an OPEN
    #: that ended as soon as the width read open ended up to 0.1 s later there
    #: than in the simulation (the rehearsal's trajectory drifted off by it,
    #: docs/hardware.md). 0.2 s: both read open by then, the time decides.
    #: (Issue 24's tuning had 0.05 s.)
    open_time: float = 0.2
    slip_width: float = 0.002
    # Above the 0.2 s in which a learning step's speed ramps down, settles and
    # ramps up again with less than stall_angle of progress.
    stall_time: float = 0.3
    stall_angle: float = 0.03490658503988659        # 2 degrees
    close_timeout: float = 3.0
    release_time: float = 0.1
    retreat_timeout: float = 3.0
    straddle_width: float = 0.028
    #: Margin (rad) over the estimated turn left to the seat or the target when
    #: a regrasp's yaw is chosen: the turn back goes only as far as the rest
    #: needs; None: always back to the lowest joint 7 (the whole range).
    aim_margin: float | None = 0.35                 # 20 degrees
    #: Within ``seat_zone`` (rad) of the seat by the estimates, a learning step
    #: turns at most ``seat_step`` (rad), and a step outside ends at the zone's
    #: edge: short steps ramp their speed up and down (the sub-stepper's ramps),
    #: so the nut meets its seat slowly and the hand leads it by one such step
    #: at most before the stall ends the turn (the seat met at full speed, 2.3
    #: rad/s, let the pads slip and whipped joint 7 to 3.2-3.5 rad/s); 0: no zone.
    seat_zone: float = 0.35
    #: The share of the hand's yaw that joint 7 makes (the other joints take
    #: the rest: measured 0.82 to 0.86 in the screw task's diagram); the grasp
    #: yaw's and the chunk's prediction of joint 7 use it, the measured q7 stops
    #: a turn at its budget either way. 1: joint 7 alone (conservative).
    q7_share: float = 0.82
    seat_step: float = 0.17453292519943295         # 10 degrees
    #: A grasp's first ``touch_time`` (s) of CLOSE commands the width
    #: ``across_flats - touch_gap`` (m) instead of 0, so that the pads settle on
    #: the flats before the squeeze: commanded to 0 from the open 42 mm, the
    #: fingers' PD struck the flats at 3.3 mm a tick (3 m/s; the real hand
    #: closes at 0.1 m/s at most) and where the point contacts caught them
    #: (on the flat, or 2.9 mm inside its collision box, read as "straddling a
    #: corner") turned on 0.1 mm of the arm's pose: the LCM rehearsal and the
    #: simulation then took different regrasps (docs/hardware.md). Touching,
    #: the pads land at 0.1 mm a tick (0.1 m/s) and settle within 15 ms; 0: off.
    touch_time: float = 0.03
    touch_gap: float = 0.0005
    #: The seat detector: in TURN, the external torque about the bolt axis on C
    #: (``F_C_W``'s z, N m: the nut's resistance to the clockwise turn) above
    #: ``seat_torque`` is the seat: the turn ends and the hand retreats. While
    #: the nut runs, the thread's friction caps that torque at the scene's
    #: running torque (0.3 N m; measured at most 0.308 in the turns of seed 0);
    #: seated, the hard stop takes what the pads transmit (0.91 N m at the first
    #: tick, up to 1.5 before they slip). Without it the hand turned on over the
    #: seated nut, the pads slipping, until the stall rule ended the turn (2.3 s
    #: later in seed 0; docs/hardware.md). Must exceed the scene's running
    #: torque (diagrams.screw.ScrewConfig.validate); None: off.
    seat_torque: float | None = 0.6
    #: A turning step's yaw is capped so that joint 7, making the share of it
    #: measured so far in the turn (at least ``q7_share``), would end the step
    #: ``q7_stop_margin`` (rad) inside its limit. The turn ends when the
    #: measured q7 passes its budget (the limit less ``q7_margin``), but the
    #: learning step under way runs on to its end (one sub-stepper plan) at up
    #: to 2.33 rad/s: uncapped, seed 1's first turn (joint 7 making 0.84 of the
    #: yaw, not 0.82) crossed the budget at 2.7985 rad and the rest of its step
    #: drove joint 7 into its limit, 2.8973 rad (the plant held it; on the
    #: hardware path the command gate stopped the run: docs/hardware.md). Capped
    #: so, the step still crosses the budget at speed (its end lies beyond it),
    #: so that where the turn ends does not hang on a crossing at rest. Below
    #: ``q7_margin``.
    q7_stop_margin: float = 0.05


class ScrewPolicy(LeafSystem):
    """See the module docstring for phases and ports. The geometry (across
    flats, pitch), the squeeze, the target, the seat, joint 7's limits (the
    plant's) and the period come from the task; the tuning from ``tuning``
    (ScrewTuning; keyword overrides of its fields also accepted)."""

    def __init__(self, *, across_flats: float = 0.030, pitch: float = 0.0025,
                 grasp_force: float = 40.0, target_turns: float | None = None,
                 seat_top_z: float | None = None, q7_limits=Q7_LIMITS, period: float = 0.001,
                 tuning: "ScrewTuning | None" = None, **tuning_overrides):
        t = dataclasses.replace(tuning or ScrewTuning(), **tuning_overrides)
        grasp_depth, approach_height, open_width = t.grasp_depth, t.approach_height, t.open_width
        open_force, turn_chunk, seat_window = t.open_force, t.turn_chunk, t.seat_window
        q7_margin, position_tolerance, yaw_tolerance = (t.q7_margin, t.position_tolerance,
                                                        t.yaw_tolerance)
        close_time, open_time, slip_width = t.close_time, t.open_time, t.slip_width
        stall_time, stall_angle, close_timeout = t.stall_time, t.stall_angle, t.close_timeout
        release_time, retreat_timeout = t.release_time, t.retreat_timeout
        straddle_width = t.straddle_width
        if t.aim_margin is not None and not t.aim_margin >= 0:
            raise ValueError(f"ScrewPolicy: aim_margin = {t.aim_margin}: must be >= 0 or None")
        self._aim_margin = t.aim_margin
        if not (t.seat_zone >= 0 and t.seat_step > 0):
            raise ValueError(f"ScrewPolicy: seat_zone = {t.seat_zone}, seat_step = {t.seat_step}: "
                             "must be >= 0 and > 0 (rad)")
        self._seat_zone, self._seat_step = t.seat_zone, t.seat_step
        if not 0.5 <= t.q7_share <= 1.0:
            raise ValueError(f"ScrewPolicy: q7_share = {t.q7_share}: must be in [0.5, 1]")
        self._share = t.q7_share
        super().__init__()
        for name, value in dict(across_flats=across_flats, pitch=pitch, grasp_depth=grasp_depth,
                                approach_height=approach_height, grasp_force=grasp_force,
                                open_force=open_force, turn_chunk=turn_chunk,
                                position_tolerance=position_tolerance,
                                yaw_tolerance=yaw_tolerance, slip_width=slip_width,
                                stall_time=stall_time, stall_angle=stall_angle,
                                close_timeout=close_timeout, retreat_timeout=retreat_timeout,
                                period=period).items():
            if not value > 0:
                raise ValueError(f"ScrewPolicy: {name} = {value}: must be positive")
        if release_time < 0:
            raise ValueError(f"ScrewPolicy: release_time = {release_time}: must be >= 0")
        if not across_flats - 0.007 < straddle_width <= across_flats - slip_width + 1e-9:
            raise ValueError(f"ScrewPolicy: straddle_width = {straddle_width}: must lie between "
                             f"the closed-past width and the flats less slip_width")
        if open_width < across_flats / math.cos(math.radians(30)) + 0.004:
            raise ValueError(f"ScrewPolicy: open_width = {open_width}: must clear the nut's "
                             f"corners ({across_flats / math.cos(math.radians(30)):.4f} m) by 4 mm")
        lo, hi = q7_limits[0] + q7_margin, q7_limits[1] - q7_margin
        if not hi - lo > t.q7_share * (turn_chunk + SIXTH):
            raise ValueError("ScrewPolicy: turn_chunk + 60 degrees must fit joint 7's range "
                             "less its margins")
        if target_turns is not None and not target_turns > 0:
            raise ValueError(f"ScrewPolicy: target_turns = {target_turns}: must be positive")
        if not (t.touch_time >= 0 and 0 < t.touch_gap < across_flats):
            raise ValueError(f"ScrewPolicy: touch_time = {t.touch_time}, touch_gap = {t.touch_gap}: "
                             "must be >= 0 (s) and in (0, across_flats) (m)")
        if t.touch_time >= t.close_time:
            raise ValueError(f"ScrewPolicy: touch_time = {t.touch_time}: must be below close_time "
                             f"({t.close_time} s), which it is part of")
        self._touch_time, self._touch_width = t.touch_time, across_flats - t.touch_gap
        if t.seat_torque is not None and not 0 < t.seat_torque < math.inf:
            raise ValueError(f"ScrewPolicy: seat_torque = {t.seat_torque}: must be positive "
                             "and finite (N m) or None")
        self._seat_torque = t.seat_torque
        if not 0 < t.q7_stop_margin < q7_margin:
            raise ValueError(f"ScrewPolicy: q7_stop_margin = {t.q7_stop_margin}: must be in "
                             f"(0, q7_margin = {q7_margin}) (rad)")
        self._q7_stop = q7_limits[1] - t.q7_stop_margin
        self._flats, self._pitch, self._depth = across_flats, pitch, grasp_depth
        self._above, self._open_width = approach_height, open_width
        self._force, self._open_force = grasp_force, open_force
        self._chunk, self._target = turn_chunk, target_turns
        self._seat_z, self._seat_window = seat_top_z, seat_window
        self._q7_lo, self._q7_hi = lo, hi
        self._tol, self._yaw_tol, self._slip = position_tolerance, yaw_tolerance, slip_width
        self._close_time, self._open_time = close_time, open_time
        self._stall_time, self._stall_angle = stall_time, stall_angle
        self._close_timeout = close_timeout
        self._release, self._retreat_timeout = release_time, retreat_timeout
        self._straddle = straddle_width

        self._X_WC = self.DeclareAbstractInputPort("X_WC", AbstractValue.Make(RigidTransform()))
        self._nut = self.DeclareVectorInputPort("nut_estimate", 4)
        self._width = self.DeclareVectorInputPort("finger_width", 1)
        self._q7 = self.DeclareVectorInputPort("q7", 1)
        self._wrench = self.DeclareVectorInputPort("F_C_W", 6)
        initial = np.zeros(_STATE_SIZE)
        self._state = self.DeclareDiscreteState(initial)
        self.DeclarePeriodicDiscreteUpdateEvent(period_sec=period, offset_sec=0.0,
                                                update=self._Update)
        ticket = {self.discrete_state_ticket(self._state)}
        self.DeclareVectorOutputPort(
            "action", 6, self._CalcAction,
            prerequisites_of_calc=ticket | {self._X_WC.ticket(), self._nut.ticket(),
                                            self._q7.ticket()})
        self.DeclareVectorOutputPort("gripper_command", 2, self._CalcGripper,
                                     prerequisites_of_calc=ticket | {self.time_ticket()})
        self.DeclareVectorOutputPort(
            "phase", 1, lambda c, out: out.SetFromVector([self._s(c)[_PHASE]]),
            prerequisites_of_calc=ticket)
        self.DeclareVectorOutputPort(
            "done", 1, lambda c, out: out.SetFromVector([float(self._s(c)[_PHASE] == DONE)]),
            prerequisites_of_calc=ticket)
        self.DeclareVectorOutputPort("counts", 3, self._CalcCounts,
                                     prerequisites_of_calc=ticket | {self._X_WC.ticket()})

    # --- reading the context -------------------------------------------------
    def _s(self, context) -> np.ndarray:
        return context.get_discrete_state(self._state).get_value()

    def phase(self, context) -> int:
        return int(self._s(context)[_PHASE])

    def Reset(self, context):
        """Back to INIT (the episode's reset): counts zeroed, the yaw relatched
        at the next tick."""
        context.SetDiscreteState(self._state, np.zeros(_STATE_SIZE))

    def _yaw_now(self, s, X_WC) -> float:
        """The measured yaw, unwrapped against the last tick's."""
        return s[_YAW] + wrap(hand_yaw(X_WC.rotation()) - s[_YAW])

    def _turning(self, s, yaw) -> float:
        """Clockwise turn (rad) in the current TURN chunk, else 0."""
        return s[_TURN_START] - yaw if int(s[_PHASE]) == TURN else 0.0

    def turns_done(self, s, yaw) -> float:
        return (s[_TURNED] + self._turning(s, yaw)) / (2 * math.pi)

    def _nut_top_z(self, nut, turned) -> float:
        return nut[2] - self._pitch * turned / (2 * math.pi)

    def grasp_point(self, s, nut) -> np.ndarray:
        """C at the grasp (m, W): on the estimated axis, ``grasp_depth`` below
        the nut's top as advanced by the wrist count."""
        return np.array([nut[0], nut[1], self._nut_top_z(nut, s[_TURNED]) - self._depth])

    # --- targets and outputs ---------------------------------------------------
    def target(self, s, nut, yaw):
        """(p_WC target, unwrapped yaw target) of the current phase."""
        phase = int(s[_PHASE])
        hold = s[_HX:_HZ + 1]
        if phase in (APPROACH,):
            return self.grasp_point(s, nut) + [0, 0, self._above], s[_TARGET_YAW]
        if phase == DESCEND:
            return self.grasp_point(s, nut), s[_TARGET_YAW]
        if phase == TURN:
            down = self._pitch * self._turning(s, yaw) / (2 * math.pi)
            z = hold[2] - down
            if self._seat_z is not None:       # not below the grasp at the seat
                z = max(z, min(hold[2], self._seat_z - self._depth))
            # Toward a target number of turns, aim the yaw tolerance past the
            # chunk's end: the controller's pull would otherwise fade against
            # the thread friction a few degrees short (a stall, 1.7 degrees short).
            lead = self._yaw_tol if self._final_chunk(s) else 0.0
            yaw_target = s[_TARGET_YAW] - lead
            step = self._seat_zone_step(s, nut, yaw)
            if step is not None:
                yaw_target = max(yaw_target, yaw - step)
            return np.array([hold[0], hold[1], z]), yaw_target
        if phase == TURN_BACK:
            return np.array([hold[0], hold[1], self.grasp_point(s, nut)[2]]), s[_TARGET_YAW]
        if phase == RETREAT:
            return hold + [0, 0, self._above], s[_TARGET_YAW]
        return hold, s[_TARGET_YAW]                       # CLOSE, OPEN

    def action(self, s, X_WC, nut, q7: float | None = None) -> np.ndarray:
        """The learning step's displacement of C (see the ports); in TURN with
        the measured ``q7`` (rad) given, its yaw capped at joint 7's stop
        (``q7_stop_margin``)."""
        if int(s[_PHASE]) in (INIT, DONE):
            return np.zeros(6)
        yaw = self._yaw_now(s, X_WC)
        p, yaw_target = self.target(s, nut, yaw)
        if q7 is not None and int(s[_PHASE]) == TURN:
            # Clockwise (yaw falling) raises q7, by the share of the yaw.
            yaw_target = max(yaw_target,
                             yaw - max(self._q7_stop - q7, 0.0) / self.share_now(s, yaw, q7))
        return np.concatenate([p - X_WC.translation(), tilt_correction(X_WC), [yaw_target - yaw]])

    def _CalcAction(self, context, output: BasicVector):
        output.SetFromVector(self.action(self._s(context), self._X_WC.Eval(context),
                                         self._nut.Eval(context),
                                         float(self._q7.Eval(context)[0])))

    def gripper_command(self, s, t: float) -> list:
        """(target width m, force N) at time ``t`` (s) in state ``s``."""
        phase = int(s[_PHASE])
        if phase == CLOSE and self._touch_time > 0 and t - s[_T0] < self._touch_time - 1e-9:
            return [self._touch_width, self._force]                    # touch the flats
        if phase in (CLOSE, TURN) or (phase == OPEN and s[_RELEASING]):
            return [0.0, self._force]
        return [self._open_width, self._open_force]

    def _CalcGripper(self, context, output: BasicVector):
        output.SetFromVector(self.gripper_command(self._s(context), context.get_time()))

    def _CalcCounts(self, context, output: BasicVector):
        s = self._s(context)
        yaw = self._yaw_now(s, self._X_WC.Eval(context)) if int(s[_PHASE]) != INIT else s[_YAW]
        output.SetFromVector([self.turns_done(s, yaw), s[_REGRASPS], s[_SLIPS]])

    # --- transitions -------------------------------------------------------------
    def _reached(self, s, X_WC, nut, yaw, tol=None) -> bool:
        p, yaw_target = self.target(s, nut, yaw)
        return (np.linalg.norm(p - X_WC.translation()) < (tol or self._tol)
                and abs(yaw_target - yaw) < self._yaw_tol)

    def _enter(self, s, phase, t, X_WC, yaw):
        s[_PHASE], s[_T0] = phase, t
        s[_HX:_HZ + 1] = X_WC.translation()
        if phase in (CLOSE, OPEN, RETREAT, DONE):
            s[_TARGET_YAW] = yaw

    def nut_yaw(self, s, nut) -> float:
        """The nut's estimated yaw (rad): the reset estimate less the wrist
        count, corrected by what the last grasp measured."""
        return nut[3] - s[_TURNED] + s[_YAW_CORRECTION]

    def _aim(self, s, nut, yaw, q7):
        """Set the target yaw to the next grasp yaw (from the wrist count)."""
        nut_yaw = self.nut_yaw(s, nut)
        left = self.turn_left(s, nut)
        needed = None if left is None or self._aim_margin is None else left + self._aim_margin
        s[_TARGET_YAW] = choose_grasp_yaw(nut_yaw, yaw, q7, self._q7_lo, needed, self._q7_hi,
                                          self._share)[0]

    def turn_left(self, s, nut) -> float | None:
        """The turn (rad) still to go by the estimates: to the target number of
        turns, or to the seat (the nut top's estimated height above it over the
        pitch); None with neither."""
        if self._target is not None:
            return max(2 * math.pi * self._target - s[_TURNED], 0.0)
        if self._seat_z is None:
            return None
        return max(2 * math.pi * (self._nut_top_z(nut, s[_TURNED]) - self._seat_z) / self._pitch,
                   0.0)

    def chunk(self, s, q7) -> float:
        """The next turn (rad): the chunk, joint 7's headroom, the turns left."""
        c = min(self._chunk, (self._q7_hi - q7) / self._share)
        if self._target is not None:
            c = min(c, 2 * math.pi * self._target - s[_TURNED])
        return max(c, 0.0)

    def _seat_zone_step(self, s, nut, yaw) -> float | None:
        """In TURN toward the seat, the largest turn (rad) of the next learning
        step: up to the seat zone's edge by the estimates (a step that would
        cross it ends there), ``seat_step`` inside; None without a zone."""
        if self._seat_zone <= 0 or self._target is not None or self._seat_z is None:
            return None
        return max(self.turn_left(s, nut) - self._turning(s, yaw) - self._seat_zone,
                   self._seat_step)

    def _seated(self, s, nut) -> bool:
        """A slip here means the seat: within ``seat_window`` turns of it by the
        estimates, or no seat given and no turn target."""
        if self._seat_z is None:
            return self._target is None
        left = (self._nut_top_z(nut, s[_TURNED]) - self._seat_z) / self._pitch
        return left < self._seat_window

    def share_now(self, s, yaw, q7) -> float:
        """Joint 7's share of the yaw in this turn so far (its rise over the
        clockwise turn, once ``SHARE_MIN_TURN`` is turned), at least
        ``q7_share`` and at most 1."""
        turned = self._turning(s, yaw)
        if turned < SHARE_MIN_TURN:
            return self._share
        return min(max((q7 - s[_Q7_START]) / turned, self._share), 1.0)

    def seat_felt(self, torque: float) -> bool:
        """Whether the torque about the bolt axis on C (N m, +z_W: resisting
        the clockwise turn) is the seat's: above ``seat_torque``."""
        return self._seat_torque is not None and torque > self._seat_torque

    def next_state(self, s, t, X_WC, nut, width, q7, torque: float = 0.0) -> np.ndarray:
        """The state after one tick at time ``t`` (s) with these inputs
        (``torque``: F_C_W's z, N m; read in TURN only)."""
        s = np.array(s, dtype=float)
        phase = int(s[_PHASE])
        if phase == INIT:
            s[_YAW] = hand_yaw(X_WC.rotation())
            self._enter(s, APPROACH, t, X_WC, s[_YAW])
            self._aim(s, nut, s[_YAW], q7)
            return s
        yaw = self._yaw_now(s, X_WC)
        elapsed = t - s[_T0]
        is_open = width >= self._open_width - 0.003
        if phase == APPROACH and is_open and self._reached(s, X_WC, nut, yaw):
            self._enter(s, DESCEND, t, X_WC, yaw)
        elif phase == DESCEND and self._reached(s, X_WC, nut, yaw):
            self._enter(s, CLOSE, t, X_WC, yaw)
        elif phase == CLOSE and elapsed >= self._close_time:
            if width < self._flats - 0.007:                       # closed past the nut
                s[_NEXT] = _NEXT_APPROACH
                self._enter(s, OPEN, t, X_WC, yaw)
            elif width <= self._flats + self._slip:
                # Pads flat on two flats (closing axis on a flat normal), or
                # each pad straddling a corner (the corner between its contact
                # points, closing axis on a corner: about 26 mm): the hand's
                # yaw measures the nut's (modulo 60 degrees); the estimate takes it.
                offset = 0.0 if width < self._straddle else 0.5 * SIXTH
                s[_YAW_CORRECTION] += wrap_sixth(yaw - offset - self.nut_yaw(s, nut))
                c = self.chunk(s, q7)
                self._enter(s, TURN, t, X_WC, yaw)
                s[_TURN_START], s[_TARGET_YAW], s[_Q7_START] = yaw, yaw - c, q7
                s[_PROGRESS_YAW], s[_PROGRESS_T] = yaw, t
            elif elapsed >= self._close_timeout:                  # on the corners
                # Right after a slip, the nut did not turn with the wrist: the
                # seat. Otherwise the estimate was off: regrasp 30 degrees on.
                s[_YAW_CORRECTION] += 0.5 * SIXTH
                s[_NEXT] = _NEXT_RETREAT if s[_STREAK] >= 1 else _NEXT_TURN_BACK
                self._enter(s, OPEN, t, X_WC, yaw)
        elif phase == TURN:
            s = self._turn_step(s, t, X_WC, nut, width, q7, yaw, torque)
        elif phase == OPEN and s[_RELEASING]:
            # Still closed: hold where the hand is, so that the next learning
            # step's set-point is the measured pose and the controller lets go
            # of the turn's lead before the pads open (no spring-back).
            if s[_STREAK] == 0:                   # gripping: the nut turns with the hand
                s[_TURNED] += s[_TURN_START] - yaw
            s[_TURN_START] = yaw
            s[_HX:_HZ + 1] = X_WC.translation()
            s[_TARGET_YAW] = yaw
            if elapsed >= self._release:
                s[_RELEASING], s[_T0] = 0.0, t
                # The lead let go, the nut may have turned back with the hand:
                # short of a target number of turns, regrasp and turn the rest.
                short = (self._target is not None and s[_STREAK] == 0 and not s[_SEAT_FELT]
                         and 2 * math.pi * self._target - s[_TURNED]
                         > FINAL_YAW_FRACTION * self._yaw_tol)
                if short and int(s[_NEXT]) == _NEXT_RETREAT:
                    s[_NEXT] = _NEXT_TURN_BACK
        elif phase == OPEN and is_open and elapsed >= self._open_time:
            nxt = int(s[_NEXT])
            if nxt == _NEXT_RETREAT:
                self._enter(s, RETREAT, t, X_WC, yaw)
            else:
                self._enter(s, TURN_BACK if nxt == _NEXT_TURN_BACK else APPROACH, t, X_WC, yaw)
                self._aim(s, nut, yaw, q7)
                s[_REGRASPS] += nxt == _NEXT_TURN_BACK
        elif phase == TURN_BACK and self._reached(s, X_WC, nut, yaw):
            self._enter(s, CLOSE, t, X_WC, yaw)
        elif phase == RETREAT and (X_WC.translation()[2] > s[_HZ] + self._above - 0.005
                                   or elapsed >= self._retreat_timeout):
            # Lifted clear (pads 8 mm above the nut's top), or out of time:
            # the nut is where it is either way.
            self._enter(s, DONE, t, X_WC, yaw)
        s[_YAW] = yaw
        return s

    def _final_chunk(self, s) -> bool:
        """In TURN: whether this chunk completes the target number of turns."""
        chunk = s[_TURN_START] - s[_TARGET_YAW]
        return bool(self._target is not None and int(s[_PHASE]) == TURN
                    and s[_TURNED] + chunk >= 2 * math.pi * self._target - 1e-9)

    def _turn_step(self, s, t, X_WC, nut, width, q7, yaw, torque):
        if s[_PROGRESS_YAW] - yaw > self._stall_angle:             # still turning
            s[_PROGRESS_YAW], s[_PROGRESS_T] = yaw, t
        stalled = t - s[_PROGRESS_T] > self._stall_time
        slipped = width > self._flats + self._slip or stalled
        # The chunk that completes a target number of turns must turn it all:
        # stopping within the yaw tolerance left the nut 2 degrees short of
        # every mid-thread target (14 of 14, apps.bench_reproduce).
        final = self._final_chunk(s)
        arrived = (yaw <= s[_TARGET_YAW] + FINAL_YAW_FRACTION * self._yaw_tol if final
                   else abs(s[_TARGET_YAW] - yaw) < self._yaw_tol)
        finished = arrived or q7 >= self._q7_hi
        felt = self.seat_felt(torque)
        if not (slipped or finished or felt):
            return s
        s[_TURNED] += s[_TURN_START] - yaw
        target_done = (self._target is not None
                       and s[_TURNED] >= 2 * math.pi * self._target - self._yaw_tol)
        s[_STREAK] = s[_STREAK] + 1 if slipped and not felt else 0
        s[_SEAT_FELT] = float(felt)
        seated = felt or (slipped and (self._seated(s, nut) or s[_STREAK] >= 2))
        if slipped and not seated:
            s[_SLIPS] += 1
        s[_NEXT] = _NEXT_RETREAT if target_done or seated else _NEXT_TURN_BACK
        self._enter(s, OPEN, t, X_WC, yaw)
        s[_TURN_START] = yaw
        s[_RELEASING] = float(self._release > 0)
        return s

    def _torque_z(self, context) -> float:
        """F_C_W's z (N m), read only while turning."""
        if int(self._s(context)[_PHASE]) != TURN:
            return 0.0
        return float(self._wrench.Eval(context)[2])

    def _Update(self, context, discrete_state):
        s = self.next_state(self._s(context), context.get_time(), self._X_WC.Eval(context),
                            self._nut.Eval(context), float(self._width.Eval(context)[0]),
                            float(self._q7.Eval(context)[0]), self._torque_z(context))
        discrete_state.set_value(self._state, s)
