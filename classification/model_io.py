"""Our model file format: no pickles, ever.

A model file is an NPZ archive (opened with ``allow_pickle=False``) holding

* ``format`` = ``"demo2assembly-classifier"`` and ``version`` = 1,
* ``meta``: a JSON string - method, constructor parameters, the hyper-parameters that
  cross-validation chose, channel names, classes, seed, library versions, creation time,
* the training data: ``lengths``, ``values`` (concatenated frames), ``labels``,
* ``check``: the model's predictions on its own training set.

Loading re-fits the classifier from that data with the stored parameters and seed (every
classifier here is deterministic given its seed; choices made by cross-validation are
stored and reused, so loading does not search again) and compares its training-set
predictions with ``check``: a mismatch (say, another library version) is reported with a
warning. A file that is not one of ours - a pickle, another NPZ, anything - is refused
with a message saying what it looks like; nothing in it is executed.
"""

from __future__ import annotations

import datetime as _dt
import json
import os
import warnings
import zipfile
from pathlib import Path

import numpy as np

from d2a_io import save_npz
from d2a_io.inputs import InputFileError, check_npz, open_input
from models import limits

from .conversions import to_sktime_panel
from .presets import make_classifier
from .schema import CHANNELS

FORMAT = "demo2assembly-classifier"
VERSION = 1


class ModelFormatError(ValueError):
    """The file is not a model file of ours (or is damaged)."""


def _describe_foreign(head: bytes) -> str:
    if head[:1] == b"\x80" or head[:2] in (b"(d", b"(l", b"}q"):
        return "it looks like a Python pickle, which is never loaded"
    if head.startswith(b"PK"):
        return "it is a zip/NPZ archive without our format marker"
    if head.startswith(b"\x93NUMPY"):
        return "it is a single .npy array"
    if head.startswith(b"\x89HDF"):
        return "it is an HDF5 file"
    if head[:1] in (b"{", b"["):
        return "it looks like JSON"
    return f"it starts with {head[:8]!r}"


def _fitted_overrides(method, clf):
    """Hyper-parameters chosen during fit, as constructor overrides for an exact re-fit."""
    if method == "dtw":
        return {"n_neighbors": int(clf.n_neighbors_)}
    if method == "svm" and clf.best_params_:
        bp = clf.best_params_
        over = {"kernels": (bp["kernel"],), "C_grid": (float(bp["C"]),)}
        if "gamma" in bp:
            over["gamma_grid"] = (bp["gamma"],)
        return over
    return {}


def save_model(path, method, clf, series, labels, *, channels=CHANNELS, seed=0, extra=None) -> Path:
    """Write a fitted classifier ``clf`` (built by ``make_classifier(method, ...)``)."""
    import sklearn
    import sktime

    path = Path(path)
    params = {k: (list(v) if isinstance(v, tuple) else v) for k, v in clf.get_params().items()}
    meta = {
        "format": FORMAT,
        "version": VERSION,
        "method": method,
        "params": params,
        "fitted_overrides": {k: (list(v) if isinstance(v, tuple) else v) for k, v in _fitted_overrides(method, clf).items()},
        "channels": list(channels),
        "classes": [str(c) for c in clf.classes_],
        "seed": int(seed),
        "n_train": len(series),
        "created": _dt.datetime.now(_dt.timezone.utc).isoformat(timespec="seconds"),
        "versions": {"sktime": sktime.__version__, "scikit-learn": sklearn.__version__, "numpy": np.__version__},
    }
    if extra:
        meta.update(extra)
    check = clf.predict(to_sktime_panel(series))
    arrays = dict(
        format=np.array(FORMAT), version=np.array(VERSION), meta=np.array(json.dumps(meta, default=_json_default)),
        lengths=np.array([len(s) for s in series], dtype=np.int64),
        values=np.concatenate(series, axis=0).astype(np.float64),
        labels=np.array([str(v) for v in labels]), check=np.array([str(v) for v in check]),
    )
    path.parent.mkdir(parents=True, exist_ok=True)
    return save_npz(path, arrays)


