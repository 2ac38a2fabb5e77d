"""How far can a horizontal residual go in the hard peg-in-hole condition
(docs/hard_residual.md)? A study, not a policy: an oracle residual that knows
the true hole (privileged: the simulation's peg pose and hole frame) and,
while the peg is above the block top in region III, moves the peg's true
bottom centre onto the hole axis within each learning step (as far as the
mixer's (1 - lambda) 10 mm allows). No learned residual that moves the peg
horizontally can know more; where this oracle fails, the search is not what
stands in the way.

    python tools/tight_oracle_study.py --seed 7000 --episodes 10 --json out/oracle.json
    python tools/tight_oracle_study.py --lift 0.5 --seed 7000 --episodes 10

With ``--lift L`` the oracle also drives the residual's height component:
while the peg is more than ``--aligned`` off the axis it lifts with L (in
[-1, 1]; 0.5 gives +1 mm per step against the nominal's 1.5 mm press), so
that it moves the peg unloaded instead of dragging it over the rim, and lets
the nominal press once aligned (a 3-D residual; the shipped residuals drive
dx, dy only).

The condition is apps.insert's ``--preset tight --grasp friction`` with the
given hole-estimate error. Per episode it reports success, steps, the steps
with the peg slipped in the hand, and the final distance to the hole bottom.
"""

import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from apps.common import (ArgumentParser, float_in, length_m, positive_int, prepare_output,  # noqa: E402
                         run_main, seed, write_json)


def build_parser():
    p = ArgumentParser(prog="python tools/tight_oracle_study.py", description=__doc__)
    p.add_argument("--seed", type=seed, default=7000, help="first episode seed (default 7000)")
    p.add_argument("--episodes", type=positive_int, default=10, help="episodes (default 10)")
    p.add_argument("--hole-xy-error", type=length_m(0.0, 0.05), default=0.008,
                   help="radius (m) of the hole-estimate error disk (default 0.008)")
    p.add_argument("--lift", type=float_in(-1.0, 1.0), default=0.0,
                   help="height residual while misaligned (default 0: a horizontal oracle)")
    p.add_argument("--aligned", type=length_m(0.0, 0.01), default=0.0003,
                   help="distance (m) from the axis below which the oracle stops lifting")
    p.add_argument("--json", metavar="PATH", help="write the records as JSON")
    return p


class OracleResidual:
    """a_l (6) that moves the true peg bottom centre onto the true hole axis
    while the peg is above the block top (``top`` m above the hole bottom)."""

    def __init__(self, episode, lam: float, top: float, lift: float = 0.0,
                 aligned: float = 0.0003):
        self._episode, self._top = episode, top
        self._lift, self._aligned = float(lift), float(aligned)
        # The mixer scales a_l to the sub-stepper's limit (m).
        self._gain = 1.0 / ((1.0 - lam) * episode.config.scenario.substepper.max_translation)

    def reset(self, seed=None):
        pass

    def __call__(self, observation):
        observer = self._episode.task.observer
        p = observer.p_HP_true(observer.GetMyContextFromRoot(self._episode.context))
        a = np.zeros(6)
        if p[2] > self._top - 0.002:
            a[:2] = np.clip(-p[:2] * self._gain, -1.0, 1.0)
            if np.hypot(p[0], p[1]) > self._aligned:
                a[2] = self._lift
        return a


def main_impl(argv=None):
    args = build_parser().parse_args(argv)
    json_path = prepare_output(args.json, "--json", suffixes=(".json",))
    from diagrams.episode import TaskEpisode, run_episode
    from diagrams.peg_in_hole import Configure
    from diagrams.tasks import load_task_config
    from frontend.runtime import Summarize
    # apps.insert --preset tight --grasp friction --hole-xy-error E (its mixer: region)
    config = Configure(load_task_config("peg_in_hole"), preset="tight", grasp="friction",
                       mixer="region", hole_xy_error=args.hole_xy_error)
    episode = TaskEpisode("peg_in_hole", config)
    oracle = OracleResidual(episode, config.mixer.lam, config.scene.hole_depth, args.lift,
                            args.aligned)
    records = []
    for s in range(args.seed, args.seed + args.episodes):
        r = run_episode(episode, oracle, s)
        records.append(r)
        print(f"seed {s}: success {r['success']}, {r['steps']} steps, slipped "
              f"{r['slip_steps']} steps, final distance {r['final_distance_m']:.4f} m", flush=True)
    summary = dict(study="oracle residual", lift=args.lift, aligned_m=args.aligned,
                   hole_xy_error=args.hole_xy_error,
                   seed=args.seed, **Summarize(records))
    print(f"oracle: success {summary['success_rate']:.0%} over {len(records)} episodes, "
          f"{summary['slip_count']} with a slip")
    if json_path:
        write_json(json_path, summary)
    return 0


if __name__ == "__main__":
    sys.exit(run_main(main_impl))
