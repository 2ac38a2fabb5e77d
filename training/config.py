"""The training configuration: typed dataclasses loaded from YAML.

A ``TrainConfig`` nests the whole task config (``task: PegInHoleConfig``, with
its ``Scenario``), so that whatever the task config says reaches the training
environment, and keeps the TD3 settings (``td3``) and what the gym environment
adds to the task (``env``: reward shaping, driven action components, the
training episodes' end) in their own dataclasses::

    seed: 0
    td3:
      total_steps: 30000
      checkpoint_every: 3000
    env:
      end_depth: 0.015
    task:
      horizon: 24
      hole_xy_error: 0.008
      scenario:
        scene: !PegHoleScene
          friction: 0.3

Fields left out keep their defaults. No postponed annotations here:
``yaml_load_typed`` needs real types.
"""

import copy
import dataclasses
import math
import typing
from dataclasses import dataclass, field

from diagrams.peg_in_hole import PegInHoleConfig


@dataclass
class TD3Config:
    """stable-baselines3 TD3 settings (thesis defaults: batch 128, 40 hidden)."""
    total_steps: int = 30000
    n_envs: int = 2                        # SubprocVecEnv when > 1
    batch_size: int = 128
    hidden: list[int] = field(default_factory=lambda: [40])
    critic_hidden: list[int] = field(default_factory=lambda: [64, 64])
    learning_rate: float = 3e-4
    gamma: float = 0.95
    tau: float = 0.005
    buffer_size: int = 200000
    learning_starts: int = 2000
    action_noise: float = 0.3              # Gaussian sigma of the translation dims
    rotation_noise: float = 0.05           # of the rotation dims: tilts accumulate
    policy_delay: int = 2
    gradient_steps: int = 2                # per vector step of n_envs transitions
    target_policy_noise: float = 0.2
    target_noise_clip: float = 0.5
    checkpoint_every: int = 5000           # steps between checkpoints


@dataclass
class EnvConfig:
    """What the gym environment (diagrams.gym_env.PegInHoleEnv) adds to the task."""
    # Reward shaping: minus this times the mean square residual action. Without
    # it TD3 drove the actor to a constant saturated residual within 3000 steps.
    action_penalty: float = 0.1
    # Which leading components of a_l the learner drives: 2 (dx, dy), 3 (the
    # translation) or 6. The nominal policy never rotates and the hole is
    # vertical: a rotation residual only tilted and jammed the peg in our runs;
    # a height residual learnt to hover over the surface (the nominal presses
    # lightly there), so by default the residual moves the peg horizontally.
    action_dims: int = 2
    # A training episode ends, counted a success, once the peg is this deep in
    # the hole (m; the mixer's inserted_depth leaves the rest to the nominal
    # descent); 0 trains on the full task. Evaluation is always the full task.
    end_depth: float = 0.0
    # Reward shaping (per m): minus this times the peg's horizontal distance
    # from the hole axis (diagrams.gym_env.PegInHoleEnv); 0: the thesis's reward.
    lateral_penalty: float = 0.0
    # The scripted policy the residual sits on (models.residual_actor.BASES):
    # the nominal region policy, or the force-guided search (the residual is
    # added to the search's a_l, task.mixer.residual_scale times it; the task
    # must observe the wrench and the tilt, with history 1, so that the actor
    # runs inside the diagram), or the search's probes (search_probes: the
    # residual's dx, dy move each probe the search chooses, by
    # task.force_search.probe_shift; the task also observes the search's state).
    base: str = "nominal"


@dataclass
class TrainConfig:
    """One training run: its seed (of the model, the environments and their
    episodes), TD3, the environment and the task."""
    seed: int = 0
    td3: TD3Config = field(default_factory=TD3Config)
    env: EnvConfig = field(default_factory=EnvConfig)
    # The thesis's training task: the hole estimate off by up to 8 mm.
    task: PegInHoleConfig = field(default_factory=lambda: PegInHoleConfig(hole_xy_error=0.008))


