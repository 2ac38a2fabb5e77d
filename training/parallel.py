"""Ray for sweeps and evaluation: training trials and seeded episodes as Ray work.

Ray is an optional extra (``pip install -e '.[ray]'``; the ``ray`` core package,
about 250 MB installed): :func:`require_ray` says so in one line, checked by the apps
before any work. :func:`ray_session` starts a local Ray instance (``num_cpus``, default
all local CPUs) or connects to an existing cluster (``address``); a local instance
keeps its files in a temporary folder outside the repository, reports no usage
statistics, prints only errors (workers' output stays in their logs) and is shut down
on leaving, also on Ctrl-C, so that no process is left behind.

* :func:`run_trials`: ``training.train.train`` for each trial as one Ray task
  (``td3.n_envs`` CPUs each); the driver shows a tqdm bar over finished trials. On
  Ctrl-C the running tasks are cancelled: each one's ``train`` checkpoints on the
  KeyboardInterrupt Ray raises in it, the finished run folders stay as they are, and
  the next call resumes the others.
* :func:`run_episodes`: seeded episodes across ``workers`` Ray actors, each owning one
  ``TaskEpisode`` (built once) and running each seed with ``diagrams.episode.run_episode``,
  the serial path's one function and record; the records come back in seed order, equal
  to the serial run's but for their wall time. Callers go through
  ``frontend.runtime.RunEpisodes(task, config, seeds, workers)``.

Configs travel as YAML text (``yaml_dump_typed``): Drake's config structs do not pickle.
"""

import contextlib
import logging
import os
import shutil
import sys
import tempfile
from pathlib import Path

from training.local_ray import init_local, probe_ray_head, refresh_auth_config

ROOT = Path(__file__).resolve().parents[1]
EXTRA = "pip install -e '.[ray]'"
#: Object store of a local instance (bytes): configs, records and results are small.
OBJECT_STORE_BYTES = 200 * 1024**2
#: How long cancelled trials get to write their checkpoint (s).
CANCEL_GRACE_S = 120.0


class RayUnavailable(ValueError):
    """Ray is not installed (the optional extra), or the cluster cannot be reached."""


def require_ray(flag: str):
    """The ``ray`` module; RayUnavailable naming ``flag`` when the extra is missing."""
    try:
        import ray
    except ImportError:
        raise RayUnavailable(f"{flag} needs Ray, an optional extra: {EXTRA}") from None
    return ray


@contextlib.contextmanager
def ray_session(num_cpus=None, address=None, flag: str = "--workers"):
    """A local Ray instance with ``num_cpus`` CPUs (None: all local CPUs), or the cluster at
    ``address``; shut down (and a local instance's temporary folder removed) on leaving."""
    ray = require_ray(flag)
    if ray.is_initialized():            # a caller's session (e.g. a test's): use it as it is
        yield ray
        return
    old = {k: os.environ.get(k) for k in ("RAY_USAGE_STATS_ENABLED", "PYTHONPATH", "RAY_AUTH_MODE",
                                          "RAY_AUTH_TOKEN")}
    os.environ["RAY_USAGE_STATS_ENABLED"] = "0"          # offline: no usage report
    paths = [str(ROOT)] + ([old["PYTHONPATH"]] if old["PYTHONPATH"] else [])
    os.environ["PYTHONPATH"] = os.pathsep.join(paths)    # local workers import the project
    tmp = None
    kwargs = dict(include_dashboard=False, log_to_driver=False, logging_level=logging.ERROR,
                  configure_logging=True)
    try:
        if address is None:
            tmp = tempfile.mkdtemp(prefix="d2a-ray-")
            kwargs.update(num_cpus=num_cpus, object_store_memory=OBJECT_STORE_BYTES, _temp_dir=tmp)
        else:   # the cluster's nodes need the project (the same commit) installed
            _probe(address)
            kwargs.update(address=address)
        try:
            init_local(ray, **kwargs) if address is None else ray.init(**kwargs)   # loopback, token
        except (ConnectionError, RuntimeError, ValueError) as e:
            where = f"--address {address}" if address else "a local Ray instance"
            hint = (" (a cluster started without RAY_AUTH_MODE=token refuses this driver's token: "
                    "docs/experiments.md)") if address else ""
            raise RayUnavailable(f"{where}: {' '.join(str(e).split())[:300]}{hint}") from None
        yield ray
    finally:
        if ray.is_initialized():
            ray.shutdown()
        for k, v in old.items():
            if v is None:
                os.environ.pop(k, None)
            else:
                os.environ[k] = v
        refresh_auth_config()       # this process reads the restored RAY_AUTH_* again
        if tmp is not None:
            shutil.rmtree(tmp, ignore_errors=True)


