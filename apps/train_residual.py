"""Train the residual policy with stable-baselines3 TD3 on the peg-in-hole task.

    python -m apps.train_residual --out runs/residual --steps 30000
    python -m apps.train_residual --out runs/r5 --config models/training/residual_r5.yaml
    python -m apps.train_residual --out runs/residual --resume          # continue
    python -m apps.train_residual --out runs/smoke --test               # CI smoke run

--config takes a training config YAML (training.config.TrainConfig: seed, td3,
env, and the whole peg-in-hole task config nested under task); the flags
override its fields. models/training/residual_r5.yaml is the run of the
shipped policy (models/policies/residual.pt).

The run folder --out (training.train): config.yaml (every field), progress.csv
(per episode: timesteps, return, steps, success, mean lambda, wall time),
checkpoints/ (networks, optimizers and replay buffer every
td3.checkpoint_every steps and on Ctrl-C, in a data-only format read without
unpickling anything; the actor at each of those steps as policy_<steps>.pt),
policy.pt (the final actor in the project's weight format) and result.json.
The same command again skips a finished run and continues an unfinished one
from its checkpoint; a folder holding another config is refused.

Exit status: 0; 2 on bad input (a flag, a --config field, a run folder that is
not ours or holds another config), nothing written; 130 on Ctrl-C, after a
checkpoint.
"""

import argparse
import sys

from apps.common import (ArgumentParser, UsageError, input_file, int_in, length_m, positive_int,
                         prepare_output, run_main, seed)
from apps.common import BadInput, bad_numbers
from models.scenes.peg_hole import FRICTION

MAX_HOLE_XY_ERROR = 0.05   # m: beyond the block's half width the task makes no sense
MAX_END_DEPTH = 0.13       # m: the hole's depth (preset thesis)
MAX_HORIZON = 100000