MAX_SEED = 2**32 - 1
_RANGES = {  # (section, field): (low, high[, "open": low excluded])
    ("", "seed"): (0, MAX_SEED),
    ("td3", "total_steps"): (1, 10**9), ("td3", "n_envs"): (1, 64), ("td3", "batch_size"): (1, 10**6),
    ("td3", "learning_rate"): (0.0, 1.0, "open"), ("td3", "gamma"): (0.0, 1.0),
    ("td3", "tau"): (0.0, 1.0, "open"), ("td3", "buffer_size"): (1, 10**8),
    ("td3", "learning_starts"): (0, 10**9), ("td3", "action_noise"): (0.0, 10.0),
    ("td3", "rotation_noise"): (0.0, 10.0), ("td3", "policy_delay"): (1, 10**6),
    ("td3", "gradient_steps"): (1, 10**6), ("td3", "target_policy_noise"): (0.0, 10.0),
    ("td3", "target_noise_clip"): (0.0, 10.0), ("td3", "checkpoint_every"): (1, 10**9),
    ("env", "action_penalty"): (0.0, 10.0**6), ("env", "end_depth"): (0.0, 1.0),
    ("env", "lateral_penalty"): (0.0, 10.0**6),
}


def check_config(c: TrainConfig) -> TrainConfig:
    """Ranges of every field, then the task's own checks; ValueError naming the field
    (``td3.batch_size = 0 ...``). Returns ``c``."""
    for (section, name), spec in _RANGES.items():
        lo, hi = spec[0], spec[1]
        v = getattr(getattr(c, section) if section else c, name)
        where = f"{section}.{name}" if section else name
        if isinstance(v, bool) or not math.isfinite(v) or v < lo or v > hi or (len(spec) > 2 and v == lo):
            raise ValueError(f"{where} = {v!r} must be in {'(' if len(spec) > 2 else '['}{lo}, {hi}]")
    for name in ("hidden", "critic_hidden"):
        h = getattr(c.td3, name)
        if not h or len(h) > 8 or any(not 1 <= k <= 4096 for k in h):
            raise ValueError(f"td3.{name} = {h!r} must be 1 to 8 layer widths in [1, 4096]")
    if c.td3.batch_size > c.td3.buffer_size:
        raise ValueError(f"td3.batch_size = {c.td3.batch_size} is larger than td3.buffer_size = "
                         f"{c.td3.buffer_size}")
    from models.residual_actor import ACTION_DIMS
    if c.env.action_dims not in ACTION_DIMS:
        raise ValueError(f"env.action_dims = {c.env.action_dims}: choose one of {ACTION_DIMS}")
    from models.residual_actor import BASES
    if c.env.base not in BASES:
        raise ValueError(f"env.base = {c.env.base!r}: choose one of {', '.join(BASES)}")
    o = c.task.observation
    if c.env.base != "nominal" and not (o.wrench and o.tilt and o.history == 1):
        raise ValueError(f"env.base = {c.env.base!r} needs task.observation with wrench and tilt "
                         "true and history 1 (what the search reads; the actor runs inside the "
                         "diagram)")
    if (c.env.base == "search_probes") != bool(o.search):
        raise ValueError("task.observation.search (the search's state) goes with env.base = "
                         "'search_probes', and only with it")
    if c.env.base == "search_probes" and c.env.action_dims != 2:
        raise ValueError("env.base = 'search_probes' moves the probes in x and y: "
                         "env.action_dims must be 2")
    try:
        c.task.validate()
    except (ValueError, KeyError) as e:
        raise ValueError(f"task: {' '.join(str(e).split())}") from None
    if c.env.end_depth > c.task.scene.hole_depth:
        raise ValueError(f"env.end_depth = {c.env.end_depth} is deeper than the hole "
                         f"(task.scenario.scene.hole_depth = {c.task.scene.hole_depth} m)")
    return c


def _check_types(tree, where: str) -> None:
    """The mapping read from YAML has a mapping at its root and, in the plain sections
    (seed, td3, env), only known fields of the right type, so that an error names the
    field (yaml_load_typed's own messages do not for every mistake). The task section is
    left to yaml_load_typed and the task's checks."""
    if not isinstance(tree, dict):
        raise ValueError(f"{where}: expected a mapping of TrainConfig fields "
                         f"(seed, td3, env, task), got {type(tree).__name__}")
    sections = {"td3": TD3Config, "env": EnvConfig}
    for key, value in tree.items():
        if key in sections:
            if not isinstance(value, dict):
                raise ValueError(f"{where}: {key} must be a mapping of {sections[key].__name__} fields")
            types = typing.get_type_hints(sections[key])
            for name, v in value.items():
                if name not in types:
                    raise ValueError(f"{where}: unknown field {key}.{name} "
                                     f"({sections[key].__name__} has {', '.join(types)})")
                _check_value(v, types[name], f"{where}: {key}.{name}")
        elif key == "seed":
            _check_value(value, int, f"{where}: seed")
        elif key != "task":
            raise ValueError(f"{where}: unknown field {key!r} (TrainConfig has seed, td3, env, task)")


