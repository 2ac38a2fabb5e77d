"""Seeded episodes of any registered task: one runner for every task.

A learning step is one sub-stepper plan: the policies (and a residual, if the
task's diagram takes one on its ``a_l`` input) act once per step. A step ends
when the plan it started ends: completed, or, where the sub-stepper ends holds
on a move (``end_holds_on_move``, pick-and-place), a hold cut short on the
tick a move is asked for; that move's plan, already started on that tick, is
the next step. What a step
reports besides success is what the task declares (``TaskSpec.info``); the
runner never looks for a port by name."""

import time

import numpy as np
from pydrake.systems.analysis import ApplySimulatorConfig, Simulator

from diagrams.task_diagram import GetEstimate
from diagrams.tasks import TASKS, check_reset_options


class TaskEpisode:
    """Owns one task diagram and its simulator; ``reset(seed)`` then ``step``.

    ``task`` is a key of ``diagrams.tasks.TASKS``; ``config`` that task's
    config (its default when None); ``builder_options`` go to its builder
    (e.g. ``residual_actor`` for peg-in-hole)."""

    def __init__(self, task: str, config=None, meshcat=None, **builder_options):
        self.spec = TASKS[task]
        self.config = (config if config is not None else self.spec.config_type()).validate()
        self.task = self.spec.make(self.config, meshcat, **builder_options)
        self.diagram = self.task.diagram
        self.takes_residual = self.task.takes_residual
        self.simulator = Simulator(self.diagram)
        ApplySimulatorConfig(self.config.scenario.simulator_config, self.simulator)
        if getattr(self.task.stack.station, "gate", None) is not None:   # the hardware station
            from diagrams.hardware_station import GuardSimulator       # SafetyStop on a fault
            GuardSimulator(self.simulator, self.task.stack.station.gate)
        self.context = self.simulator.get_mutable_context()
        self._default = self.diagram.CreateDefaultContext()
        self._substepper = self.task.stack.substepper
        self._cut_holds = self._substepper.end_holds_on_move
        if self._cut_holds and self.takes_residual:
            raise ValueError(f"the {task} diagram takes a residual a_l, which acts at a plan's "
                             "start, and its sub-stepper ends holds on a move (a plan started "
                             "between steps): turn end_holds_on_move off")
        self._dt = self.config.scenario.plant_config.time_step
        self._outputs = {self.diagram.get_output_port(i).get_name()
                         for i in range(self.diagram.num_output_ports())}
        declared = {p.port for p in self.spec.info} | (
            {self.spec.observation_port} if self.spec.observation_port else set())
        missing = sorted(declared - self._outputs)
        if missing:
            raise ValueError(f"the {task} diagram does not export its declared info ports {missing}")
        self.steps = 0
        self.drawn = {}

    def default_policy(self):
        """The task's default policy (TaskSpec.default_policy) where the diagram
        takes a residual, else None; ValueError if the task declares none."""
        if not self.takes_residual:
            return None
        if self.spec.default_policy is None:
            raise ValueError(f"the {self.spec.name} diagram takes a residual a_l and the task "
                             "declares no default policy: give one")
        return self.spec.default_policy()

    def port(self, name):
        """The value of one of the task diagram's output ports now."""
        return self.diagram.GetOutputPort(name).Eval(self.context)

    def has_output(self, name) -> bool:
        return name in self._outputs

    def observation(self) -> np.ndarray:
        port = self.spec.observation_port
        return np.array(self.port(port)) if port else np.zeros(0)

    def reset(self, seed: int, **reset_options) -> np.ndarray:
        """Reset to the task's seeded initial state; ``reset_options`` go to
        the task's reset (``estimate``, e.g. taken from a demonstration, and
        those the task declares; diagrams.tasks.check_reset_options). What
        the reset drew is ``drawn``, with ``estimate``: the vector of the
        Estimate the policy was told, which given back as ``estimate``
        reproduces the episode."""
        check_reset_options(self.spec.name, reset_options)
        rng = np.random.default_rng(seed)
        self.context.SetTimeStateAndParametersFrom(self._default)
        drawn = self.spec.reset(self.task, self.config, self.context, rng, **reset_options)
        told = GetEstimate(self.task, self.context, self.spec.estimate_type)
        self.drawn = {**drawn, "estimate": [float(v) for v in told.vector()]}
        self.simulator.Initialize()
        self.steps = 0
        return self.observation()

    def _info(self, proposed: bool) -> dict:
        """The declared info ports read now: those the policies propose for the
        step about to start (``proposed``), or those of the step just run."""
        return {p.name: p.read(self.port(p.port)) for p in self.spec.info
                if p.proposed == proposed}

    def _proposed(self, a_l):
        """What the task's policies propose for the step about to start."""
        out = self._info(proposed=True)
        if self.takes_residual or a_l is not None or self.task.computes_residual:
            out["a_l"] = np.array(self.port("a_l")) if a_l is None else a_l
        return out

    def step(self, a_l=None):
        """Run one learning step (one sub-stepper plan, until it completes or,
        a hold, is cut short by a move: the module's docstring) with residual
        ``a_l`` (6, in [-1, 1]) where the diagram takes one; returns
        (observation, reward, terminated, truncated, info) as gymnasium does."""
        if self.takes_residual:
            if a_l is None:
                raise ValueError("this task's diagram needs a residual a_l")
            a_l = np.clip(np.asarray(a_l, float), -1, 1)
            self.diagram.GetInputPort("a_l").FixValue(self.context, a_l)
        elif a_l is not None:
            raise ValueError("this episode's diagram computes its actions itself")
        proposed = self._proposed(a_l)
        sub_ctx = self._substepper.GetMyContextFromRoot(self.context)
        plan = self._substepper.plan(sub_ctx)
        if plan.done or not self._cut_holds:
            count = plan.count
            for _ in range(3):                            # the plan starts
                self.simulator.AdvanceTo(self.context.get_time() + self._dt)
                plan = self._substepper.plan(sub_ctx)
                if plan.count == count + 1:
                    break
            else:
                raise RuntimeError("the sub-stepper did not start a plan")
        # else: the move that cut the last step's hold short, started on its
        # last tick, is this step
        if self.takes_residual:
            self.diagram.GetInputPort("a_l").FixValue(self.context, np.zeros(6))
        mine = plan.count
        if not (self._cut_holds and plan.hold):       # a hold may end any tick: no leap
            t = self.context.get_time()
            self.simulator.AdvanceTo(t + (plan.total_ticks - plan.tick - 0.5) * self._dt)
        while True:
            plan = self._substepper.plan(sub_ctx)
            if plan.done or (self._cut_holds and plan.count != mine):   # or cut short
                break
            self.simulator.AdvanceTo(self.context.get_time() + self._dt)
        self.steps += 1
        success = bool(self.port("success")[0])
        done = bool(self.port("done")[0])
        info = dict(success=success, **proposed, **self._info(proposed=False))
        truncated = (not done) and self.steps >= self.config.horizon
        return self.observation(), float(self.port("reward")[0]), done, truncated, info

    def max_contact_force(self) -> float:
        """The largest contact force now (N), hydroelastic or point."""
        cr = self.port("contact_results")
        f = 0.0
        for i in range(cr.num_hydroelastic_contacts()):
            f = max(f, np.linalg.norm(cr.hydroelastic_contact_info(i).F_Ac_W().translational()))
        for i in range(cr.num_point_pair_contacts()):
            f = max(f, np.linalg.norm(cr.point_pair_contact_info(i).contact_force()))
        return f


