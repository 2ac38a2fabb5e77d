"""``train(config, out_dir)``: one TD3 run of the residual policy, in an idempotent run folder.

A run folder holds

* ``config.yaml``: the run's whole :class:`~training.config.TrainConfig` (every field);
* ``checkpoints/``: networks, optimizers, replay buffer and counters every
  ``td3.checkpoint_every`` steps, on Ctrl-C and at the end, in the data-only format of
  :mod:`training.checkpoint`; the actor at each of those steps as ``policy_<steps>.pt``;
* ``progress.csv``: one row per finished training episode (:data:`PROGRESS_HEADER`);
* ``policy.pt``: the final actor in the project's weight format (``models.residual_actor``);
* ``result.json``: steps done, whether the run finished, episodes and their recent
  success rate, wall time of the last session.

Calling ``train`` again on the same folder with the same config returns the finished
run's result without training (a larger ``td3.total_steps`` continues it), and resumes
an unfinished one from its checkpoint; a folder holding another config is refused, and so
is a checkpoint trained with another config than config.yaml's (an edited config.yaml),
naming the field. Every file is read and checked before any environment or model is built.

Resume is exact where the checkpoint falls between episodes: a run of N steps and one of
N/2 steps continued to N write the same ``policy.pt`` bit for bit when an episode of every
environment ended at step N/2 (the checkpoint holds every generator, and
:mod:`training.resumable_env` replays the draw of the episode under way). A checkpoint
taken mid-episode (Ctrl-C, ``checkpoint_every``) resumes with that episode started again
from its beginning, with the same draw; from there on the run is not the uninterrupted
one (docs/testing.md).
"""

import csv
import functools
import json
import sys
import time
from pathlib import Path

import numpy as np

from d2a_io import check_run_folder, write_json, write_text
from training import checkpoint
from training.config import TrainConfig, check_config, dump_train_config, load_train_config, replace

PROGRESS_HEADER = "timesteps,episode_return,episode_steps,success,mean_lambda,wall_s"
CONFIG = "config.yaml"
RESULT = "result.json"
POLICY = "policy.pt"
PROGRESS = "progress.csv"


class RunFolderError(ValueError):
    """A run folder that is not ours, holds another config, or is damaged."""


# ---------------------------------------------------------------------------------------
# the environment and the model


def make_env(config: TrainConfig, rank: int):
    """The training environment of worker ``rank``: ``PegInHoleEnv`` built from the whole
    task config (``config.task``) and ``config.env``; the only place the env is built, so
    that whatever the task config says reaches it. Its episodes are seeded from
    ``config.seed * 1000 + rank``; each reset is recorded for an exact resume
    (:class:`training.resumable_env.ResumableReset`)."""
    import torch
    torch.set_num_threads(1)
    from stable_baselines3.common.monitor import Monitor
    from diagrams.gym_env import PegInHoleEnv
    e = config.env
    from training.resumable_env import ResumableReset
    env = ResumableReset(Monitor(PegInHoleEnv(config.task, action_penalty=e.action_penalty,
                                              action_dims=e.action_dims, end_depth=e.end_depth,
                                              lateral_penalty=e.lateral_penalty,
                                              base=e.base)))
    env.reset(seed=config.seed * 1000 + rank)      # seeds the env's generator
    return env


def _make_env_from_yaml(text: str, rank: int):
    return make_env(load_train_config(data=text), rank)


def make_vec_env(config: TrainConfig):
    """``td3.n_envs`` environments: in subprocesses (spawned) when more than one, which
    receive the config as its YAML (Drake's config structs do not pickle)."""
    from stable_baselines3.common.vec_env import DummyVecEnv, SubprocVecEnv
    if config.td3.n_envs > 1:
        text = dump_train_config(config)
        env = SubprocVecEnv([functools.partial(_make_env_from_yaml, text, i)
                             for i in range(config.td3.n_envs)], start_method="spawn")
    else:
        env = DummyVecEnv([functools.partial(make_env, config, 0)])
    env.seed(config.seed * 1000)
    return env


def _features_extractor(observation):
    """The actor's and critics' input: the task's observation (``task.observation``:
    its kind and stacked history) normalised as the exported actor does."""
    from stable_baselines3.common.torch_layers import BaseFeaturesExtractor
    from models.residual_actor import ObservationNormalizer, observation_normalization
    offset, scale = observation_normalization(observation.wrench, observation.tilt,
                                              observation.search)

    class NormalizedObservation(BaseFeaturesExtractor):
        def __init__(self, observation_space):
            super().__init__(observation_space, observation.stacked_size)
            self.normalize = ObservationNormalizer(observation.history, offset, scale)

        def forward(self, x):
            return self.normalize(x)
    return NormalizedObservation


