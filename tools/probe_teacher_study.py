"""How much could a residual on the force search's probes gain, and can it be
learnt from what the residual observes (docs/hard_residual.md, issue 22)? A
study, not a policy.

``collect`` runs the full tight task (the shipped tight scenario file, its
horizon and start) with the search and a residual on its probes
(``PegInHoleEnv(base="search_probes")``), in one of two modes:

* ``search``: a zero residual, the search itself;
* ``teacher``: a privileged teacher, which knows the hole estimate's error
  (the simulation's truth) and at each step that chooses a probe moves the
  probe onto the true hole centre, as far as ``force_search.probe_shift``
  allows. No residual on the probes can do better than its best move; the gap
  between the teacher and the search is the most that residual could gain.

At each step that chooses a probe it records the residual's observation (29),
the proposed probe and the true hole (x, y in the estimated hole frame H, m),
the teacher's action, and the search's summed cost per candidate hole centre.

``analyse`` asks whether the teacher's move can be predicted from the
observation: a ridge regression and a small MLP (scikit-learn), fitted on
some seeds and scored on the others (5 folds grouped by seed), each scored by
how far the corrected probe lies from the true hole and how often it lies
within the clearance (0.5 mm radial: a probe there drops in). It also scores
the search's belief: whether the true hole lies in the band of candidates the
probe is the centroid of, and the least-cost candidate as a probe.

    python tools/probe_teacher_study.py collect --mode search --seed 400000 --episodes 60 --out out/probes_search.npz
    python tools/probe_teacher_study.py collect --mode teacher --seed 400000 --episodes 60 --out out/probes_teacher.npz
    python tools/probe_teacher_study.py analyse out/probes_search.npz --json out/probes_analysis.json
"""

import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from apps.common import (ArgumentParser, input_file, positive_int, prepare_output,  # noqa: E402
                         run_main, seed, write_json)

SCENARIO = "models/scenarios/peg_in_hole_tight.yaml"
CLEARANCE = 0.0005      # radial clearance of the tight scenario (m)


def build_parser():
    p = ArgumentParser(prog="python tools/probe_teacher_study.py", description=__doc__)
    sub = p.add_subparsers(dest="command", required=True)
    c = sub.add_parser("collect", help="run episodes and record the probe decisions")
    c.add_argument("--mode", choices=("search", "teacher"), default="search",
                   help="a zero residual (the search) or the privileged teacher (default search)")
    c.add_argument("--seed", type=seed, default=400000, help="first episode seed (default 400000)")
    c.add_argument("--episodes", type=positive_int, default=10, help="episodes (default 10)")
    c.add_argument("--out", required=True, help="the records (.npz)")
    a = sub.add_parser("analyse", help="fit predictors of the teacher's move and score them")
    a.add_argument("records", nargs="+", help="collect's .npz files")
    a.add_argument("--json", help="write the scores here")
    return p


def make_env():
    """The tight task with a residual on the search's probes, observing the search's state."""
    from diagrams.peg_in_hole_env import PegInHoleEnv
    from diagrams.tasks import load_task_config
    config = load_task_config("peg_in_hole", SCENARIO)
    config.observation.wrench = config.observation.tilt = config.observation.search = True
    return config, PegInHoleEnv(config, base="search_probes", action_dims=2)