def run_episode(episode: TaskEpisode, policy=None, seed: int = 0, on_step=None,
                **reset_options) -> dict:
    """Run one seeded episode; ``policy`` (reset(seed), __call__(obs) -> a_l)
    drives a diagram that takes a residual (None: the task's default policy).
    Returns its record: the fields every task has, then the task's
    ``TaskSpec.record`` and what its reset drew."""
    if policy is None:
        policy = episode.default_policy()
    t0 = time.perf_counter()
    obs = episode.reset(seed, **reset_options)
    if policy is not None:
        policy.reset(seed)
    ret, max_force, slips, drops, reason = 0.0, 0.0, 0, 0, "horizon"
    info = {}
    while True:
        a_l = policy(obs) if episode.takes_residual else None
        obs, r, terminated, truncated, info = episode.step(a_l)
        ret += r
        max_force = max(max_force, episode.max_contact_force())
        slips += int(info.get("slipped", False))
        drops += int(info.get("dropped", False))
        if on_step is not None:
            on_step(episode, obs, a_l, info)
        if terminated:
            reason = "success" if info["success"] else "finished"
            break
        if truncated:
            break
    record = dict(seed=int(seed), success=bool(info.get("success", False)), steps=episode.steps,
                  reason=reason, episode_return=ret, sim_s=episode.context.get_time(),
                  wall_s=time.perf_counter() - t0, max_contact_force_n=max_force,
                  slip_steps=slips, drop_steps=drops)
    record.update(episode.spec.record(episode.task, episode.context, episode.drawn))
    record.update(episode.drawn)
    return record