def make_model(config: TrainConfig, env):
    """TD3 with the actor's last layer zeroed: the residual starts at exactly zero."""
    import torch
    from stable_baselines3 import TD3
    from stable_baselines3.common.noise import NormalActionNoise
    t, dims = config.td3, config.env.action_dims
    model = TD3("MlpPolicy", env, learning_rate=t.learning_rate, buffer_size=t.buffer_size,
                learning_starts=t.learning_starts, batch_size=t.batch_size, tau=t.tau,
                gamma=t.gamma, train_freq=1, gradient_steps=t.gradient_steps,
                action_noise=NormalActionNoise(np.zeros(dims), np.array(
                    ([t.action_noise] * 3 + [t.rotation_noise] * 3)[:dims])),
                policy_delay=t.policy_delay, target_policy_noise=t.target_policy_noise,
                target_noise_clip=t.target_noise_clip, seed=config.seed, device="cpu",
                policy_kwargs=dict(net_arch=dict(pi=list(t.hidden), qf=list(t.critic_hidden)),
                                   features_extractor_class=_features_extractor(
                                       config.task.observation)))
    from stable_baselines3.common.logger import Logger
    model.set_logger(Logger(folder=None, output_formats=[]))   # SB3's default makes a folder in /tmp
    with torch.no_grad():       # the residual starts at exactly zero (Silver et al.)
        for actor in (model.actor, model.actor_target):
            actor.mu[-2].weight.zero_()
            actor.mu[-2].bias.zero_()
    return model


def export_actor(model, config: TrainConfig):
    """The model's actor in the project's weight format; draws nothing from torch's
    generator (the new layers' initialisation runs on a fork of it), so that exporting
    at a checkpoint leaves training as it was."""
    import torch
    from models.residual_actor import ResidualActor, observation_normalization
    o = config.task.observation
    offset, scale = observation_normalization(o.wrench, o.tilt, o.search)
    scale_of_a_r = (config.task.force_search.probe_shift if config.env.base == "search_probes"
                    else config.task.mixer.residual_scale)
    with torch.random.fork_rng(devices=[]):
        actor = ResidualActor(config.td3.hidden, o.history, config.env.action_dims,
                              obs_offset=offset, obs_scale=scale, wrench=o.wrench, tilt=o.tilt,
                              base=config.env.base, residual_scale=scale_of_a_r,
                              search=o.search)
    actor.mu.load_state_dict(model.actor.mu.state_dict())
    return actor.eval()


def save_checkpoint(model, out: Path, config: TrainConfig):
    """Networks, optimizers, replay buffer, counters and generators (data only:
    training.checkpoint) with the run's record (its config, the draw of each env's episode
    under way), and the actor at this step in the project's weight format
    (policy_<steps>.pt, for checkpoint selection)."""
    from models.residual_actor import save_actor
    ck = out / "checkpoints"
    ck.mkdir(parents=True, exist_ok=True)
    save_actor(export_actor(model, config), ck / f"policy_{int(model.num_timesteps):06d}.pt")
    checkpoint.save(model, ck, run={"config": dump_train_config(config),
                                    "envs": model.get_env().env_method("reset_record")})


def make_progress_callback(out: Path, config: TrainConfig, start_wall: float, progress: bool):
    """tqdm bar (when ``progress``), per-episode CSV rows and periodic checkpoints (an SB3
    callback; built here so that importing this module does not import SB3)."""
    from stable_baselines3.common.callbacks import BaseCallback

    class _Callback(BaseCallback):
        def __init__(self):
            super().__init__()
            self.csv_path = out / PROGRESS
            self.lams = [[] for _ in range(config.td3.n_envs)]

        def _on_training_start(self):
            from tqdm import tqdm
            self.bar = tqdm(total=config.td3.total_steps, initial=self.num_timesteps,
                            unit="step", desc="TD3", file=sys.stderr, disable=not progress)
            new = not self.csv_path.exists()
            self.csv_file = open(self.csv_path, "a", newline="")
            self.writer = csv.writer(self.csv_file)
            if new:
                self.writer.writerow(PROGRESS_HEADER.split(","))

        def _on_step(self):
            self.bar.update(self.training_env.num_envs)
            for i, info in enumerate(self.locals["infos"]):
                self.lams[i].append(info.get("lam", np.nan))
                if "episode" in info:
                    self.writer.writerow([self.num_timesteps, info["episode"]["r"],
                                          info["episode"]["l"], int(info.get("success", False)),
                                          float(np.nanmean(self.lams[i])),
                                          time.perf_counter() - start_wall])
                    self.csv_file.flush()
                    self.lams[i] = []
            if self.num_timesteps % config.td3.checkpoint_every < self.training_env.num_envs:
                save_checkpoint(self.model, out, config)
            return True

        def _on_training_end(self):
            self.bar.close()
            self.csv_file.close()

    return _Callback()


# ---------------------------------------------------------------------------------------
# the run folder