def collect(mode: str, first_seed: int, episodes: int, out: str, progress=print) -> dict:
    """Runs the episodes and writes the records; returns success and steps."""
    config, env = make_env()
    search, observer = env.episode.task.search, env.episode.task.observer
    shift = config.force_search.probe_shift
    rows, costs, results = [], [], []
    for s in range(first_seed, first_seed + episodes):
        obs, _ = env.reset(seed=s)
        context = env.episode.context
        error = observer.GetMyContextFromRoot(context).get_numeric_parameter(
            observer.estimate_parameter).get_value()
        p_H_hole = -np.asarray(error[:2])      # the true hole centre in H (no yaw error here)
        steps = 0
        while True:
            decided = search.proposal(search.GetMyContextFromRoot(context))[1]
            action = np.zeros(2)
            if obs[-6] > 0.5:                  # search_state's "this step chooses a probe"
                teacher = np.clip((p_H_hole - decided[1:3]) / shift, -1.0, 1.0)
                rows.append(np.r_[s, steps, obs, decided[1:3], p_H_hole, teacher])
                costs.append(search.candidate_cost(decided).astype(np.float32))
                if mode == "teacher":
                    action = teacher
            obs, _, terminated, truncated, info = env.step(action)
            steps += 1
            if terminated or truncated:
                break
        results.append((s, float(bool(info.get("success"))), steps))
        progress(f"seed {s}: {'success' if results[-1][1] else 'failure'} in {steps} steps")
    np.savez(out, rows=np.array(rows), costs=np.array(costs), results=np.array(results),
             candidates=np.asarray(search.candidates))
    r = np.array(results)
    return dict(mode=mode, episodes=episodes, success=float(r[:, 1].mean()),
                mean_steps=float(r[:, 2].mean()), probe_decisions=len(rows))


def _probe_scores(p_H_hole, probes) -> dict:
    d = np.linalg.norm(p_H_hole - probes, axis=1)
    return dict(median_error_mm=1e3 * float(np.median(d)), mean_error_mm=1e3 * float(d.mean()),
                within_clearance=float(np.mean(d <= CLEARANCE)))


def analyse(paths, band: float = 2.5) -> dict:
    """Scores of the search's probes, the least-cost candidate and two predictors."""
    from sklearn.linear_model import Ridge
    from sklearn.model_selection import GroupKFold
    from sklearn.neural_network import MLPRegressor
    data = [np.load(p) for p in paths]
    rows = np.concatenate([d["rows"] for d in data])
    costs = np.concatenate([d["costs"] for d in data])
    candidates = data[0]["candidates"]
    n_obs = rows.shape[1] - 8
    seeds, X = rows[:, 0], rows[:, 2:2 + n_obs]
    probes, p_H_hole, teacher = (rows[:, 2 + n_obs + k:4 + n_obs + k] for k in (0, 2, 4))
    truth = np.argmin(np.linalg.norm(candidates[None] - p_H_hole[:, None], axis=2), axis=1)
    in_band = [c[k] <= c.min() + band for c, k in zip(costs, truth)]
    result = dict(decisions=len(rows), seeds=len(np.unique(seeds)),
                  truth_in_band=float(np.mean(in_band)),
                  search=_probe_scores(p_H_hole, probes),
                  least_cost=_probe_scores(p_H_hole, candidates[np.argmin(costs, axis=1)]))
    models = dict(ridge=lambda: Ridge(alpha=1.0),
                  mlp=lambda: MLPRegressor(hidden_layer_sizes=(64, 64), alpha=1e-3,
                                           max_iter=2000, random_state=0))
    for name, make in models.items():
        predicted = np.zeros_like(teacher)
        for train, test in GroupKFold(5).split(X, teacher, seeds):
            mu, sd = X[train].mean(0), X[train].std(0) + 1e-9
            model = make().fit((X[train] - mu) / sd, teacher[train])
            predicted[test] = model.predict((X[test] - mu) / sd)
        step = np.clip(predicted, -1, 1) * _probe_shift()
        result[name] = _probe_scores(p_H_hole, probes + step)
    return result


def _probe_shift() -> float:
    from diagrams.tasks import load_task_config
    return load_task_config("peg_in_hole", SCENARIO).force_search.probe_shift


def main(argv=None):
    args = build_parser().parse_args(argv)
    if args.command == "collect":
        out = prepare_output(args.out, suffixes=(".npz",))
        print(collect(args.mode, args.seed, args.episodes, str(out)))
    else:
        records = [input_file(r, "records", suffixes=(".npz",)) for r in args.records]
        out = prepare_output(args.json, "--json", suffixes=(".json",))
        result = analyse(records)
        print(result)
        if out is not None:
            write_json(out, result)


if __name__ == "__main__":
    sys.exit(run_main(main))