def _check_value(v, t, where: str) -> None:
    def number(x, integer):
        return isinstance(x, int if integer else (int, float)) and not isinstance(x, bool)
    if t is int or t is float:
        ok = number(v, t is int)
    elif t is str:
        ok = isinstance(v, str)
    else:  # list[int]
        ok = isinstance(v, list) and all(number(h, True) for h in v)
    if not ok:
        raise ValueError(f"{where} = {v!r} is not of type {getattr(t, '__name__', t)}")


def load_train_config(path=None, data=None) -> TrainConfig:
    """A TrainConfig from a YAML file or string (fields left out keep their defaults),
    checked; ValueError naming the file and the field."""
    from diagrams.scenario import load_yaml
    import yaml
    where = str(path) if path is not None else "YAML"
    from d2a_io.yaml_check import checked_yaml_text
    text = checked_yaml_text(path, data, where)   # regular file, size, depth, duplicate keys

    class _TagTolerant(yaml.SafeLoader):     # the task's tags (!PegHoleScene) read as mappings
        pass
    _TagTolerant.add_multi_constructor("!", lambda loader, suffix, node: (
        loader.construct_mapping(node) if isinstance(node, yaml.MappingNode) else None))
    try:
        tree = yaml.load(text, Loader=_TagTolerant)
    except yaml.YAMLError as e:
        mark = getattr(e, "problem_mark", None)
        at = f" at line {mark.line + 1}, column {mark.column + 1}" if mark is not None else ""
        raise ValueError(f"{where}: not valid YAML{at} ({getattr(e, 'problem', None) or type(e).__name__})") \
            from None
    _check_types({} if tree is None else tree, where)
    c = load_yaml(TrainConfig, path=None if path is None else str(path), data=data)
    try:
        return check_config(c)
    except ValueError as e:
        raise ValueError(f"{path or 'YAML'}: {e}") from None


def dump_train_config(c: TrainConfig) -> str:
    """Every field of ``c`` as YAML (``yaml_load_typed`` reads it back equal)."""
    from pydrake.common.yaml import yaml_dump_typed
    return yaml_dump_typed(c)


def replace(c: TrainConfig, **changes) -> TrainConfig:
    """A deep copy of ``c`` with dotted fields set: ``replace(c, **{"td3.total_steps": 100,
    "task.scenario.scene.friction": 1.0})``. The caller's config is never changed.
    KeyError naming an unknown field."""
    c = copy.deepcopy(c)
    for dotted, value in changes.items():
        *path, last = dotted.split(".")
        obj = c
        for part in path:
            if not dataclasses.is_dataclass(obj) or part not in {f.name for f in dataclasses.fields(obj)}:
                raise KeyError(dotted)
            obj = getattr(obj, part)
        if not dataclasses.is_dataclass(obj) or last not in {f.name for f in dataclasses.fields(obj)}:
            raise KeyError(dotted)
        setattr(obj, last, copy.deepcopy(value))
    return c


def above_hole_start(task: PegInHoleConfig) -> PegInHoleConfig:
    """The task with episodes starting just above plane Pi1 over the estimated hole
    (5 to 15 mm above it, within 10 mm of the hole axis), where the residual acts: an
    episode then spends no steps on the approach. A copy; ``task`` is unchanged."""
    z = task.scene.hole_depth + task.nominal.plane_height
    return dataclasses.replace(task, initial_min=[-0.01, -0.01, z + 0.005],
                               initial_max=[0.01, 0.01, z + 0.015])


def table_start(task: PegInHoleConfig) -> PegInHoleConfig:
    """The task with episodes starting at PegInHoleConfig's default box beside the block."""
    d = PegInHoleConfig()
    return dataclasses.replace(task, initial_min=list(d.initial_min), initial_max=list(d.initial_max))


STARTS = {"table": table_start, "above_hole": above_hole_start}