def check_progress(out: Path) -> None:
    """progress.csv, if there, is ours: text with our header and a step count starting
    every row (training appends to it, a resume trims it)."""
    path = out / PROGRESS
    if not path.exists():
        return
    try:
        lines = path.read_text(encoding="utf-8").splitlines()
    except (UnicodeDecodeError, OSError) as e:
        raise RunFolderError(f"{path}: not a readable progress file ({type(e).__name__})") from None
    if not lines or lines[0].strip() != PROGRESS_HEADER:
        raise RunFolderError(f"{path}: header is not {PROGRESS_HEADER!r}")
    for i, line in enumerate(lines[1:], start=2):
        if not line.split(",", 1)[0].isdigit():
            raise RunFolderError(f"{path}: line {i} does not start with a step count")


def read_run_config(out) -> TrainConfig:
    """The config.yaml of a run folder, checked (RunFolderError naming the file)."""
    path = Path(out) / CONFIG
    if not path.is_file():
        raise RunFolderError(f"{path}: missing, not a run folder")
    try:
        return load_train_config(path)
    except ValueError as e:
        raise RunFolderError(" ".join(str(e).split())) from None


def read_result(out):
    """The run's result.json, or None where there is none yet (RunFolderError if damaged)."""
    path = Path(out) / RESULT
    if not path.is_file():
        return None
    try:
        data = json.loads(path.read_text(encoding="utf-8"))
    except (UnicodeDecodeError, json.JSONDecodeError) as e:
        raise RunFolderError(f"{path}: not JSON ({type(e).__name__})") from None
    if not isinstance(data, dict) or not isinstance(data.get("num_timesteps"), int) \
            or not isinstance(data.get("finished"), bool):
        raise RunFolderError(f"{path}: not a run result (num_timesteps, finished)")
    return data


def run_status(out, config: TrainConfig | None = None) -> str:
    """``"new"`` (nothing there), ``"finished"`` (result.json says so for at least
    ``config``'s total steps) or ``"started"``; RunFolderError for a folder that is not
    ours or holds another config than ``config``."""
    out = Path(out)
    if not out.exists() or (out.is_dir() and not any(out.iterdir())):
        return "new"
    if not out.is_dir():
        raise RunFolderError(f"{out}: not a folder")
    if not (out / CONFIG).exists():
        raise RunFolderError(f"{out / CONFIG}: missing, {out} is not a run folder of this version")
    stored = read_run_config(out)
    if config is not None:
        _same_run(stored, config, out)
    total = (config or stored).td3.total_steps
    result = read_result(out)
    if result is not None and result["finished"] and result["num_timesteps"] >= total \
            and (out / POLICY).is_file():
        return "finished"
    return "started"


def _same_run(stored: TrainConfig, config: TrainConfig, out: Path) -> None:
    """Refuse a folder that holds another config (only td3.total_steps may differ)."""
    def lines(c):
        return dump_train_config(replace(c, **{"td3.total_steps": 1})).splitlines()
    a, b = lines(stored), lines(config)
    if a != b:
        diff = next((f"{x.strip()!r} there, {y.strip()!r} here" for x, y in zip(a, b) if x != y),
                    "another number of fields")
        raise RunFolderError(f"{out / CONFIG}: this run folder holds another config ({diff}); "
                             "use another folder")


def _fields(text: str):
    """A dumped config as nested dicts (a YAML tag kept as the key ``!``)."""
    import yaml

    class _Tags(yaml.SafeLoader):
        pass

    def tagged(loader, suffix, node):
        return dict(loader.construct_mapping(node, deep=True), **{"!": suffix})
    _Tags.add_multi_constructor("!", tagged)
    return yaml.load(text, Loader=_Tags)


def _first_difference(a, b, where: str = ""):
    """The dotted name of the first field where ``a`` and ``b`` differ, with both values,
    or None where they are equal."""
    if isinstance(a, dict) and isinstance(b, dict):
        for key in list(a) + [k for k in b if k not in a]:
            name = f"{where}.{key}" if where else str(key)
            if key not in a or key not in b:
                return name, a.get(key), b.get(key)
            found = _first_difference(a[key], b[key], name)
            if found:
                return found
        return None
    return None if a == b else (where or "the config", a, b)


