"""Sweeps: many training runs of one base config, each in its own run folder.

A :class:`SweepSpec` (YAML, ``pydrake.common.yaml``)::

    seed: 7             # the sweep seed: every trial's seed derives from it
    seeds: 3            # repetitions of every condition
    base:               # a training.config.TrainConfig (fields left out: defaults)
      td3: {total_steps: 5000}
      env: {end_depth: 0.015}
    conditions:         # named sets of overrides (dotted TrainConfig fields)
      big_constant: {task.scenario.scene.friction: 1.0, task.mixer.mode: constant}
      small_decayed: {task.scenario.scene.friction: 0.3, task.mixer.mode: decayed}
    grid:               # and/or every combination of these values
      td3.learning_rate: [0.0003, 0.001]

Trials are every condition (or the base alone) times every grid combination times
``seeds`` repetitions. Override values are numbers or strings; a list field takes a
string in YAML flow form (``td3.hidden: "[64, 64]"``), a flag ``"true"``/``"false"``.

Seeds: repetition ``i`` of every condition and grid point trains with seed
``numpy.random.SeedSequence(sweep_seed).spawn(i + 1)[i].generate_state(1)[0]`` (a
32-bit integer), so conditions are compared on the same seeds, the repetitions'
seeds are statistically independent, and raising ``seeds`` keeps the earlier ones.

The folder of a trial is ``OUT/<condition>/<field=value,...~digest>/seed<i>`` (the parts
that apply; ``digest``: 8 hex digits of the SHA-256 of the exact grid values, so values
that print alike get folders of their own, :func:`condition_digest`); a trial is an idempotent ``training.train`` run folder, so rerunning a sweep
skips the finished trials and resumes the unfinished ones.
"""

import itertools
import math
import typing
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from models import limits

from training.config import MAX_SEED, TrainConfig, check_config, replace

#: An override's value as YAML gives it: a number or a string.
Value = typing.Union[float, str]


@dataclass
class SweepSpec:
    """A base training config, its conditions and grid, and the sweep seed."""
    seed: int = 0
    seeds: int = 1
    base: TrainConfig = field(default_factory=TrainConfig)
    conditions: dict[str, dict[str, Value]] = field(default_factory=dict)
    grid: dict[str, list[Value]] = field(default_factory=dict)


@dataclass
class Trial:
    """One run of a sweep: its name (the folder below the sweep's), repetition and config."""
    name: str
    repetition: int
    config: TrainConfig


def trial_seeds(sweep_seed: int, n: int) -> list[int]:
    """The seeds of repetitions 0 .. n-1 (see the module docstring)."""
    return [int(s.generate_state(1, dtype=np.uint32)[0])
            for s in np.random.SeedSequence(sweep_seed).spawn(n)]


def _coerce(config: TrainConfig, dotted: str, value):
    """``value`` as the type of the field ``dotted`` of ``config``; ValueError naming it."""
    obj = config
    try:
        for part in dotted.split("."):
            if part.startswith("_"):
                raise AttributeError(part)
            obj = getattr(obj, part)
    except AttributeError:
        raise ValueError(f"override {dotted!r}: TrainConfig has no such field") from None
    bad = ValueError(f"override {dotted} = {value!r}: expected a value like {obj!r}")
    if isinstance(obj, bool):
        if value not in ("true", "false"):
            raise bad
        return value == "true"
    if isinstance(obj, int):
        if isinstance(value, str) or not float(value).is_integer():
            raise bad
        return int(value)
    if isinstance(obj, float):
        if isinstance(value, str):
            raise bad
        return float(value)
    if isinstance(obj, str):
        if not isinstance(value, str):
            raise bad
        return value
    if isinstance(obj, list) and isinstance(value, str):
        import yaml
        try:
            parsed = yaml.safe_load(value)
        except yaml.YAMLError:
            raise bad from None
        if not isinstance(parsed, list) or not all(
                isinstance(v, (int, float)) and not isinstance(v, bool) for v in parsed):
            raise bad
        kind = type(obj[0]) if obj else float
        return [kind(v) for v in parsed]
    raise ValueError(f"override {dotted!r}: only number, string, flag and list fields can be swept")


