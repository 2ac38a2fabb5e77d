"""The thesis's learning experiments.

    python -m apps.experiments fig63 --seeds 10 --steps 20000 --out runs/fig63
        Figure 6.3: success rate over training for big friction + constant
        lambda, big + decayed, small + decayed, small + constant (mean +- std
        over seeds). Trains one TD3 run per condition and seed (training.train;
        the same command again skips finished runs and resumes the others).
    python -m apps.experiments sweep models/training/sweep_example.yaml --out runs/sweep
        The training runs of a sweep spec (training.sweep: a base training config,
        named conditions and a grid of overrides, one sweep seed from which every
        run's seed derives), each an idempotent run folder under --out.

    fig63 and sweep run their trials as Ray tasks (the [ray] extra) on a local Ray
    instance (--num-cpus, default all local CPUs) or an existing cluster
    (--address); Ctrl-C cancels the running trials, which checkpoint, and keeps the
    finished ones; the same command again skips finished trials and resumes the rest.

    python -m apps.experiments fig64 --policy models/policies/residual.pt --out runs/fig64
        Figure 6.4: a_n and a_l per learning step in one successful episode.
    python -m apps.experiments curve --run runs/residual --out runs/residual/curve.png
        Success rate and mean return of one training run's episodes over training.
"""

from __future__ import annotations

import argparse
import csv
import dataclasses
import os
import sys
from pathlib import Path

import numpy as np

from apps.common import (ArgumentParser, UsageError, checked, input_file, int_in, length_m, positive_int, prepare_output,
                         run_main, save_figure, seed, write_json)
from apps.common import BadInput, bad_numbers, bad_outputs

CONDITIONS = {"big_constant": ("big", "constant"), "big_decayed": ("big", "decayed"),
              "small_decayed": ("small", "decayed"), "small_constant": ("small", "constant")}


def read_progress(progress_csv: Path) -> list[dict]:
    """The episodes of a run's progress.csv, checked: our header, numbers in every row
    (UsageError naming the file and line otherwise)."""
    from training.train import PROGRESS_HEADER
    try:
        with open(progress_csv, encoding="utf-8", newline="") as f:
            rows = list(csv.reader(f))
    except (UnicodeDecodeError, csv.Error) as e:
        raise UsageError(f"{progress_csv}: not a progress CSV ({type(e).__name__})") from None
    if not rows or ",".join(rows[0]) != PROGRESS_HEADER:
        raise UsageError(f"{progress_csv}: line 1 is not the header {PROGRESS_HEADER!r}")
    header = rows[0]
    out = []
    for line, r in enumerate(rows[1:], start=2):
        if len(r) != len(header):
            raise UsageError(f"{progress_csv}: line {line} has {len(r)} fields, expected {len(header)}")
        try:
            int(r[0])
            [float(v) for v in r[1:]]
        except ValueError:
            raise UsageError(f"{progress_csv}: line {line} is not numbers") from None
        out.append(dict(zip(header, r)))
    return out


def binned_mean(rows: list[dict], column: str, bins: np.ndarray) -> np.ndarray:
    """Mean of ``column`` over the episodes ending in each bin of training
    steps (NaN where none ended)."""
    t = np.array([int(r["timesteps"]) for r in rows])
    v = np.array([float(r[column]) for r in rows])
    out = np.full(len(bins) - 1, np.nan)
    for i, (a, b) in enumerate(zip(bins[:-1], bins[1:])):
        m = (t > a) & (t <= b)
        if m.any():
            out[i] = v[m].mean()
    return out