def check_provenance(state: dict, config: TrainConfig, out: Path) -> list:
    """The checkpoint's run record (``state["run"]``, :func:`save_checkpoint`) is of this
    config: refuse a checkpoint trained with another one (config.yaml edited after it was
    written), naming the field (only td3.total_steps may differ). Returns the envs' reset
    records, checked."""
    from training.resumable_env import ResumeRecordError, check_record
    path = out / "checkpoints" / checkpoint.STATE
    run = state.get("run")
    if not isinstance(run, dict) or not isinstance(run.get("config"), str) \
            or not isinstance(run.get("envs"), list):
        raise RunFolderError(f"{path}: no record of the run's config and episodes")
    try:
        trained = load_train_config(data=run["config"])
    except ValueError as e:
        raise RunFolderError(f"{path}: its config does not load ({' '.join(str(e).split())[:200]})") from None
    found = _first_difference(_fields(dump_train_config(replace(trained, **{"td3.total_steps": 1}))),
                              _fields(dump_train_config(replace(config, **{"td3.total_steps": 1}))))
    if found:
        name, then, now = found
        raise RunFolderError(f"{path}: the checkpoint was trained with {name} = {then!r}, "
                             f"{out / CONFIG} says {now!r} (edited after the run started?): "
                             "resuming would continue the old run under the new name; "
                             "restore the field or use another folder")
    if len(run["envs"]) != config.td3.n_envs:
        raise RunFolderError(f"{path}: {len(run['envs'])} env records, the run has "
                             f"{config.td3.n_envs} envs")
    try:
        return [check_record(r) for r in run["envs"]]
    except ResumeRecordError as e:
        raise RunFolderError(f"{path}: {e}") from None


def _trim_progress(out: Path, upto: int) -> None:
    """Keep progress.csv's episodes up to the checkpoint being resumed (``upto`` steps; 0:
    none): a session killed without a checkpoint (SIGKILL, a lost node) logged episodes
    that the resumed run trains again."""
    path = out / PROGRESS
    if not path.is_file():
        return
    lines = path.read_text(encoding="utf-8").splitlines(keepends=True)
    keep = lines[:1] + [line for line in lines[1:] if int(line.split(",", 1)[0]) <= upto]
    if len(keep) != len(lines):
        write_text(path, "".join(keep))


def _episodes(out: Path):
    path = out / PROGRESS
    if not path.is_file():
        return 0, None
    with open(path, encoding="utf-8") as f:
        rows = list(csv.DictReader(f))
    last = [int(r["success"]) for r in rows[-100:]]
    return len(rows), (float(np.mean(last)) if last else None)


def train(config: TrainConfig, out_dir, *, progress: bool = True) -> dict:
    """Train (or resume, or skip) the run of ``config`` in ``out_dir``; return its result
    (also written to ``result.json``; ``"skipped": true`` when it had already finished).

    Deterministic in ``config`` (``config.seed`` seeds the model, the environments and
    their episodes). Everything in the folder is read and checked first (RunFolderError /
    checkpoint.CheckpointError, both ValueError). On KeyboardInterrupt (Ctrl-C, or a Ray
    task cancelled) the run checkpoints, writes result.json unfinished and re-raises."""
    config = check_config(replace(config))
    out = Path(out_dir)
    check_run_folder(out)     # no link in the run folder points out of it (d2a_io.inputs)
    status = run_status(out, config)
    if status == "finished":
        return dict(read_result(out), skipped=True)
    loaded = None
    if status == "started":
        check_progress(out)
        if checkpoint.exists(out / "checkpoints") or any(
                (out / "checkpoints" / name).exists() for name in checkpoint.LEGACY):
            loaded = checkpoint.load(out / "checkpoints")
            env_records = check_provenance(loaded[0], config, out)
    import torch
    torch.set_num_threads(1)     # measured: 2 threads made each TD3 update 10x slower here
    env = make_vec_env(config)
    model = make_model(config, env)
    if loaded is not None:
        try:
            checkpoint.restore(model, out / "checkpoints", loaded)
        except checkpoint.CheckpointError:
            env.close()
            raise
        for i, record in enumerate(env_records):     # the episodes under way, drawn again
            env.env_method("resume_from", record, indices=[i])
    out.mkdir(parents=True, exist_ok=True)
    _trim_progress(out, model.num_timesteps if loaded is not None else 0)
    write_text(out / CONFIG, dump_train_config(config))
    wall0 = time.perf_counter()
    remaining = config.td3.total_steps - model.num_timesteps
    interrupted = False
    try:
        if remaining > 0:
            model.learn(remaining, callback=make_progress_callback(out, config, wall0, progress),
                        reset_num_timesteps=loaded is None)
    except KeyboardInterrupt:
        interrupted = True
    finally:
        save_checkpoint(model, out, config)
        env.close()
    if not interrupted:
        from models.residual_actor import save_actor
        save_actor(export_actor(model, config), out / POLICY)
    episodes, recent = _episodes(out)
    result = dict(num_timesteps=int(model.num_timesteps), total_steps=config.td3.total_steps,
                  finished=not interrupted, interrupted=interrupted, seed=config.seed,
                  episodes=episodes, success_rate_last_100_episodes=recent,
                  wall_s_this_session=time.perf_counter() - wall0)
    write_json(out / RESULT, result)
    if interrupted:
        raise KeyboardInterrupt
    return dict(result, skipped=False)