def _json_default(o):
    if isinstance(o, np.generic):
        return o.item()
    if isinstance(o, np.ndarray):
        return o.tolist()
    return str(o)


def read_meta(path):
    """Open and check a model file; returns (meta, arrays). Raises ModelFormatError."""
    path = Path(path)
    try:
        with open_input(path, "model") as f:       # a regular file within the size limit
            head = f.read(16)
    except InputFileError as e:
        raise ModelFormatError(str(e)) from None
    except OSError as e:
        raise ModelFormatError(f"{path}: cannot read ({e.strerror})") from None
    if not zipfile.is_zipfile(path):
        raise ModelFormatError(f"{path}: not a demo2assembly model file: {_describe_foreign(head)}")
    try:
        check_npz(path, "model", max_values=limits.MAX_DATASET_VALUES)   # headers before loading
    except InputFileError as e:
        raise ModelFormatError(str(e)) from None
    try:
        with np.load(path, allow_pickle=False) as z:
            if "format" not in z.files or str(z["format"]) != FORMAT:
                raise ModelFormatError(f"{path}: not a demo2assembly model file: {_describe_foreign(head)}")
            version = int(z["version"])
            if version != VERSION:
                raise ModelFormatError(f"{path}: model format version {version}; this code reads version {VERSION}")
            meta = json.loads(str(z["meta"]))
            arrays = {k: z[k] for k in ("lengths", "values", "labels", "check")}
    except ModelFormatError:
        raise
    except Exception as e:  # noqa: BLE001 - a damaged or foreign archive
        raise ModelFormatError(f"{path}: damaged or foreign model file ({type(e).__name__}: {e})") from None
    _check_contents(path, meta, arrays)
    return meta, arrays


def _check_contents(path, meta, a):
    """The stored training data is consistent with its metadata (before anything is fitted:
    a channel count that does not match would reach the compiled DTW kernels)."""
    if not isinstance(meta, dict):
        raise ModelFormatError(f"{path}: meta is not a JSON object")
    for key in ("method", "params", "channels", "classes", "seed"):
        if key not in meta:
            raise ModelFormatError(f"{path}: meta has no {key!r}")
    channels = meta["channels"]
    if not isinstance(channels, list) or not channels or not all(isinstance(c, str) for c in channels):
        raise ModelFormatError(f"{path}: meta 'channels' is not a list of channel names")
    if not isinstance(meta["params"], dict) or not isinstance(meta.get("fitted_overrides", {}), dict):
        raise ModelFormatError(f"{path}: meta 'params' is not a JSON object")
    if isinstance(meta["seed"], bool) or not isinstance(meta["seed"], int):
        raise ModelFormatError(f"{path}: meta 'seed' is not an integer")
    for key, lim in limits.MODEL_PARAMS.items():      # sizes that would run for hours
        v = {**meta["params"], **meta.get("fitted_overrides", {})}.get(key)
        if v is not None and not (isinstance(v, int) and not isinstance(v, bool) and lim.lo <= v <= lim.hi):
            raise ModelFormatError(f"{path}: parameter {key} = {v!r} must be an integer in "
                                   f"[{lim.lo:g}, {lim.hi:g}] ({lim.why})")
    values, lengths, labels, check = a["values"], a["lengths"], a["labels"], a["check"]
    if values.ndim != 2 or values.dtype.kind != "f" or values.shape[1] != len(channels):
        raise ModelFormatError(f"{path}: training values have shape {values.shape}, expected "
                               f"(frames, {len(channels)}) for its {len(channels)} channels")
    if not np.isfinite(values).all():
        raise ModelFormatError(f"{path}: training values contain NaN or infinite numbers")
    if lengths.ndim != 1 or lengths.dtype.kind not in "iu" or len(lengths) < 2 or (lengths < 1).any() or \
            int(lengths.sum()) != values.shape[0] or labels.shape != lengths.shape or check.shape != lengths.shape:
        raise ModelFormatError(f"{path}: inconsistent array sizes")
    if len(set(labels.astype(str).tolist())) < 2:
        raise ModelFormatError(f"{path}: the training data has fewer than two classes")