def _label(value) -> str:
    return f"{value:g}" if isinstance(value, float) else str(value).replace("/", "_").replace(" ", "")


def condition_digest(point: dict) -> str:
    """8 hex digits of SHA-256 over the exact values of a grid point (``repr``: every digit
    of a float), so that values that print alike (0.0003 and 0.00030000001 are both
    ``0.0003`` in ``%g``) still get folders of their own, and a folder's name does not
    change between runs (Python's ``hash`` would)."""
    import hashlib
    text = repr(sorted((k, repr(v)) for k, v in point.items()))
    return hashlib.sha256(text.encode()).hexdigest()[:8]


def check_spec(spec: SweepSpec) -> SweepSpec:
    """The sweep seed and counts in range, names usable as folder names; ValueError."""
    if isinstance(spec.seed, bool) or not 0 <= spec.seed <= MAX_SEED:
        raise ValueError(f"seed = {spec.seed!r} must be in [0, {MAX_SEED}]")
    if not 1 <= spec.seeds <= 1000:
        raise ValueError(f"seeds = {spec.seeds!r} must be in [1, 1000]")
    for name in spec.conditions:
        if not name or name in (".", "..") or "/" in name or name.startswith("seed"):
            raise ValueError(f"conditions: {name!r} is not usable as a folder name")
    for dotted, values in spec.grid.items():
        if not values:
            raise ValueError(f"grid.{dotted}: an empty list of values")
        seen = [v for i, v in enumerate(values) if v in values[:i]]
        if seen:
            raise ValueError(f"grid.{dotted}: the value {seen[0]!r} is listed twice (one trial "
                             "folder each; a repeat would train the same trial twice)")
    points = math.prod(len(v) for v in spec.grid.values()) * max(1, len(spec.conditions))
    if points > limits.MAX_GRID_POINTS:
        raise ValueError(f"grid: {points} conditions x grid points, more than {limits.MAX_GRID_POINTS} "
                         "(each trains for minutes to hours)")
    check_config(spec.base)
    return spec


def trials(spec: SweepSpec) -> list[Trial]:
    """Every trial of ``spec``, each config checked (ValueError naming the trial)."""
    check_spec(spec)
    seeds = trial_seeds(spec.seed, spec.seeds)
    conditions = spec.conditions or {"": {}}
    axes = list(spec.grid)
    out = []
    for cname, overrides in conditions.items():
        for combo in itertools.product(*(spec.grid[a] for a in axes)):
            point = dict(overrides)
            point.update(zip(axes, combo))
            changes = {k: _coerce(spec.base, k, v) for k, v in point.items()}
            gridname = ",".join(f"{a}={_label(v)}" for a, v in zip(axes, combo))
            if axes:      # readable values and the digest of the exact ones: unique, stable
                gridname += f"~{condition_digest({a: changes[a] for a in axes})}"
            for i, s in enumerate(seeds):
                name = "/".join(p for p in (cname, gridname, f"seed{i}") if p)
                config = replace(spec.base, **changes, seed=s)
                try:
                    check_config(config)
                except ValueError as e:
                    raise ValueError(f"trial {name}: {e}") from None
                out.append(Trial(name, i, config))
    names = [t.name for t in out]
    if len(set(names)) != len(names):
        twice = next(n for n in names if names.count(n) > 1)
        raise ValueError(f"trial folder {twice!r} would hold two trials")
    return out


def load_spec(path) -> SweepSpec:
    """A SweepSpec from YAML, checked; ValueError naming the file and the field."""
    from diagrams.scenario import load_yaml
    spec = load_yaml(SweepSpec, path=str(path))
    try:
        return check_spec(spec)
    except ValueError as e:
        raise ValueError(f"{path}: {e}") from None


def trial_folders(out, spec_trials) -> list[Path]:
    return [Path(out) / t.name for t in spec_trials]