def fig63_spec(args):
    """The sweep of figure 6.3: four conditions times --seeds repetitions, their seeds
    derived from --sweep-seed (training.sweep)."""
    from training.config import STARTS, TrainConfig, replace
    from training.sweep import SweepSpec
    from models.scenes.peg_hole import FRICTION
    base = replace(TrainConfig(), **{"td3.total_steps": args.steps, "td3.n_envs": args.envs,
                                     "task.horizon": args.horizon, "env.end_depth": args.end_depth,
                                     "task.hole_xy_error": args.hole_xy_error})
    base.task = STARTS[args.start](base.task)
    conditions = {name: {"task.scenario.scene.friction": FRICTION[friction], "task.mixer.mode": mixer}
                  for name, (friction, mixer) in CONDITIONS.items()}
    return SweepSpec(seed=args.sweep_seed, seeds=args.seeds, base=base, conditions=conditions)


def check_trials(out: Path, spec_trials) -> dict:
    """Every trial folder's status (new, started, finished), read and checked before any
    training starts (UsageError naming the file of a folder that is not ours)."""
    from training.checkpoint import CheckpointError
    from training.train import run_status
    status = {}
    for t in spec_trials:
        try:
            status[t.name] = run_status(out / t.name, t.config)
        except (ValueError, CheckpointError) as e:
            raise UsageError(" ".join(str(e).split())) from None
    return status


def run_sweep(args, out: Path, spec_trials, desc: str) -> dict:
    """Train the trials not finished yet as Ray tasks (training.parallel) on a local Ray
    instance of --num-cpus CPUs or the cluster at --address; tqdm over finished trials.
    Ctrl-C: the running trials checkpoint, the finished run folders stay; exit 130."""
    from training.parallel import ray_session, run_trials
    flag = "--address" if args.address else "--num-cpus"
    cpus = args.num_cpus or os.cpu_count() or 1
    need = max(t.config.td3.n_envs for t in spec_trials)
    if args.address is None and need > cpus:    # Ray would wait for ever for such a trial
        raise UsageError(f"--num-cpus {cpus}: a trial needs td3.n_envs = {need} CPUs; "
                         "ask for more or use fewer environments")
    try:
        with ray_session(num_cpus=args.num_cpus, address=args.address, flag=flag) as ray:
            return run_trials(ray, spec_trials, out, desc=desc)
    except KeyboardInterrupt:
        print(f"interrupted: finished trials are kept under {out}; run the same command again "
              "to resume the others", file=sys.stderr)
        raise


def add_ray_arguments(p) -> None:
    p.add_argument("--num-cpus", type=int_in(1, 4096), default=None,
                   help="CPUs of the local Ray instance the app starts (default: all local CPUs); "
                        "a trial takes td3.n_envs of them")
    p.add_argument("--address", default=None,
                   help="run on an existing Ray cluster instead: auto or HEAD:6379, from one of its "
                        "nodes; every node needs this project installed and --out on a shared folder "
                        "(docs/experiments.md)")


def sweep(args):
    """A generic sweep from a spec file (training.sweep.SweepSpec)."""
    from training.sweep import load_spec, trials
    input_file(args.spec, "spec", suffixes=(".yaml", ".yml"))
    out = prepare_output(args.out, "--out", kind="dir")
    prepare_output(out / "sweep.json", "--out")
    require_ray_for(args)
    spec = checked(args.spec, load_spec, args.spec)
    spec_trials = checked(args.spec, trials, spec)
    check_trials(out, spec_trials)
    results = run_sweep(args, out, spec_trials, "trials")
    from training.train import read_result
    rows = []
    for t in spec_trials:
        r = read_result(out / t.name) or {}
        rows.append(dict(name=t.name, seed=t.config.seed, skipped=bool(results.get(t.name, {}).get("skipped")),
                         **{k: r.get(k) for k in ("num_timesteps", "finished", "episodes",
                                                  "success_rate_last_100_episodes")}))
    write_json(out / "sweep.json", dict(spec=str(args.spec), sweep_seed=spec.seed, seeds=spec.seeds,
                                        trials=rows))
    for r in rows:
        print(f"{r['name']}: seed {r['seed']}, {r['num_timesteps']} steps, {r['episodes']} episodes, "
              f"success (last 100) {r['success_rate_last_100_episodes']}"
              + (" (already finished)" if r["skipped"] else ""))
    return 0


