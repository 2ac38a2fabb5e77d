"""Seeded episodes of the peg-in-hole task over the task diagram."""

from __future__ import annotations

import time

import numpy as np
from pydrake.math import RigidTransform
from pydrake.systems.analysis import Simulator

from diagrams.compliant import ResetCompliant
from diagrams.kinematics import SolvePoseIK
from diagrams.peg_in_hole import MakePegInHole, TaskConfig
from diagrams.station import X_WH


class PegInHoleEpisode:
    """Owns one task diagram and its simulator; ``reset(seed)`` then ``step``."""

    def __init__(self, config: TaskConfig, meshcat=None, residual_actor=None):
        self.config = config.validate()
        self.diagram = MakePegInHole(config, meshcat, residual_actor)
        self.internal_policy = residual_actor is not None
        self.simulator = Simulator(self.diagram)
        self.context = self.simulator.get_mutable_context()
        self._default = self.diagram.CreateDefaultContext()
        self._observer = self.diagram.GetSubsystemByName("observer")
        self._substepper = self.diagram.GetSubsystemByName("substepper")
        self._controller = self.diagram.GetSubsystemByName("controller")
        self._plant = self.diagram.GetSubsystemByName("station").GetSubsystemByName("plant")
        self._dt = config.compliant.station.time_step
        self._X_WH = X_WH(config.compliant.station.peg_hole)
        self.steps = 0

    # -- helpers ------------------------------------------------------------
    def _port(self, name):
        return self.diagram.GetOutputPort(name).Eval(self.context)

    def observation(self) -> np.ndarray:
        return np.array(self._port("observations"))

    def peg_down_in_hole(self, height: float) -> bool:
        """The observer's test: peg bottom within ``height`` (m) of the hole bottom, in the hole."""
        return self._observer.down_in_hole(self._observer.GetMyContextFromRoot(self.context), height)

    def initial_peg_position(self, rng) -> np.ndarray:
        """p_WP (m): uniform in the config's box, given in the true hole frame."""
        c = self.config
        return self._X_WH @ rng.uniform(c.initial_min, c.initial_max)

    def hole_estimate_error(self, rng):
        c = self.config
        r = c.hole_xy_error * np.sqrt(rng.uniform())
        th = rng.uniform(0, 2 * np.pi)
        yaw = rng.uniform(-c.hole_yaw_error, c.hole_yaw_error) if c.hole_yaw_error > 0 else 0.0
        return r * np.cos(th), r * np.sin(th), yaw

    # -- episode ------------------------------------------------------------
    def reset(self, seed: int) -> np.ndarray:
        rng = np.random.default_rng(seed)
        p_WP0 = self.initial_peg_position(rng)
        dx, dy, dyaw = self.hole_estimate_error(rng)
        self.context.SetTimeStateAndParametersFrom(self._default)
        cplant = self._controller.controller_plant()
        q0 = self.config.compliant.station.q0
        # The peg upright with the hand's yaw of the home posture.
        ctx = cplant.CreateDefaultContext()
        R_home = cplant.GetFrameByName("P").CalcPoseInWorld(ctx).rotation()
        q = SolvePoseIK(cplant, "P", RigidTransform(R_home, p_WP0), q0)
        ResetCompliant(self.diagram, self.context, q, self.config.compliant.station.peg_hole)
        self._observer.SetHoleEstimateError(
            self._observer.GetMyMutableContextFromRoot(self.context), dx, dy, 0.0, dyaw)
        self.simulator.Initialize()
        self.steps = 0
        self.hole_error = (dx, dy, dyaw)
        return self.observation()

    def step(self, a_l):
        """Run one learning step with residual ``a_l`` (6, in [-1, 1]); with an
        internal residual policy, ``a_l`` must be None."""
        if self.internal_policy:
            if a_l is not None:
                raise ValueError("this episode's diagram computes a_l itself")
        else:
            a_l = np.clip(np.asarray(a_l, float), -1, 1)
            self.diagram.GetInputPort("a_l").FixValue(self.context, a_l)
        # What the nominal policy, the residual and the mixer propose now; the
        # plan takes them at the next tick.
        proposed = dict(a_n=np.array(self._port("a_n")), lam=float(self._port("lambda")[0]),
                        a_l=np.array(self._port("a_l")) if self.internal_policy else a_l)
        sub_ctx = self._substepper.GetMyContextFromRoot(self.context)
        count = self._substepper.plan(sub_ctx).count
        for _ in range(3):                                # the plan starts
            self.simulator.AdvanceTo(self.context.get_time() + self._dt)
            plan = self._substepper.plan(sub_ctx)
            if plan.count == count + 1:
                break
        else:
            raise RuntimeError("the sub-stepper did not start a plan")
        if not self.internal_policy:
            self.diagram.GetInputPort("a_l").FixValue(self.context, np.zeros(6))
        t = self.context.get_time()
        self.simulator.AdvanceTo(t + (plan.total_ticks - plan.tick - 0.5) * self._dt)
        while not self._substepper.plan(sub_ctx).done:
            self.simulator.AdvanceTo(self.context.get_time() + self._dt)
        self.steps += 1
        success = bool(self._port("success")[0])
        info = dict(success=success, slipped=bool(self._port("slipped")[0]),
                    a_n=proposed["a_n"], a_l=proposed["a_l"], lam_step=proposed["lam"],
                    region=int(self._port("region")[0]), lam=float(self._port("lambda")[0]),
                    p_HP_true=self._observer.p_HP_true(self._observer.GetMyContextFromRoot(self.context)))
        truncated = (not success) and self.steps >= self.config.horizon
        return self.observation(), float(self._port("reward")[0]), success, truncated, info

    def max_contact_force(self) -> float:
        cr = self._port("contact_results")
        f = 0.0
        for i in range(cr.num_hydroelastic_contacts()):
            f = max(f, np.linalg.norm(cr.hydroelastic_contact_info(i).F_Ac_W().translational()))
        for i in range(cr.num_point_pair_contacts()):
            f = max(f, np.linalg.norm(cr.point_pair_contact_info(i).contact_force()))
        return f


def run_episode(episode: PegInHoleEpisode, policy, seed: int, on_step=None) -> dict:
    """Run one seeded episode with ``policy`` (reset(), __call__(obs) -> a_l)."""
    t0 = time.perf_counter()
    obs = episode.reset(seed)
    policy.reset(seed)
    ret, max_force, slips, reason = 0.0, 0.0, 0, "horizon"
    info = {}
    while True:
        a_l = None if episode.internal_policy else policy(obs)
        obs, r, terminated, truncated, info = episode.step(a_l)
        ret += r
        max_force = max(max_force, episode.max_contact_force())
        slips += int(info["slipped"])
        if on_step is not None:
            on_step(episode, obs, a_l, info)
        if terminated:
            reason = "success"
            break
        if truncated:
            break
    return dict(seed=int(seed), success=bool(info.get("success", False)), steps=episode.steps,
                final_distance_m=float(np.linalg.norm(info["p_HP_true"])), reason=reason,
                episode_return=ret, sim_s=episode.context.get_time(),
                wall_s=time.perf_counter() - t0, max_contact_force_n=max_force,
                slip_steps=slips, hole_error=[float(x) for x in episode.hole_error])