def _probe(address: str, timeout_s: float = 3.0) -> None:
    """A HOST:PORT address answers a TCP connection within ``timeout_s`` (Ray itself retries
    an unreachable one for minutes, logging every few seconds); ``auto`` is left to Ray."""
    if address == "auto":
        return
    host, sep, port = address.rpartition(":")
    if not sep or not host or not port.isdigit() or not 0 < int(port) < 65536:
        raise RayUnavailable(f"--address {address}: expected auto or HOST:PORT (the head's GCS port)")
    try:
        probe_ray_head(host, int(port), timeout_s)    # TCP and an HTTP/2 (gRPC) answer
    except ConnectionError as e:
        raise RayUnavailable(f"--address {address}: {e}") from None


# ---------------------------------------------------------------------------------------
# training trials


def _train_task(config_yaml: str, out: str) -> dict:
    from training.config import load_train_config
    from training.train import train
    return train(load_train_config(data=config_yaml), out, progress=False)


def run_trials(ray, trials, out, *, desc: str = "trials") -> dict:
    """Train every trial of ``trials`` (training.sweep.Trial) below ``out`` as a Ray task;
    return ``{trial name: result}``. Trials already finished are not submitted. The caller
    checks the folders first (``training.train.run_status``)."""
    from tqdm import tqdm
    from training.config import dump_train_config
    from training.train import run_status
    remote = ray.remote(max_retries=0)(_train_task)
    results, pending = {}, {}
    bar = tqdm(total=len(trials), unit="trial", desc=desc, file=sys.stderr)
    try:
        for t in trials:
            if run_status(Path(out) / t.name, t.config) == "finished":
                results[t.name] = dict(skipped=True)
                bar.update(1)
                continue
            ref = remote.options(num_cpus=t.config.td3.n_envs).remote(
                dump_train_config(t.config), str(Path(out) / t.name))
            pending[ref] = t.name
        while pending:
            done, _ = ray.wait(list(pending), num_returns=1)
            name = pending.pop(done[0])
            results[name] = ray.get(done[0])
            bar.update(1)
    except BaseException:      # Ctrl-C, or a trial that failed: the others checkpoint first
        _cancel(ray, list(pending))
        raise
    finally:
        bar.close()
    return results


def _cancel(ray, refs) -> None:
    """Cancel running trials and give them time to checkpoint (their train() catches the
    KeyboardInterrupt, saves and re-raises)."""
    for ref in refs:
        ray.cancel(ref, force=False)
    if refs:
        ray.wait(refs, num_returns=len(refs), timeout=CANCEL_GRACE_S)


# ---------------------------------------------------------------------------------------
# evaluation episodes


class _EpisodeWorker:
    """One TaskEpisode in a Ray actor, built once from the config's YAML."""

    def __init__(self, task: str, config_yaml: str, policy, builder_options: dict):
        from diagrams.episode import TaskEpisode
        from diagrams.scenario import load_yaml
        from diagrams.tasks import TASKS
        config = load_yaml(TASKS[task].config_type, data=config_yaml).validate()
        self.episode = TaskEpisode(task, config, **builder_options)
        self.policy = policy

    def run(self, seed: int) -> dict:
        from diagrams.episode import run_episode
        _one_torch_thread()
        return run_episode(self.episode, self.policy, seed)


def _one_torch_thread() -> None:
    """A torch policy or actor keeps to one thread in a worker (one CPU each); a scripted
    one does not pay torch's import (1-2 s a worker), so torch is set only once imported."""
    torch = sys.modules.get("torch")
    if torch is not None and torch.get_num_threads() != 1:
        torch.set_num_threads(1)


def run_episodes(ray, task: str, config, seeds, workers: int, *, policy=None, desc=None,
                 **builder_options):
    """Run the episodes of ``seeds`` across ``workers`` Ray actors (each at most one CPU);
    return ``(records in seed order, interrupted)``. Seeds go to whichever actor is free;
    Ctrl-C stops the actors and returns the finished records, ``interrupted`` True."""
    import numpy as np
    from pydrake.common.yaml import yaml_dump_typed
    from tqdm import tqdm
    seeds = list(seeds)
    cls = ray.remote(num_cpus=1, max_restarts=0)(_EpisodeWorker)
    text = yaml_dump_typed(config)
    actors = [cls.remote(task, text, policy, builder_options) for _ in range(min(workers, len(seeds)))]
    done_records, pending, queue = {}, {}, list(seeds)
    bar = tqdm(total=len(seeds), desc=desc or task, unit="ep", file=sys.stderr)
    interrupted = False
    try:
        for actor in actors:
            if queue:
                s = queue.pop(0)
                pending[actor.run.remote(s)] = (actor, s)
        while pending:
            done, _ = ray.wait(list(pending), num_returns=1)
            actor, s = pending.pop(done[0])
            done_records[s] = ray.get(done[0])
            bar.update(1)
            bar.set_postfix(success=f"{np.mean([r['success'] for r in done_records.values()]):.2f}")
            if queue:
                s2 = queue.pop(0)
                pending[actor.run.remote(s2)] = (actor, s2)
    except KeyboardInterrupt:
        interrupted = True
    finally:
        bar.close()
        for actor in actors:
            ray.kill(actor)
    return [done_records[s] for s in seeds if s in done_records], interrupted
