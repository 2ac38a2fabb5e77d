"""A force-guided search for tight peg-in-hole fits: lift, move, press, read
the contact moment.

It uses only what a real Panda has: the external wrench estimated from the
joint torques (the observer's wrench components), the controlled frame's
pose (P_g, P_t), the demonstration's hole estimate (the frame H in which the
observer expresses them) and the peg's tilt in the hand. Nothing of the true
hole enters: the system's only inputs are the observer's estimated-frame
observations, the nominal policy's proposal and the sub-stepper's step_done.

The physics it reads. The peg's bottom face, pressed on the block top beside
the hole, is carried by the points of its rim that lie outside the hole; the
block's upward force f_z at such a point p has a moment about the peg bottom
C of tau = p_CS x f, so u = (tau_y, -tau_x) / |tau_xy| points from the load
through the axis. A flat peg loads the whole crescent outside the hole, and u
points at the hole. A peg that tilts in the hand (it is held by friction) is
carried at the lowest rim point outside the hole: the lowest rim point itself
when the hole does not lie under it, else a tip of the crescent, up to 90
degrees round from the far side (measured on validation seeds:
docs/hard_residual.md). The search predicts the reading for every candidate
hole centre from the tilt it observes (predicted_reading) and scores the
candidates against the presses read (press_cost); each probe goes to the
centroid of the best. Each probe lifts the peg off the surface while it
moves (dragged over the rim a pressed peg sticks, tilts and slips in the
hand), presses once in place, and reads the moment again. A peg within the
clearance of the axis drops: the press then finds it below the surface and
the search pushes it in; below ``inserted_depth`` the nominal descent drives
alone.

One decision a learning step: the output ``a_l`` is the command for the step
that starts now, a pure function of the state and the inputs; a periodic
update at the sub-stepper's tick advances the state with the same decision
when the sub-stepper reports its plan done (it then starts the next plan with
this output).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.systems.framework import BasicVector, LeafSystem, ValueProducer

from systems.peg_in_hole.nominal_region_policy import REGION_III
from systems.peg_in_hole.peg_hole_observer import observation_size

# Phases (the state's first component).
APPROACH, LANDING, MOVED, PRESSED, INSERT = 0, 1, 2, 3, 4
PHASE_NAMES = ("approach", "landing", "moved", "pressed", "insert")
# State: phase, probe target (x, y in H, m), contact height of the peg bottom
# (m in H; nan before contact), presses read, the height at the last step
# in the hole (m in H), then per press (the last max_presses) the peg bottom's
# position (x, y in H, m), the hole direction read there (x, y) and the tilt in
# the hand then (x, y), then per candidate hole centre its summed press cost.
_HEAD = 6
_PRESS = 6
# Points on the peg's bottom rim at which the model puts the contact (2 degrees apart).
_RIM = np.stack([np.cos(a := np.linspace(-np.pi, np.pi, 181)[:-1]), np.sin(a)], axis=1)
#: Size of the ``search_state`` output (ForceGuidedSearch.search_state).
SEARCH_STATE_SIZE = 11


@dataclass(frozen=True)
class SearchGeometry:
    """What the search takes from the rest of the task's config: the block top
    height in H (the hole depth, m), the mixer's lambda in region III, the
    height below which the mixer lets the nominal drive alone (m in H), the
    sub-stepper's largest translation per step and its continue threshold (m),
    the distance (m) from the peg bottom to where it pivots when it tilts in
    the hand (the fingers' pads; 0 for a welded peg): a tilt t (the horizontal
    components of the peg axis, pointing from the bottom to the hand, less the
    model's) puts the bottom at -pivot_length t from the model's; the radii
    of the peg and the hole (m; the clearance is their difference)."""
    top: float
    lam: float
    inserted_below: float
    max_translation: float
    continue_threshold: float
    peg_radius: float
    hole_radius: float
    pivot_length: float = 0.0


class ForceGuidedSearch(LeafSystem):
    """Inputs: ``observations`` (18: P_t 3, Q_t 4, P_g 3 in the estimated hole
    frame H (m), the force on the peg 3 (N) and the moment about the peg
    bottom C 3 (N m) in H, the tilt of the peg in the hand 2; the layout of
    PegHoleObserver with wrench and tilt), ``a_n`` (6, the nominal's proposal,
    m and rad in H), ``region`` (1), ``step_done`` (1, the sub-stepper's plan
    over: a new learning step starts at this tick).
    Outputs: ``a_l`` (6, in [-1, 1], the residual input of the region mixer,
    computed so that the mixed step reaches the search's goal), ``phase`` (1,
    see PHASE_NAMES), ``probes`` (1, presses read on the block),
    ``search_state`` (SEARCH_STATE_SIZE: what a learned residual on the
    search's probes observes, search_state()).

    With ``probe_shift`` > 0 (m) an input ``probe_shift`` (2, in [-1, 1])
    moves each probe the search chooses by ``probe_shift`` times it (x, y in
    H), a learned residual on the probe's choice: it acts only at the steps
    that choose a probe, and the probe's move and press both go to the moved
    target.

    Where the hole may be: a grid of candidate centres (``grid`` m apart) in
    the disk of ``search_radius`` (m) about the estimate. Each press on the
    block scores every candidate by the angle between the reading and the one
    predicted for it (predicted_reading: the rim carries the load within
    ``contact_spread`` (m) above its lowest point outside the hole), as
    min((angle / ``reading_sigma``)^2, ``reading_cap``) (rad; the cap keeps
    one wrong reading from ruling the truth out), and the candidates within
    the clearance of the press (the peg would have dropped) by reading_cap.
    The next probe goes to the centroid of the candidates within
    ``probe_band`` of the least summed cost. Presses are recorded, and the
    moment taken, at the peg bottom where the tilt puts it
    (SearchGeometry.pivot_length), and probes aim that bottom at their
    target.

    ``geometry``: a SearchGeometry. Parameters (m, N): ``touch_depth`` below
    the block top the landing step aims at; ``lift`` above the contact
    height while a probe moves; ``press_depth`` below the contact height a
    probe aims at; ``unsupported_depth`` below where a press that found no
    support starts the next one aims (the peg may be entering the hole);
    ``contact_force`` (N) of upward force that counts as resting on the
    block; ``drop_depth`` below the contact height at which the peg is in
    the hole; ``insert_step`` per step down in the hole;
    ``max_presses`` read at most; ``time_step`` (s) of the sub-stepper's tick."""

    def __init__(self, geometry: SearchGeometry, *, touch_depth: float = 0.0015,
                 lift: float = 0.001, press_depth: float = 0.001,
                 contact_force: float = 3.0, search_radius: float = 0.0085,
                 grid: float = 0.0003, contact_spread: float = 1e-5,
                 reading_sigma: float = 0.35, reading_cap: float = 2.25,
                 probe_band: float = 2.5, unsupported_depth: float = 0.003,
                 drop_depth: float = 0.0015, insert_step: float = 0.01,
                 max_presses: int = 30, time_step: float = 0.001,
                 probe_shift: float = 0.0):
        super().__init__()
        for name, value in dict(touch_depth=touch_depth, lift=lift, press_depth=press_depth,
                                contact_force=contact_force, search_radius=search_radius,
                                grid=grid, contact_spread=contact_spread,
                                reading_sigma=reading_sigma, reading_cap=reading_cap,
                                probe_band=probe_band, unsupported_depth=unsupported_depth,
                                drop_depth=drop_depth, insert_step=insert_step,
                                time_step=time_step).items():
            if not (np.isfinite(value) and value > 0):
                raise ValueError(f"{name} = {value}: must be positive")
        if not (np.isfinite(probe_shift) and probe_shift >= 0):
            raise ValueError(f"probe_shift = {probe_shift}: must be >= 0 (m)")
        if int(max_presses) != max_presses or max_presses < 1:
            raise ValueError("max_presses must be a positive integer")
        if not 0 <= geometry.lam < 1:
            raise ValueError("the mixer's lambda in region III must be in [0, 1) for the "
                             "search to act")
        if not 0 < geometry.peg_radius < geometry.hole_radius:
            raise ValueError("the geometry needs 0 < peg_radius < hole_radius (m)")
        self._g = geometry
        self._touch, self._lift, self._press = touch_depth, lift, press_depth
        self._contact, self._drop, self._insert = contact_force, drop_depth, insert_step
        self._spread, self._sigma, self._cap = contact_spread, reading_sigma, reading_cap
        self._band, self._unsupported = probe_band, unsupported_depth
        self._clearance = geometry.hole_radius - geometry.peg_radius
        self._max = int(max_presses)
        self._radius, self._shift_scale = search_radius, float(probe_shift)
        n = int(np.floor(search_radius / grid))
        xy = np.stack(np.meshgrid(np.arange(-n, n + 1), np.arange(-n, n + 1)), -1).reshape(-1, 2)
        xy = xy * grid
        self._candidates = xy[np.hypot(xy[:, 0], xy[:, 1]) <= search_radius]
        self._obs = self.DeclareVectorInputPort("observations", observation_size(True, True))
        self._a_n = self.DeclareVectorInputPort("a_n", 6)
        self._region = self.DeclareVectorInputPort("region", 1)
        self._done = self.DeclareVectorInputPort("step_done", 1)
        self._shift = (self.DeclareVectorInputPort("probe_shift", 2) if probe_shift > 0
                       else None)
        self._state = self.DeclareDiscreteState(self.initial_state())
        self.DeclarePeriodicDiscreteUpdateEvent(period_sec=time_step, offset_sec=0.0,
                                                update=self._Update)
        inputs = {self.discrete_state_ticket(self._state), self._obs.ticket(),
                  self._a_n.ticket(), self._region.ticket()}
        # This step's decision without a probe shift, (a_l, next state): read
        # by a_l (without the probe_shift input), search_state and the update,
        # computed once for them all.
        self._proposal = self.DeclareCacheEntry(
            description="the decision without a probe shift: (a_l, next state)",
            value_producer=ValueProducer(allocate=lambda: AbstractValue.Make(()),
                                         calc=self._CalcProposal),
            prerequisites_of_calc=inputs)
        self.DeclareVectorOutputPort("a_l", 6, self._CalcAction, prerequisites_of_calc=inputs | (
            {self._shift.ticket()} if self._shift is not None else set()))
        self.DeclareVectorOutputPort(
            "phase", 1, lambda c, out: out.SetFromVector([self._x(c)[0]]),
            prerequisites_of_calc={self.discrete_state_ticket(self._state)})
        self.DeclareVectorOutputPort(
            "probes", 1, lambda c, out: out.SetFromVector([self._x(c)[4]]),
            prerequisites_of_calc={self.discrete_state_ticket(self._state)})
        self.DeclareVectorOutputPort(
            "search_state", SEARCH_STATE_SIZE, self._CalcSearchState,
            prerequisites_of_calc=inputs)

    def initial_state(self) -> np.ndarray:
        x = np.zeros(_HEAD + _PRESS * self._max + len(self._candidates))
        x[0], x[3] = APPROACH, np.nan
        return x

    # -- the decision ---------------------------------------------------------

    @staticmethod
    def hole_direction(torque_H, force_H):
        """Unit direction (x, y in H) from the peg to the hole read from the
        moment about C of an upward rim force, or None without one."""
        tau = np.array([torque_H[1], -torque_H[0]])
        n = float(np.linalg.norm(tau))
        if force_H[2] <= 0 or n < 1e-9:
            return None
        return tau / n

    def presses(self, x) -> np.ndarray:
        """The presses read so far: rows (b_x, b_y, u_x, u_y, t_x, t_y) in H:
        the peg bottom (m), the hole direction read there (unit) and the tilt
        of the peg in the hand then."""
        k = int(x[4])
        return np.asarray(x[_HEAD:_HEAD + _PRESS * k], float).reshape(k, _PRESS)

    def predicted_reading(self, offsets, tilt) -> np.ndarray:
        """The direction (unit, x y in H) that hole_direction would read for
        each hole centre at ``offsets`` (N x 2, m, from the peg bottom) with
        the peg tilted by ``tilt`` in the hand: the block carries the rim
        points that lie outside the hole, each as much as it sinks below
        ``contact_spread`` (m) above the lowest of them (the bottom face, tilted
        by t, has its rim at height -R t.(cos, sin) about its centre); the
        reading points from that load's centroid through the peg axis. A flat
        peg loads the whole crescent outside the hole (the reading points at
        the hole); a tilted one a patch at the lowest outside point, a tip of
        the crescent when the lowest rim point is over the hole. Rows with no
        rim point outside the hole are nan (the peg would drop)."""
        g = self._g
        E = np.asarray(offsets, float).reshape(-1, 2)
        outside = np.linalg.norm(g.peg_radius * _RIM[None] - E[:, None], axis=2) > g.hole_radius
        height = -g.peg_radius * (_RIM @ np.asarray(tilt, float))
        lowest = np.where(outside, height[None], np.inf).min(axis=1, keepdims=True)
        load = np.where(outside, np.maximum(0.0, self._spread - (height[None] - lowest)), 0.0)
        centroid = load @ _RIM
        n = np.linalg.norm(centroid, axis=1, keepdims=True)
        with np.errstate(invalid="ignore", divide="ignore"):
            return np.where(n > 1e-15, -centroid / n, np.nan)

    def press_cost(self, press) -> np.ndarray:
        """Per candidate hole centre, its disagreement with one press (b_x,
        b_y, u_x, u_y, t_x, t_y): min((angle between the reading and the
        predicted one / reading_sigma)^2, reading_cap), and reading_cap more
        where the peg would have dropped (the candidate within the clearance
        of the peg bottom)."""
        b, u, t = press[:2], press[2:4], press[4:6]
        d = self._candidates - b
        angle = np.arccos(np.clip(self.predicted_reading(d, t) @ u, -1.0, 1.0))
        cost = np.where(np.isnan(angle), self._cap,
                        np.minimum((angle / self._sigma) ** 2, self._cap))
        return cost + self._cap * (np.hypot(d[:, 0], d[:, 1]) < self._clearance)

    @property
    def candidates(self) -> np.ndarray:
        """The candidate hole centres (n x 2; x, y in H, m), a read-only view."""
        view = self._candidates.view()
        view.flags.writeable = False
        return view

    def proposal(self, context):
        """This step's decision without a probe shift, (a_l, next state): the
        cache entry that a_l, search_state and the update read."""
        return self._proposal.Eval(context)

    def candidate_cost(self, x) -> np.ndarray:
        """Per candidate hole centre, the summed press_cost of every press
        read: the state keeps the sum, so that a decision does not score the
        presses again (``presses`` holds only the last max_presses)."""
        return np.asarray(x[_HEAD + _PRESS * self._max:], float)

    def next_probe(self, x) -> np.ndarray:
        """Centroid (x, y in H, m) of the candidate hole centres whose cost is
        within ``probe_band`` of the least."""
        cost = self.candidate_cost(x)
        return self._candidates[cost <= cost.min() + self._band].mean(axis=0)

    def decide(self, x, obs, a_n, region, probe_shift=(0.0, 0.0)):
        """(a_l, next state) for the step that starts now, from the state x
        and the inputs (``probe_shift``: that input, in [-1, 1]; it moves a
        probe chosen at this step): the whole policy, a pure function."""
        x = np.array(x, float)
        P_t, P_g = obs[:3], obs[7:10]
        f, tau, tilt = obs[10:13], obs[13:16], obs[16:18]
        shift = -self._g.pivot_length * np.asarray(tilt, float)   # bottom - model, x y
        phase = int(x[0])
        z = P_g[2]
        g = self._g
        if z < g.inserted_below or (phase == APPROACH and region != REGION_III):
            return np.zeros(6), x                       # the nominal drives alone
        touching = f[2] > self._contact
        if phase == APPROACH:
            x[0] = LANDING
            goal = np.array([0.0, 0.0, g.top - self._touch])
        elif phase == LANDING:
            if touching:
                x[3] = z
                return self._after_press(x, P_t, P_g, f, tau, tilt, a_n, probe_shift)
            if z < g.top - self._drop:                  # went straight in
                return self._insert_step(x, P_t, P_g, a_n)
            goal = np.array([x[1] - shift[0], x[2] - shift[1],
                             min(g.top - self._touch, self.start(P_t, P_g)[2] - self._touch)])
        elif phase == MOVED:
            x[0] = PRESSED
            goal = np.array([x[1] - shift[0], x[2] - shift[1], x[3] - self._press])
        elif phase == PRESSED:
            if z < x[3] - self._drop:
                return self._insert_step(x, P_t, P_g, a_n)
            if touching:
                return self._after_press(x, P_t, P_g, f, tau, tilt, a_n, probe_shift)
            # No support and not down yet: press further in place.
            goal = np.array([x[1] - shift[0], x[2] - shift[1],
                             self.start(P_t, P_g)[2] - self._unsupported])
        elif z > x[5] - self._drop and touching:       # in the hole but stuck: probe again
            x[0] = MOVED
            goal = np.array([x[1] - shift[0], x[2] - shift[1], x[3] + self._lift])
        else:
            return self._insert_step(x, P_t, P_g, a_n)
        return self.residual(goal, P_t, P_g, a_n), x

    def _after_press(self, x, P_t, P_g, f, tau, tilt, a_n, probe_shift=(0.0, 0.0)):
        """At rest on the block after a press: record it, lift and move to the
        next probe (the peg bottom, where the tilt puts it, at the probe),
        moved by the probe_shift parameter (m) times ``probe_shift`` (the
        input, clipped to [-1, 1])."""
        shift = -self._g.pivot_length * np.asarray(tilt, float)
        # The moment about the bottom B = C + shift: tau_B = tau_C + (C - B) x f.
        tau_B = np.asarray(tau, float) + np.cross(np.r_[-shift, 0.0], f)
        u = self.hole_direction(tau_B, f)
        k = int(x[4])
        if u is not None:
            press = np.r_[P_g[:2] + shift, u, tilt]
            x[_HEAD + _PRESS * self._max:] += self.press_cost(press)
            if k == self._max:                          # forget the oldest
                end = _HEAD + _PRESS * self._max
                x[_HEAD:end - _PRESS] = x[_HEAD + _PRESS:end]
                k -= 1
            x[_HEAD + _PRESS * k:_HEAD + _PRESS * (k + 1)] = press
            x[4] = k + 1
        x[1:3] = self.next_probe(x) + self._shift_scale * np.clip(
            np.asarray(probe_shift, float), -1.0, 1.0)
        x[0] = MOVED
        goal = np.array([x[1] - shift[0], x[2] - shift[1], x[3] + self._lift])
        return self.residual(goal, P_t, P_g, a_n), x

    def _insert_step(self, x, P_t, P_g, a_n):
        x[0], x[5] = INSERT, P_g[2]
        S = self.start(P_t, P_g)
        goal = np.array([S[0], S[1], S[2] - self._insert])
        return self.residual(goal, P_t, P_g, a_n), x

    def start(self, P_t, P_g):
        """Where the sub-stepper starts the next plan (m in H): the last goal
        while the peg tracks it within the continue threshold, else the
        measured pose."""
        P_g = np.asarray(P_g, float)
        return P_g + P_t if np.linalg.norm(P_t) < self._g.continue_threshold else P_g

    def residual(self, goal, P_t, P_g, a_n) -> np.ndarray:
        """a_l in [-1, 1] such that the mixed step lambda a_n + (1 - lambda)
        a_l s (region III, above the inserted depth) moves the plan's start to
        ``goal`` (m in H), as far as the sub-stepper's limit and the range of
        a_l allow."""
        g = self._g
        d = np.asarray(goal, float) - self.start(P_t, P_g)
        n = float(np.linalg.norm(d))
        if n > g.max_translation:
            d *= g.max_translation / n
        base = g.lam * np.asarray(a_n[:3], float)
        a = np.zeros(6)
        a[:3] = np.clip((d - base) / ((1.0 - g.lam) * g.max_translation), -1.0, 1.0)
        return a

    # -- Drake ----------------------------------------------------------------

    def _x(self, context):
        return context.get_discrete_state(self._state).get_value()

    def search_state(self, x, decided, P_g, tilt) -> np.ndarray:
        """What a residual on the probes observes (SEARCH_STATE_SIZE, about
        order one), from the state ``x`` before this step's decision and the
        state ``decided`` after it (with no probe shift): the phase after it,
        one-hot (5, PHASE_NAMES); whether this step chooses a probe (1); the
        probe target less the peg bottom (x, y in H, over search_radius,
        clipped to +-3);
        the presses read (over 10); the root mean square distance of the
        probe's candidates (the band about the least cost) from the probe, and
        their share of all candidates."""
        phase = np.zeros(len(PHASE_NAMES))
        phase[int(decided[0])] = 1.0
        chooses = float(decided[0] == MOVED and x[0] in (LANDING, PRESSED))
        bottom = np.asarray(P_g[:2], float) - self._g.pivot_length * np.asarray(tilt, float)
        cost = self.candidate_cost(decided)
        band = self._candidates[cost <= cost.min() + self._band]
        spread = float(np.sqrt(np.mean(np.sum((band - decided[1:3]) ** 2, axis=1))))
        offset = np.clip((decided[1:3] - bottom) / self._radius, -3.0, 3.0)
        return np.r_[phase, chooses, offset, decided[4] / 10,
                     spread / self._radius, len(band) / len(self._candidates)]

    def _CalcProposal(self, context, value):
        value.set_value(self.decide(self._x(context), self._obs.Eval(context),
                                    self._a_n.Eval(context),
                                    int(round(self._region.Eval(context)[0]))))

    def _decision(self, context, shifted=True):
        """(a_l, next state) now, with the probe_shift input unless not
        ``shifted`` (read-only arrays of the cache without it)."""
        if not shifted or self._shift is None:
            return self.proposal(context)
        return self.decide(self._x(context), self._obs.Eval(context), self._a_n.Eval(context),
                           int(round(self._region.Eval(context)[0])), self._shift.Eval(context))

    def _CalcAction(self, context, output: BasicVector):
        output.SetFromVector(self._decision(context)[0])

    def _CalcSearchState(self, context, output: BasicVector):
        obs = self._obs.Eval(context)
        output.SetFromVector(self.search_state(self._x(context),
                                               self._decision(context, shifted=False)[1],
                                               obs[7:10], obs[16:18]))

    def _Update(self, context, discrete_state):
        if self._done.Eval(context)[0] < 0.5:
            return
        discrete_state.set_value(self._state, self._decision(context)[1])