def require_ray_for(args) -> None:
    from training.parallel import require_ray
    require_ray("--address" if args.address else "apps.experiments " + args.which)


def fig63(args):
    from training.sweep import trial_seeds, trials
    out = prepare_output(args.out, "--out", kind="dir")
    require_ray_for(args)
    spec_trials = checked("fig63", trials, fig63_spec(args))
    status = check_trials(out, spec_trials)
    bins = np.linspace(0, args.steps, args.bins + 1)
    for t in spec_trials:        # the finished runs' progress files are checked before any work
        if status[t.name] == "finished":
            read_progress(out / t.name / "progress.csv")
    run_sweep(args, out, spec_trials, "fig63 trials")
    curves = {}
    for name in CONDITIONS:
        per_seed = [binned_mean(read_progress(out / t.name / "progress.csv"), "success", bins)
                    for t in spec_trials if t.name.split("/")[0] == name]
        arr = np.array(per_seed)
        curves[name] = dict(mean=np.nanmean(arr, 0).tolist(), std=np.nanstd(arr, 0).tolist(),
                            per_seed=arr.tolist())
    result = dict(bins=bins.tolist(), seeds=args.seeds, sweep_seed=args.sweep_seed, steps=args.steps,
                  trial_seeds=trial_seeds(args.sweep_seed, args.seeds), curves=curves)
    write_json(out / "fig63.json", result)
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    x = 0.5 * (bins[:-1] + bins[1:])
    fig, ax = plt.subplots(figsize=(7, 4))
    for name, c in curves.items():
        m, s = np.array(c["mean"]), np.array(c["std"])
        ax.plot(x, m, label=name.replace("_", " friction, ") + " lambda")
        ax.fill_between(x, m - s, m + s, alpha=0.2)
    ax.set_xlabel("training steps")
    ax.set_ylabel("success rate (training episodes)")
    ax.set_ylim(0, 1)
    ax.legend()
    save_figure(fig, out / "fig63.png")
    return 0


def fig64(args):
    from diagrams.episode import TaskEpisode, run_episode
    from diagrams.peg_in_hole_baselines import NominalPolicy
    from models.residual_actor import PolicyFileError, load_actor
    from training.config import TrainConfig
    try:
        actor = load_actor(args.policy)
    except PolicyFileError as e:
        raise UsageError(str(e)) from None
    config = dataclasses.replace(TrainConfig().task, hole_xy_error=args.hole_xy_error, horizon=60)
    episode = TaskEpisode("peg_in_hole", config, residual_actor=actor)
    for seed in range(args.seed, args.seed + args.tries):
        log = []
        result = run_episode(episode, NominalPolicy(), seed, on_step=lambda e, o, a, info: log.append(
            dict(step=e.steps, region=info["region"], lam=info["lam_step"],
                 a_n=info["a_n"].tolist(), a_l=info["a_l"].tolist())))
        if result["success"]:
            break
    else:
        raise UsageError(f"no successful episode in {args.tries} tries")
    out = Path(args.out)
    write_json(out / "fig64.json", dict(seed=seed, steps=log, result=result))
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    steps = [r["step"] for r in log]
    limit = config.scenario.substepper.max_translation     # the mixer's scale of a_l (m)
    for r in log:        # what the residual adds to a_t: (1 - lambda) a_l, in m
        r["mixed_a_l"] = ((1 - r["lam"]) * limit * np.array(r["a_l"][:3])).tolist()
    fig, axes = plt.subplots(1, 3, figsize=(16, 4))
    for ax, key, unit in ((axes[0], "a_n", "m"), (axes[1], "a_l", "normalised"),
                          (axes[2], "mixed_a_l", "m, (1 - lambda) a_l")):
        v = np.array([r[key] for r in log])
        for j, lab in enumerate(["x", "y", "z"]):
            ax.plot(steps, v[:, j], label=f"{key} {lab}")
        changes = [r["step"] for a, r in zip(log[:-1], log[1:]) if a["region"] != r["region"]]
        for c in changes:
            ax.axvline(c, color="grey", ls=":")
        ax.set_xlabel("learning step")
        ax.set_ylabel(f"{key} ({unit}, unclipped)")
        ax.legend()
    save_figure(fig, out / "fig64.png")
    print(f"episode seed {seed}: success in {result['steps']} steps; wrote {out / 'fig64.png'}")
    return 0


