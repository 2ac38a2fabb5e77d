"""The peg-in-hole task systems act once per learning step, not at 1 kHz:
the sub-stepper reads its action input only when a plan starts, and nothing
else pulls on the nominal policy, the mixer or the residual policy per tick."""

import functools

from diagrams.peg_in_hole import PegInHoleConfig
from diagrams.episode import TaskEpisode, run_episode
from models.residual_actor import load_actor
from systems.control.cartesian_impedance_controller import CartesianImpedanceController
from systems.peg_in_hole.lambda_mixer import LambdaMixer
from systems.peg_in_hole.nominal_region_policy import NominalRegionPolicy
from systems.peg_in_hole.residual_policy import ResidualPolicy

SHIPPED = "models/policies/residual.pt"


def test_task_systems_are_evaluated_a_few_times_per_step_not_per_tick(monkeypatch):
    counts = {}

    def count_calls(cls, name):
        original = getattr(cls, name)

        @functools.wraps(original)
        def wrapper(*args, **kwargs):
            counts[cls.__name__] = counts.get(cls.__name__, 0) + 1
            return original(*args, **kwargs)
        monkeypatch.setattr(cls, name, wrapper)
    for cls, name in ((NominalRegionPolicy, "_CalcAction"), (LambdaMixer, "_CalcMix"),
                      (ResidualPolicy, "_CalcAction"),
                      (CartesianImpedanceController, "_UpdateTorque")):
        count_calls(cls, name)
    episode = TaskEpisode("peg_in_hole", PegInHoleConfig(horizon=10),
                          residual_actor=load_actor(SHIPPED))
    record = run_episode(episode, None, seed=1000)
    ticks = round(record["sim_s"] / episode.config.scenario.plant_config.time_step)
    assert ticks <= counts["CartesianImpedanceController"] <= ticks + 1   # every tick, t = 0 too
    for name in ("NominalRegionPolicy", "LambdaMixer", "ResidualPolicy"):
        # at each plan's start, and when the episode runner reads the outputs
        assert 1 <= counts[name] <= 3 * record["steps"] + 3, (name, counts[name], record)
    assert ticks > 20 * counts["LambdaMixer"]