def check_demonstration_channels(path) -> dict:
    """The model file at ``path`` was trained on the 34 demonstration channels (a model of
    other series cannot classify a demonstration); ModelFormatError otherwise. Returns its meta."""
    from .schema import CHANNELS
    meta, _ = read_meta(path)
    if meta["channels"] != list(CHANNELS):
        raise ModelFormatError(f"{path}: trained on {len(meta['channels'])} channels "
                               f"({', '.join(meta['channels'][:3])}, ...), demonstrations have the "
                               f"{len(CHANNELS)} channels {CHANNELS[0]}, ..., {CHANNELS[-1]}")
    return meta


def describe(path) -> str:
    meta, _ = read_meta(path)
    return (f"{FORMAT} v{meta['version']}: method {meta['method']}, classes {meta['classes']}, "
            f"{meta['n_train']} training demonstrations, {len(meta['channels'])} channels, seed {meta['seed']}, "
            f"created {meta['created']}")


def load_model(path):
    """Re-fit the stored classifier; returns (classifier, meta)."""
    meta, a = read_meta(path)
    lengths = a["lengths"]
    series = np.split(a["values"], np.cumsum(lengths)[:-1])
    params = dict(meta["params"])
    params.update(meta.get("fitted_overrides", {}))
    for k, v in list(params.items()):
        if isinstance(v, list):
            params[k] = tuple(v)
    method = meta["method"]
    try:
        base = make_classifier(method, random_state=meta["seed"])
    except ValueError as e:
        raise ModelFormatError(f"{path}: {e}") from None
    valid = set(base.get_params())
    clf = base.set_params(**{k: v for k, v in params.items() if k in valid})
    labels = a["labels"].astype(str)
    try:
        clf.fit(to_sktime_panel(series), labels)
    except (ValueError, TypeError) as e:  # stored parameters the classifier refuses
        raise ModelFormatError(f"{path}: the stored parameters do not fit the {method} classifier ({e})") from None
    check = clf.predict(to_sktime_panel(series)).astype(str)
    if not np.array_equal(check, a["check"].astype(str)):
        warnings.warn(f"{path}: the re-fitted model predicts {int((check != a['check']).sum())} training "
                      "demonstrations differently from when it was saved (library versions differ?)")
    return clf, meta


def cache_dir() -> Path:
    """Where default models live: $D2A_CACHE_DIR, else <repo>/.cache/classification."""
    env = os.environ.get("D2A_CACHE_DIR")
    if env:
        return Path(env)
    return Path(__file__).resolve().parents[1] / ".cache" / "classification"


def default_model_path(method="minirocket", seed=0) -> Path:
    return cache_dir() / f"default-{method}-seed{seed}.npz"


def default_model(method="minirocket", seed=0, progress=print):
    """The default model, trained at first use on the seeded synthetic data set and cached."""
    path = default_model_path(method, seed)
    if path.exists():
        return load_model(path)
    from .synthesize import clean, synthesize_dataset

    if progress:
        progress(f"training the default {method} model on the synthetic data set (seed {seed}); "
                 f"cached at {path}")
    ds = clean(synthesize_dataset(seed=seed))
    clf = make_classifier(method, random_state=seed)
    labels = np.array([str(v) for v in ds.labels])
    clf.fit(to_sktime_panel(ds.series), labels)
    save_model(path, method, clf, ds.series, labels, seed=seed, extra={"data": f"synthetic seed {seed}"})
    return load_model(path)