def curve(args):
    run = Path(args.run)
    if not (run / "progress.csv").is_file():
        raise UsageError(f"--run {run}: no progress.csv (not a training run folder)")
    rows = read_progress(run / "progress.csv")
    if not rows:
        raise UsageError(f"--run {run}/progress.csv has no episodes yet")
    last = max(int(r["timesteps"]) for r in rows)
    bins = np.arange(0, last + args.bin, args.bin)
    success = binned_mean(rows, "success", bins)
    mean_ret = binned_mean(rows, "episode_return", bins)
    out = Path(args.out)
    write_json(out.with_suffix(".json"), dict(run=str(run), bins=bins.tolist(),   # empty bins: null
                                              success=success.tolist(), mean_return=mean_ret.tolist()))
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    x = 0.5 * (bins[:-1] + bins[1:])
    fig, ax = plt.subplots(figsize=(7, 4))
    ax.plot(x, success, "o-", label="success rate")
    ax.set_xlabel("training steps")
    ax.set_ylabel(f"success rate (training episodes, per {args.bin} steps)")
    ax.set_ylim(0, 1.02)
    ax2 = ax.twinx()
    ax2.plot(x, mean_ret, "s--", color="tab:orange", label="mean return")
    ax2.set_ylabel("mean episode return")
    fig.legend(loc="lower right", bbox_to_anchor=(0.85, 0.2))
    save_figure(fig, out)
    return 0


def build_parser():
    p = ArgumentParser(prog="python -m apps.experiments", description=__doc__,
                       formatter_class=argparse.RawDescriptionHelpFormatter)
    sub = p.add_subparsers(dest="which", required=True)
    a = sub.add_parser("fig63", help="success rate over training, four conditions")
    a.add_argument("--seeds", type=int_in(1, 100), default=3, help="repetitions per condition")
    a.add_argument("--sweep-seed", type=seed, default=0,
                   help="the seed from which every run's seed is derived (training.sweep)")
    a.add_argument("--steps", type=positive_int, default=5000)
    a.add_argument("--bins", type=int_in(1, 10000), default=10)
    a.add_argument("--envs", type=int_in(1, 64), default=2)
    a.add_argument("--start", default="above_hole", choices=["table", "above_hole"])
    a.add_argument("--horizon", type=int_in(1, 100000), default=24)
    a.add_argument("--end-depth", type=length_m(0.0, 0.13), default=0.015,
                   help="training episodes end, a success, this deep in the hole (m)")
    a.add_argument("--hole-xy-error", type=length_m(0.0, 0.05), default=0.008, help="m")
    a.add_argument("--out", default="runs/fig63")
    add_ray_arguments(a)
    w = sub.add_parser("sweep", help="the training runs of a sweep spec (training.sweep), on Ray",
                       formatter_class=argparse.RawDescriptionHelpFormatter, description=(
                           "Train every trial of a sweep spec as a Ray task; rerun to resume.\n\n"
                           "    python -m apps.experiments sweep models/training/sweep_example.yaml "
                           "--out runs/sweep_example\n"
                           "    python -m apps.experiments sweep SPEC.yaml --address auto --out /shared/runs/x"))
    w.add_argument("spec", metavar="SPEC.yaml", help="sweep spec: seed, seeds, base, conditions, grid")
    w.add_argument("--out", required=True, help="sweep folder: one run folder per trial, sweep.json")
    add_ray_arguments(w)
    b = sub.add_parser("fig64", help="a_n and a_l in one successful episode")
    b.add_argument("--policy", required=True, help="weight file (models/policies/*.pt)")
    b.add_argument("--hole-xy-error", type=length_m(0.0, 0.05), default=0.008, help="m")
    b.add_argument("--seed", type=seed, default=5000)
    b.add_argument("--tries", type=int_in(1, 10000), default=20)
    b.add_argument("--out", default="runs/fig64")
    c = sub.add_parser("curve", help="success rate and return over one training run")
    c.add_argument("--run", required=True, help="training run folder (with progress.csv)")
    c.add_argument("--bin", type=positive_int, default=1000, help="training steps per point")
    c.add_argument("--out", required=True, help="PNG path (a JSON is written beside it)")
    return p