def build_parser():
    p = ArgumentParser(prog="python -m apps.train_residual", description=__doc__,
                       formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--out", required=True, help="run folder")
    p.add_argument("--config", metavar="FILE.yaml",
                   help="training config YAML (training.config.TrainConfig, pydrake.common.yaml)")
    p.add_argument("--steps", type=positive_int, help="total environment steps (td3.total_steps)")
    p.add_argument("--seed", type=seed, help="seed of the model, the environments and their episodes")
    p.add_argument("--envs", type=int_in(1, 64), help="parallel environments (SubprocVecEnv when > 1)")
    p.add_argument("--hole-xy-error", type=length_m(0.0, MAX_HOLE_XY_ERROR),
                   help=f"hole position estimate error (m, 0 to {MAX_HOLE_XY_ERROR})")
    p.add_argument("--mixer", choices=["constant", "region", "decayed"])
    p.add_argument("--friction", choices=sorted(FRICTION), help="small (0.3) or big (1.0)")
    p.add_argument("--start", choices=["table", "above_hole"], help="where episodes start")
    p.add_argument("--horizon", type=int_in(1, MAX_HORIZON), help="learning steps per episode")
    p.add_argument("--end-depth", type=length_m(0.0, MAX_END_DEPTH),
                   help="end a training episode, a success, this deep in the hole (m; 0: full task)")
    p.add_argument("--resume", action="store_true",
                   help="continue the run in --out with its own config.yaml (--steps may extend it)")
    p.add_argument("--test", action="store_true", help="smoke run: 100 steps, 1 env, horizon 20")
    return p


_BASE = ("--out", "{out}/run", "--test")

#: Bad inputs this app must refuse (exit 2, one line naming the culprit, nothing
#: written); tests/fuzz_apps.py runs them, tests/test_fuzz_apps.py checks every option has one.
BAD_INPUTS = (
    *bad_numbers(_BASE, "--steps", ("0", "-1", "x", "1e3")),
    *bad_numbers(_BASE, "--seed", ("-1", "x")),
    *bad_numbers(_BASE, "--envs", ("0", "100")),
    *bad_numbers(_BASE, "--hole-xy-error", ("10", "-0.1", "nan")),
    *bad_numbers(_BASE, "--horizon", ("0", "-5")),
    *bad_numbers(_BASE, "--end-depth", ("-1", "1", "inf")),
    *bad_numbers(_BASE, "--mixer", ("foo",)),
    BadInput((*_BASE, "--config", "{in}/none.yaml"), "none.yaml", "--config missing"),
    BadInput((*_BASE, "--config", "{in}/unknown.yaml"), "batch_sise", "--config unknown.yaml"),
    BadInput((*_BASE, "--config", "{in}/broken.yaml"), "YAML", "--config broken.yaml"),
    BadInput((*_BASE, "--config", "{in}/bs0.yaml"), "batch_size", "--config bs0.yaml"),
    BadInput((*_BASE, "--config", "{in}/hidden.yaml"), "hidden", "--config hidden.yaml"),
    BadInput((*_BASE, "--config", "{in}/lr.yaml"), "learning_rate", "--config lr.yaml"),
    BadInput((*_BASE, "--config", "{in}/gamma.yaml"), "gamma", "--config gamma.yaml"),
    BadInput((*_BASE, "--config", "{in}/preset.yaml"), "hole_diameter", "--config preset.yaml"),
    BadInput((*_BASE, "--config", "{in}/dims.yaml"), "action_dims", "--config dims.yaml"),
    BadInput((*_BASE, "--config", "{in}/list.yaml"), "mapping", "--config list.yaml"),
    BadInput((*_BASE, "--config", "{in}/str.yaml"), "total_steps", "--config str.yaml"),
    BadInput((*_BASE, "--config", "{in}/nanlr.yaml"), "learning_rate", "--config nanlr.yaml"),
    BadInput((*_BASE, "--config", "{in}/bigbatch.yaml"), "batch_size", "--config bigbatch.yaml"),
    BadInput((*_BASE, "--config", "{in}/hxy.yaml"), "hole_xy_error", "--config hxy.yaml"),
    BadInput((*_BASE, "--config", "{in}/wall.yaml"), "wall_contact", "--config wall.yaml"),
    BadInput((*_BASE, "--config", "{in}/bool.yaml"), "seed", "--config bool.yaml"),
    BadInput((*_BASE, "--config", "{in}/binary.yaml"), "binary.yaml", "--config binary.yaml"),
    BadInput((*_BASE, "--config", "{in}/huge.yaml"), "learning_rate", "--config huge.yaml"),
    BadInput((*_BASE, "--config", "{in}/scalar.yaml"), "mapping", "--config scalar.yaml"),
    BadInput((*_BASE, "--config", "{in}/nested.yaml"), "hidden", "--config nested.yaml"),
    BadInput((*_BASE, "--config", "{in}/negsteps.yaml"), "total_steps", "--config negsteps.yaml"),
    BadInput((*_BASE, "--config", "{in}/flat.yaml"), "batch_size", "--config flat.yaml"),
    BadInput((*_BASE, "--config", "{in}/deep.yaml"), "end_depth", "--config deep.yaml"),
    BadInput((*_BASE, "--config", "{in}/tag.yaml"), "PegHoleScene", "--config tag.yaml"),
    BadInput((*_BASE, "--config", "{in}/base.yaml"), "env.base", "--config base.yaml"),
    BadInput((*_BASE, "--config", "{in}/base_obs.yaml"), "wrench and tilt",
             "--config base_obs.yaml"),
    BadInput((*_BASE, "--config", "{in}/rscale.yaml"), "residual_scale",
             "--config rscale.yaml"),
    BadInput((*_BASE, "--config", "{in}/probes_obs.yaml"), "observation.search",
             "--config probes_obs.yaml"),
    BadInput((*_BASE, "--config", "{in}/probes_dims.yaml"), "action_dims",
             "--config probes_dims.yaml"),
    BadInput((*_BASE, "--config", "{in}/shift.yaml"), "probe_shift", "--config shift.yaml"),
    BadInput(("--out", "{in}/afile", "--test"), "--out", "--out is a file"),
    BadInput(("--out", "/proc/d2a/run", "--test"), "--out", "--out in /proc"),
    BadInput(("--out", "{in}/evilrun", "--resume"), "config.yaml",
        "--resume a run folder of pickles"),
    BadInput(("--out", "{in}/emptyfolder", "--resume"), "config.yaml", "--resume an empty folder"),
    BadInput(("--out", "{out}/none", "--resume"), "--out", "--resume a missing folder"),
    BadInput(("--out", "{in}/evilrun", "--test"), "config.yaml", "--out holds a foreign run"),
    BadInput(("--out", "{in}/otherrun", "--test"), "another config",
        "--out holds a run of another config"),
    BadInput((*_BASE, "--config", "{in}/r2_fifo.yaml"), "FIFO", "r2: --config a FIFO"),
    BadInput(("--out", "{in}/r2_linkrun", "--resume"), "outside the run folder",
        "r2: --resume with checkpoints/ a link out"),
    BadInput(("--out", "{in}/r2_danglerun", "--resume"), "broken link",
        "r2: --resume with a dangling progress.csv"),
    *bad_numbers(_BASE, "--friction", ("sticky",)),
    *bad_numbers(_BASE, "--start", ("moon",)),
)


def load_config(args):
    """The config file (or the defaults), then --test, then the flags; checked."""
    from training.config import STARTS, TrainConfig, check_config, load_train_config, replace
    where = f"--config {args.config}" if args.config else "config"
    if args.config:   # the file's own values are checked, also those --test or flags override
        input_file(args.config, "--config", kind="yaml")
        try:
            c = load_train_config(args.config)
        except UnicodeDecodeError:
            raise UsageError(f"--config {args.config}: not a text file") from None
        except ValueError as e:
            raise UsageError(f"--config {' '.join(str(e).split())}") from None
    else:
        c = TrainConfig()
    changes = {}
    if args.test:
        changes.update({"td3.total_steps": 100, "td3.n_envs": 1, "td3.learning_starts": 50,
                        "td3.checkpoint_every": 50, "td3.buffer_size": 10000, "task.horizon": 20})
    for name, value in (("td3.total_steps", args.steps), ("seed", args.seed), ("td3.n_envs", args.envs),
                        ("task.hole_xy_error", args.hole_xy_error), ("task.mixer.mode", args.mixer),
                        ("task.horizon", args.horizon), ("env.end_depth", args.end_depth),
                        ("task.scenario.scene.friction", FRICTION.get(args.friction))):
        if value is not None:
            changes[name] = value
    c = replace(c, **changes)
    if args.start:
        c.task = STARTS[args.start](c.task)
    try:
        return check_config(c)
    except ValueError as e:
        raise UsageError(f"{where}: {' '.join(str(e).split())}") from None


def main_impl(argv=None):
    args = build_parser().parse_args(argv)
    out = prepare_output(args.out, "--out", kind="dir")
    from training.config import replace
    from training.train import read_run_config, run_status, train
    if args.resume:
        if not out.is_dir():
            raise UsageError(f"--out {out}: no such run folder to resume")
        c = read_run_config(out)
        if args.steps:
            c = replace(c, **{"td3.total_steps": args.steps})
    else:
        c = load_config(args)
    if run_status(out, c) == "finished":     # checked before anything is built
        print(f"{out}: already finished ({c.td3.total_steps} steps), nothing to do")
        return 0
    result = train(c, out)
    print(f"{result['num_timesteps']} steps; policy written to {out / 'policy.pt'}")
    return 0


def main(argv=None) -> int:
    return run_main(main_impl, argv)


if __name__ == "__main__":
    sys.exit(main())
