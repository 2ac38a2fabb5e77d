"""UEA/UCR archive data sets: the ones shipped with sktime (offline) or ``.ts`` paths."""

from __future__ import annotations

from pathlib import Path

from .schema import DemonstrationError
from .ts_format import read_ts

def sktime_data_dir() -> Path:
    import sktime.datasets

    return Path(sktime.datasets.__file__).parent / "data"


def load_archive(name_or_path):
    """Standard train/test split of a UEA/UCR data set shipped with sktime, or of ``.ts`` paths.

    ``name_or_path`` is a data set name (``GunPoint``) or a path to ``X_TRAIN.ts`` (the
    ``_TEST`` file beside it is used). Returns ``(X_train, y_train, X_test, y_test)``. Refused
    (:class:`DemonstrationError`): missing or non-finite values, unlabelled cases, fewer
    than two training classes, test cases with another number of dimensions.
    """
    p = Path(str(name_or_path))
    if p.suffix == ".ts":
        train = p
        test = Path(str(p).replace("_TRAIN", "_TEST"))
        if test == train or not test.exists():
            raise DemonstrationError("expected NAME_TRAIN.ts with NAME_TEST.ts beside it", file=p)
    else:
        d = sktime_data_dir() / str(name_or_path)
        train, test = d / f"{name_or_path}_TRAIN.ts", d / f"{name_or_path}_TEST.ts"
        if not train.exists():
            avail = sorted(q.parent.name for q in sktime_data_dir().glob("*/*_TRAIN.ts"))
            raise DemonstrationError(f"unknown data set; sktime ships {', '.join(avail)}", file=name_or_path)
    Xtr, ytr, meta = read_ts(train, allow_missing=False)
    Xte, yte, _ = read_ts(test, allow_missing=False)
    if _is_regression(meta):
        raise DemonstrationError("a regression data set (@targetLabel true): its targets are numbers, not "
                                 "classes", file=train)
    for f, y, X in ((train, ytr, Xtr), (test, yte, Xte)):
        if len(y) != len(X):
            raise DemonstrationError("cases without a class label (@classLabel false)", file=f)
    if len(set(ytr.tolist())) < 2:
        raise DemonstrationError(f"the training set has {len(set(ytr.tolist()))} class(es); a classifier needs "
                                 "at least two", file=train)
    if Xtr[0].shape[1] != Xte[0].shape[1]:
        raise DemonstrationError(f"{Xte[0].shape[1]} dimensions, the training set {train.name} has "
                                 f"{Xtr[0].shape[1]}", file=test)
    return Xtr, ytr, Xte, yte


def _is_regression(meta) -> bool:
    flag = lambda key: meta.get(key, "false").split(" ")[0].lower() == "true"  # noqa: E731
    return flag("targetlabel") and not flag("classlabel")


def archive_names() -> list:
    """Every data set (a ``NAME/NAME_TRAIN.ts``) in sktime's bundled data folder."""
    return sorted(q.parent.name for q in sktime_data_dir().glob("*/*_TRAIN.ts"))


def classification_archive_names() -> list:
    """The classification data sets among them (``@classLabel true``; the regression sets,
    ``@targetLabel true``, are left out): ``apps.classify benchmark --dataset all``."""
    out = []
    for name in archive_names():
        meta = {}
        with open(sktime_data_dir() / name / f"{name}_TRAIN.ts", encoding="utf-8", errors="replace") as fh:
            for raw in fh:
                line = raw.strip()
                if line.lower().startswith("@data"):
                    break
                if line.startswith("@"):
                    key, _, rest = line[1:].partition(" ")
                    meta[key.lower()] = rest.strip()
        if meta.get("classlabel", "false").split(" ")[0].lower() == "true":
            out.append(name)
    return out