_BASE = ("fig63", "--out", "{out}/f")
_BASE2 = ("curve", "--run", "{in}/badprogress")
_BASE3 = ("fig64", "--policy", "{in}/nohidden.pt")

#: Bad inputs this app must refuse (exit 2, one line naming the culprit, nothing
#: written); tests/fuzz_apps.py runs them, tests/test_fuzz_apps.py checks every option has one.
BAD_INPUTS = (
    *bad_numbers(_BASE, "--seeds", ("0", "-1")),
    *bad_numbers(_BASE, "--sweep-seed", ("-1", "x", "4294967296")),
    *bad_numbers(_BASE, "--steps", ("0", "x")),
    *bad_numbers(_BASE, "--bins", ("0",)),
    *bad_numbers(_BASE, "--envs", ("0",)),
    *bad_numbers(_BASE, "--end-depth", ("-1",)),
    *bad_numbers(_BASE, "--hole-xy-error", ("10",)),
    BadInput(("fig63", "--out", "{in}/afile"), "--out", "fig63 --out is a file"),
    BadInput(("fig63", "--seeds", "1", "--out", "{in}/evilfig63"), "config.yaml",
        "fig63 meets a folder of pickles that is not a run"),
    BadInput(("fig64", "--policy", "{in}/none.pt"), "none.pt", "fig64 --policy missing"),
    BadInput(("fig64", "--policy", "{in}/pickle.pt", "--out", "{out}/f"), "pickle.pt",
        "fig64 --policy a pickle"),
    BadInput((*_BASE3, "--out", "{out}/f"), "hidden", "fig64 --policy without hidden"),
    BadInput(("fig64", "--policy", "{in}/badhidden.pt", "--out", "{out}/f"), "hidden",
        "fig64 --policy with bad hidden"),
    BadInput((*_BASE3, "--tries", "0"), "--tries", "fig64 --tries 0"),
    BadInput((*_BASE3, "--seed", "-1"), "--seed", "fig64 --seed -1"),
    BadInput(("curve", "--run", "{in}/emptyfolder", "--out", "{out}/c.png"), "--run",
        "curve --run without progress"),
    BadInput((*_BASE2, "--out", "{out}/c.png"), "line 2", "curve --run bad progress.csv"),
    BadInput(("curve", "--run", "{in}/noepisodes", "--out", "{out}/c.png"), "no episodes",
        "curve --run no episodes"),
    BadInput(("curve", "--run", "{in}/evilrun", "--out", "{out}/c.png"), "progress.csv",
        "curve --run pickled progress.csv"),
    BadInput((*_BASE2, "--bin", "0", "--out", "{out}/c.png"), "--bin", "curve --bin 0"),
    *bad_numbers(_BASE, "--num-cpus", ("0", "x")),
    BadInput((*_BASE, "--envs", "4", "--num-cpus", "2"), "--num-cpus",
        "fig63 trials larger than --num-cpus"),
    *bad_numbers(("sweep", "{in}/sweep_ok.yaml", "--out", "{out}/sw"), "--num-cpus", ("0", "-1")),
    BadInput(("sweep", "{in}/sweep_ok.yaml", "--address", "127.0.0.1:1", "--out", "{out}/sw"),
        "--address", "sweep --address nobody listens"),
    BadInput(("sweep", "{in}/sweep_ok.yaml", "--address", "head", "--out", "{out}/sw"), "--address",
        "sweep --address without a port"),
    BadInput((*_BASE, "--address", "127.0.0.1:99999"), "--address", "fig63 --address bad port"),
    BadInput(("sweep", "{in}/none.yaml", "--out", "{out}/sw"), "none.yaml", "sweep spec missing"),
    BadInput(("sweep", "{in}/good.csv", "--out", "{out}/sw"), "good.csv", "sweep spec a CSV"),
    BadInput(("sweep", "{in}/sweep_ok.yaml", "--out", "{in}/afile"), "--out", "sweep --out a file"),
    BadInput(("sweep", "{in}/sweep_ok.yaml"), "--out", "sweep without --out"),
    BadInput(("sweep", "{in}/sweep_ok.yaml", "--out", "{in}/evilsweep"), "config.yaml",
        "sweep over a trial folder of pickles"),
    BadInput(("sweep", "{in}/sweep_unknown.yaml", "--out", "{out}/sw"), "sede",
        "sweep spec sweep_unknown"),
    BadInput(("sweep", "{in}/sweep_seeds.yaml", "--out", "{out}/sw"), "seeds",
        "sweep spec sweep_seeds"),
    BadInput(("sweep", "{in}/sweep_field.yaml", "--out", "{out}/sw"), "td3.nope",
        "sweep spec sweep_field"),
    BadInput(("sweep", "{in}/sweep_type.yaml", "--out", "{out}/sw"), "td3.batch_size",
        "sweep spec sweep_type"),
    BadInput(("sweep", "{in}/sweep_base.yaml", "--out", "{out}/sw"), "learning_rate",
        "sweep spec sweep_base"),
    BadInput(("sweep", "{in}/sweep_name.yaml", "--out", "{out}/sw"), "../x",
        "sweep spec sweep_name"),
    BadInput(("sweep", "{in}/sweep_empty.yaml", "--out", "{out}/sw"), "grid",
        "sweep spec sweep_empty"),
    BadInput(("sweep", "{in}/sweep_broken.yaml", "--out", "{out}/sw"), "sweep_broken",
        "sweep spec sweep_broken"),
    BadInput(("sweep", "{in}/sweep_seed.yaml", "--out", "{out}/sw"), "seed",
        "sweep spec sweep_seed"),
    BadInput(("sweep", "{in}/sweep_value.yaml", "--out", "{out}/sw"), "friction",
        "sweep spec sweep_value"),
    *bad_outputs(_BASE2, "--out", ".png"),
    BadInput(("sweep", "{in}/r2_sweep_huge.yaml", "--out", "{out}/sw"), "grid",
        "r2: sweep grid of 1e7 points"),
    BadInput(("sweep", "{in}/r2_sweep_repeat.yaml", "--out", "{out}/sw"), "twice",
        "r2: sweep grid value repeated"),
    BadInput((*_BASE, "--start", "moon"), "--start", "fig63 --start moon"),
    *bad_numbers(_BASE, "--horizon", ("0", "100001")),
    *bad_numbers((*_BASE3, "--out", "{out}/f"), "--hole-xy-error", ("10", "-0.1")),
)


def main_impl(argv=None):
    args = build_parser().parse_args(argv)
    if args.which == "curve":
        out = prepare_output(args.out, "--out", suffixes=(".png", ".svg", ".pdf"))
        prepare_output(out.with_suffix(".json"), "--out")
        return curve(args)
    if args.which == "fig63":
        return fig63(args)
    if args.which == "sweep":
        return sweep(args)
    input_file(args.policy, "--policy", suffixes=(".pt",), kind="model")
    prepare_output(args.out, "--out", kind="dir")
    return fig64(args)


def main(argv=None) -> int:
    return run_main(main_impl, argv)


if __name__ == "__main__":
    sys.exit(main())
