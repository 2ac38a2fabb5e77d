"""Shared command-line plumbing for the apps: one convention for all of them.

The convention (every app follows it; adopt it in a new app with the pieces below):

* **Parsing.** Build the parser with :class:`ArgumentParser` (an ``argparse.ArgumentParser``
  whose errors are one line, ``error: argument --flag: ...``, exit status 2) and give
  numbers a checked ``type=``: :func:`positive_int`, :func:`nonnegative_int`,
  :func:`seed`, :func:`probability` (in [0, 1]), :func:`finite_float`,
  :func:`positive_float`, :func:`float_in` ``(lo, hi, unit=...)`` and :func:`length_m`
  ``(lo, hi)`` (metres, finite, in a sane range). Values a ``type=`` cannot judge alone
  (a YAML file, two flags together) raise :class:`UsageError` naming the flag or file;
  :func:`checked` turns a builder's own ``ValueError`` into one, before any work.
* **Outputs before work.** Check every output path first with :func:`prepare_output`
  ``(path, flag=..., suffixes=(".json",))`` (``kind="dir"`` for folders): not a folder
  where a file is wanted, the suffix right, missing parent folders creatable (they are
  created when the file is written) or refused naming the flag, the place writable
  (probed with a real file). Inputs with :func:`input_file`.
* **Writing.** :func:`write_json` (atomic, strict JSON: NaN and infinities become null
  with a reason under ``"null_reasons"``), :func:`save_figure`, :func:`save_replay`:
  all through :mod:`d2a_io`, the project's one atomic writer (temporary file in the same
  folder, the user's umask, ``os.replace``; nothing left behind on failure).
* **Errors and exit status.** Wrap ``main`` with :func:`run_main`: 0 success; 2 bad
  input (:class:`UsageError`, ``ValueError``, a file that cannot be read or written),
  reported as one line ``error: ...`` on stderr; 130 on Ctrl-C. Anything else is a bug
  and keeps its traceback.
* **Ctrl-C.** Where an app collects episodes or results, collect them in a
  :class:`ResultsWriter`: on Ctrl-C it writes what finished, marked
  ``"interrupted": true``, and :func:`run_main` exits 130.
* **Meshcat.** :func:`start_meshcat` resolves ``--host`` first (:func:`resolve_host`,
  a few seconds at most) and refuses an unresolvable name with exit 2.

Exit codes: :data:`EXIT_OK`, :data:`EXIT_USAGE`, :data:`EXIT_INTERRUPTED`.

Adopting it, e.g. in an episode runner::

    from apps.common import (ArgumentParser, ResultsWriter, UsageError, length_m, positive_int,
                             prepare_output, run_main, seed)

    def main_impl(argv=None):
        p = ArgumentParser(prog="python -m apps.insert", description=__doc__)
        p.add_argument("--episodes", type=positive_int, default=20)
        p.add_argument("--seed", type=seed, default=0)
        p.add_argument("--hole-xy-error", type=length_m(0.0, 0.05), default=0.0, help="m")
        p.add_argument("--json")
        p.add_argument("--record")
        args = p.parse_args(argv)
        json_path = prepare_output(args.json, "--json", suffixes=(".json",))
        prepare_output(args.record, "--record", suffixes=(".html",))
        ...   # everything else checked here too (policy names, files): raise UsageError
        with ResultsWriter(json_path, summarize=summary_of_episodes, seed=args.seed) as results:
            for i in range(args.episodes):
                results.add(run_one_episode(args.seed + i))
        return 0

    def main(argv=None) -> int:
        return run_main(main_impl, argv)

Each app declares its bad inputs beside its parser: a module-level tuple ``BAD_INPUTS`` of
:class:`BadInput` (helpers :func:`bad_numbers`, :func:`bad_outputs`), one or more for every
option of its ``build_parser()``. ``tests/fuzz_apps.py`` holds the harness that runs them
against the convention (its input files, the runner, the classification of outcomes);
``tests/test_fuzz_apps.py`` fails for an app or an option without one.
"""

from __future__ import annotations

import argparse
import dataclasses
import io
import math
import os
import socket
import sys
import tempfile
import threading
from pathlib import Path

from d2a_io import InputFileError, check_input_file, dumps_json, write_bytes, write_text

EXIT_OK = 0
EXIT_USAGE = 2
EXIT_INTERRUPTED = 130
EXIT_TERMINATED = 143       # 128 + SIGTERM, as a shell reports a process ended by it


class Terminated(KeyboardInterrupt):
    """SIGTERM, raised in the main thread by :func:`run_main`'s handler: a
    KeyboardInterrupt, so that everything that keeps finished work on Ctrl-C (the
    results writer, training's checkpoint) keeps it on SIGTERM too."""


class UsageError(Exception):
    """Bad input from the user: reported plainly, exit status 2."""


# ---------------------------------------------------------------------------------------
# parsing


class ArgumentParser(argparse.ArgumentParser):
    """``argparse.ArgumentParser`` whose usage errors are one line and exit 2.

    ``--help`` is unchanged (exit 0). Sub-parsers made with ``add_subparsers`` are of
    this class too.
    """

    def error(self, message):
        self.exit(EXIT_USAGE, f"error: {_one_line(message)} (see {self.prog} --help)\n")


def _number(text, kind):
    try:
        v = kind(text)
    except (TypeError, ValueError):
        raise argparse.ArgumentTypeError(f"{text!r} is not {'an integer' if kind is int else 'a number'}") from None
    if kind is float and not math.isfinite(v):
        raise argparse.ArgumentTypeError(f"{text!r} is not a finite number")
    return v


def positive_int(text) -> int:
    """An integer >= 1."""
    v = _number(text, int)
    if v < 1:
        raise argparse.ArgumentTypeError(f"{v} must be >= 1")
    return v


def nonnegative_int(text) -> int:
    """An integer >= 0."""
    v = _number(text, int)
    if v < 0:
        raise argparse.ArgumentTypeError(f"{v} must be >= 0")
    return v


def seed(text) -> int:
    """A random seed: an integer in [0, 2**32 - 1] (numpy's and SB3's range)."""
    v = _number(text, int)
    if not 0 <= v <= 2**32 - 1:
        raise argparse.ArgumentTypeError(f"seed {v} must be in [0, 2**32 - 1]")
    return v


def finite_float(text) -> float:
    """Any finite number (no nan, inf)."""
    return _number(text, float)


def positive_float(text) -> float:
    """A finite number > 0."""
    v = _number(text, float)
    if v <= 0:
        raise argparse.ArgumentTypeError(f"{v:g} must be > 0")
    return v


def probability(text) -> float:
    """A finite number in [0, 1]."""
    v = _number(text, float)
    if not 0.0 <= v <= 1.0:
        raise argparse.ArgumentTypeError(f"{v:g} is not a probability in [0, 1]")
    return v


def float_in(lo: float, hi: float, unit: str = ""):
    """``type=`` for a finite number in [lo, hi] (``unit`` only names it in messages)."""
    u = f" {unit}" if unit else ""

    def parse(text) -> float:
        v = _number(text, float)
        if not lo <= v <= hi:
            raise argparse.ArgumentTypeError(f"{v:g}{u} is outside [{lo:g}, {hi:g}]{u}")
        return v

    parse.__name__ = f"number in [{lo:g}, {hi:g}]{u}"
    return parse


def int_in(lo: int, hi: int):
    """``type=`` for an integer in [lo, hi]."""

    def parse(text) -> int:
        v = _number(text, int)
        if not lo <= v <= hi:
            raise argparse.ArgumentTypeError(f"{v} is outside [{lo}, {hi}]")
        return v

    parse.__name__ = f"integer in [{lo}, {hi}]"
    return parse


def length_m(lo: float = 0.0, hi: float = 1.0):
    """``type=`` for a length in metres, finite, in [lo, hi] (default [0, 1] m)."""
    return float_in(lo, hi, "m")


# ---------------------------------------------------------------------------------------
# bad inputs, declared by each app beside its parser (tests/fuzz_apps.py runs them)


@dataclasses.dataclass(frozen=True)
class BadInput:
    """One command line an app must refuse: exit status 2, one line ``error: ...`` on
    stderr that names ``culprit`` (case-insensitive), nothing written. In ``argv``,
    ``{in}`` is the folder of the harness's input files (tests/fuzz_apps.make_inputs)
    and ``{out}`` the case's own folder. ``subprocess``: run in a child process (a
    regression could crash the interpreter); ``needs_video``: it opens a video (the
    [video] extra); ``forbidden``: text that must not appear in the message."""
    argv: tuple
    culprit: str
    what: str
    subprocess: bool = False
    needs_video: bool = False
    forbidden: str = ""


def bad_numbers(base, flag: str, values) -> list:
    """``base`` with ``flag`` given each of ``values``, each refused naming the flag."""
    return [BadInput((*base, flag, v), flag, f"{flag} {v}") for v in values]


def bad_outputs(base, flag: str, suffix: str, culprit: str | None = None) -> list:
    """The output ``flag`` pointed at four places that cannot take it: under a file, a
    folder, /proc, a wrong suffix."""
    c = culprit or flag
    return [BadInput((*base, flag, "{in}/afile/x" + suffix), c, f"{flag} under a file"),
            BadInput((*base, flag, "{in}/adir"), c, f"{flag} is a folder"),
            BadInput((*base, flag, "/proc/d2a/x" + suffix), c, f"{flag} in /proc"),
            BadInput((*base, flag, "{out}/x.wrongsuffix"), c, f"{flag} with a wrong suffix")]


# ---------------------------------------------------------------------------------------
# inputs and outputs, checked before any work


def checked(flag: str, fn, *args, **kwargs):
    """``fn(*args, **kwargs)``, with a ValueError (or KeyError) it raises reported as a
    UsageError naming ``flag``: for values only the code that uses them can judge, checked
    before any work (``checked("--preset", peg_hole_preset, args.preset)``)."""
    try:
        return fn(*args, **kwargs)
    except KeyError as e:
        raise UsageError(f"{flag}: unknown {e.args[0]!r}" if e.args else f"{flag}: unknown value") from None
    except ValueError as e:
        raise UsageError(f"{flag}: {_one_line(e)}") from None


def input_file(path, flag: str, suffixes=None, kind: str | None = None) -> Path:
    """An existing, readable regular file within the size limit of its ``kind``
    (``d2a_io.inputs.MAX_BYTES``; default: ``"yaml"`` for YAML suffixes, else ``"data"``);
    a FIFO or a device is refused at once. UsageError naming ``flag`` otherwise."""
    p = Path(path)
    if kind is None:
        kind = "yaml" if suffixes and set(suffixes) <= {".yaml", ".yml"} else "data"
    if p.exists() and not p.is_dir() and suffixes and p.suffix.lower() not in suffixes:
        raise UsageError(f"{flag} {path}: expected a {'/'.join(suffixes)} file")
    try:
        check_input_file(p, kind, flag)
    except InputFileError as e:
        raise UsageError(str(e)) from None
    if suffixes and p.suffix.lower() not in suffixes:
        raise UsageError(f"{flag} {path}: expected a {'/'.join(suffixes)} file")
    return p


def prepare_output(path, flag: str = "--out", *, suffixes=None, kind: str = "file", create: bool = True,
                   must_be_empty: bool = False):
    """Check an output location before any work; return it as a Path (None stays None).

    ``kind="file"``: ``path`` must not be a folder, must have one of ``suffixes`` (e.g.
    ``(".json",)``) when given, and an existing file must be writable. ``kind="dir"``:
    ``path`` must be a folder or not exist (``must_be_empty``: or be empty). Missing
    folders on the way are allowed when ``create`` (the nearest existing one must be a
    writable folder; the writers create the rest when they write, so a run refused
    later leaves nothing behind), else refused. Raises :class:`UsageError` naming
    ``flag``.
    """
    if path is None:
        return None
    p = Path(path)
    if str(path) == "" or p.name in ("", ".", ".."):
        raise UsageError(f"{flag} {str(path)!r}: not a usable {'folder' if kind == 'dir' else 'file'} name")
    if kind == "file":
        if p.is_dir():
            raise UsageError(f"{flag} {path}: is a folder, expected a file name")
        if suffixes and p.suffix.lower() not in tuple(s.lower() for s in suffixes):
            raise UsageError(f"{flag} {path}: expected a file name ending in {' or '.join(suffixes)}")
        if p.exists() and not os.access(p, os.W_OK):
            raise UsageError(f"{flag} {path}: exists and is not writable")
        folder = p.parent
    elif kind == "dir":
        if p.exists() and not p.is_dir():
            raise UsageError(f"{flag} {path}: exists and is not a folder")
        if must_be_empty and p.is_dir() and any(p.iterdir()):
            raise UsageError(f"{flag} {path}: exists and is not empty")
        folder = p
    else:
        raise ValueError(f"prepare_output kind {kind!r}: use 'file' or 'dir'")
    probe = folder
    while not probe.exists():
        if probe.is_symlink():
            raise UsageError(f"{flag} {path}: {probe} is a broken link")
        probe = probe.parent
    if not probe.is_dir():
        raise UsageError(f"{flag} {path}: {probe} is not a folder")
    _probe_writable(probe, flag, path)
    if probe != folder and not create:
        raise UsageError(f"{flag} {path}: folder {folder} does not exist")
    return p


def _probe_writable(folder: Path, flag, path) -> None:
    """Create and remove a file in ``folder``: the only honest test (permission bits say
    nothing for root, read-only mounts or /proc)."""
    try:
        fd, tmp = tempfile.mkstemp(dir=folder, prefix=".d2a-probe-")
    except OSError as e:
        raise UsageError(f"{flag} {path}: cannot write in {folder} ({e.strerror})") from None
    os.close(fd)
    os.unlink(tmp)


def write_json(path, data) -> None:
    """Write strict JSON atomically (nothing half-written on failure, the user's umask;
    NaN and infinities become null, listed under ``"null_reasons"``)."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    write_text(path, dumps_json(data))


def is_interrupt(exc) -> bool:
    """A Ctrl-C: a KeyboardInterrupt, or an ImportError raised from one (a
    Ctrl-C that lands while a compiled module, e.g. a lazily imported part of
    pydrake, initialises: pybind11 re-raises it as "initialization failed")."""
    seen = set()
    while exc is not None and id(exc) not in seen:
        if isinstance(exc, KeyboardInterrupt):
            return True
        if not isinstance(exc, ImportError):
            return False
        seen.add(id(exc))
        exc = exc.__cause__ or exc.__context__
    return False


class ResultsWriter:
    """Collect an app's records; write them, finished or interrupted, as one JSON file.

    ::

        out = prepare_output(args.json, "--json", suffixes=(".json",))
        with ResultsWriter(out, command="...", seed=args.seed) as results:
            for i in range(n):
                results.add(run_one(i))
            results.summary.update(success_rate=...)   # written with the records
        # on Ctrl-C: JSON with the records done so far and "interrupted": true, then
        # KeyboardInterrupt goes on to run_main, which exits 130

    The file holds ``meta`` (the keyword arguments), ``summary``, the records (under
    ``records_key``, default ``"records"``), ``"n_records"`` and ``"interrupted"``. ``path=None``: nothing is written.
    ``summarize(records) -> dict``, when given, computes ``summary`` entries on writing
    (also for an interrupted run, over the records done so far).
    """

    def __init__(self, path, summarize=None, records_key="records", **meta):
        self.path = None if path is None else Path(path)
        self.records_key = records_key
        self.meta = meta
        self.records: list = []
        self.summary: dict = {}
        self.summarize = summarize
        self.written = None

    def add(self, record):
        self.records.append(record)
        return record

    def data(self, interrupted=False) -> dict:
        summary = dict(self.summary)
        if self.summarize is not None and self.records:
            summary.update(self.summarize(self.records))
        return {**self.meta, **summary, "interrupted": bool(interrupted), "n_records": len(self.records),
                self.records_key: self.records}

    def write(self, interrupted=False):
        if self.path is not None:
            write_json(self.path, self.data(interrupted))
            self.written = self.path
        return self.path

    def __enter__(self):
        return self

    def __exit__(self, exc_type, exc, tb):
        if exc_type is None:
            self.write(False)
        elif is_interrupt(exc):
            self.write(True)
            if self.path is not None:
                print(f"interrupted: {len(self.records)} finished record(s) written to {self.path}",
                      file=sys.stderr)
        return False


# ---------------------------------------------------------------------------------------
# running an app


def _one_line(text) -> str:
    return " ".join(str(text).split())


def run_main(fn, argv=None) -> int:
    """Run ``fn(argv)`` under the convention: 0 / its return value, 2 on bad input (one line
    ``error: ...`` on stderr), 130 on Ctrl-C, 143 on SIGTERM (the finished records
    written, marked interrupted, as on Ctrl-C). argparse's exits (``--help``: 0, usage
    errors: 2) become return values, so ``main(argv)`` can be called in-process."""
    previous = _install_sigterm()
    _RUN["terminated"] = False
    _RUN["active"] = True
    _RUN["deferred"] = []
    try:
        rc = fn(argv) or 0
        if _RUN["deferred"]:        # a replay that could not be written, after the JSON was
            for e in _RUN["deferred"]:
                print(f"error: {e.filename}: {_one_line(e.strerror or e)}", file=sys.stderr)
            return EXIT_USAGE
        if rc == EXIT_INTERRUPTED and _RUN["terminated"]:
            rc = EXIT_TERMINATED    # the app kept its finished records and stopped, on SIGTERM
            print("terminated (SIGTERM)", file=sys.stderr)
        return rc
    except Terminated:
        print("terminated (SIGTERM): finished records written, marked interrupted", file=sys.stderr)
        return EXIT_TERMINATED
    except SystemExit as e:
        if e.code is None or isinstance(e.code, int):
            return int(e.code or 0)
        print(f"error: {_one_line(e.code)}", file=sys.stderr)
        return EXIT_USAGE
    except KeyboardInterrupt:
        if _RUN["terminated"]:
            print("terminated (SIGTERM)", file=sys.stderr)
            return EXIT_TERMINATED
        print("interrupted (Ctrl-C)", file=sys.stderr)
        return EXIT_INTERRUPTED
    except ImportError as e:
        if not is_interrupt(e):
            raise
        if _is_terminated(e):
            print("terminated (SIGTERM)", file=sys.stderr)
            return EXIT_TERMINATED
        print("interrupted (Ctrl-C)", file=sys.stderr)
        return EXIT_INTERRUPTED
    except (UsageError, ValueError) as e:  # ValueError: invalid configuration values
        print(f"error: {_one_line(e)}", file=sys.stderr)
        return EXIT_USAGE
    except OSError as e:  # a file that cannot be read or written
        where = f"{e.filename}: " if getattr(e, "filename", None) else ""
        print(f"error: {where}{_one_line(e.strerror or e)}", file=sys.stderr)
        return EXIT_USAGE
    finally:
        _RUN["active"] = False
        _restore_sigterm(previous)
        _forget_handled_interrupt()


#: run_main's state: whether an app runs under it, whether SIGTERM came, replays whose
#: write failed (reported after the app returned, so that its JSON was attempted first).
_RUN: dict = {"active": False, "terminated": False, "deferred": []}


def _raise_terminated(signum, frame):
    _RUN["terminated"] = True
    raise Terminated()


def _install_sigterm():
    """SIGTERM raises :class:`Terminated` while an app runs (main thread only: a signal
    handler cannot be set elsewhere); returns the handler to restore."""
    import signal
    if threading.current_thread() is not threading.main_thread():
        return None
    return signal.signal(signal.SIGTERM, _raise_terminated)


def _restore_sigterm(previous) -> None:
    import signal
    if previous is not None and threading.current_thread() is threading.main_thread():
        signal.signal(signal.SIGTERM, previous)


def _forget_handled_interrupt() -> None:
    """Clear CPython's record of an unhandled Ctrl-C, once run_main has handled it.

    A KeyboardInterrupt that leaves code run by ``exec`` of a *string* (scipy's lazy
    ``array_api_compat`` import does that) sets the interpreter's "unhandled
    KeyboardInterrupt" flag even when the exception is caught further up; the
    interpreter then ends the process by SIGINT (status -2) instead of the 130 returned.
    Every successful ``exec`` of a string resets the flag, so one empty one does."""
    exec("", {})


def _is_terminated(exc) -> bool:
    seen = set()
    while exc is not None and id(exc) not in seen:
        if isinstance(exc, Terminated):
            return True
        seen.add(id(exc))
        exc = exc.__cause__ or exc.__context__
    return False


# ---------------------------------------------------------------------------------------
# Meshcat, figures, replays


def resolve_host(host: str, timeout_s: float = 3.0) -> str:
    """Check that ``host`` resolves (``socket.getaddrinfo``) within ``timeout_s`` seconds;
    UsageError naming ``--host`` otherwise."""
    result: dict = {}

    def lookup():
        try:
            result["ok"] = socket.getaddrinfo(host, None)
        except (OSError, UnicodeError) as e:
            result["error"] = e

    t = threading.Thread(target=lookup, daemon=True)
    t.start()
    t.join(timeout_s)
    if t.is_alive():
        raise UsageError(f"--host {host}: name lookup took more than {timeout_s:g} s")
    if "error" in result:
        e = result["error"]
        raise UsageError(f"--host {host}: cannot resolve ({getattr(e, 'strerror', None) or e})")
    return host


def start_meshcat(host: str = "localhost"):
    resolve_host(host)
    from pydrake.geometry import Meshcat, MeshcatParams
    params = MeshcatParams()
    params.host = host
    meshcat = Meshcat(params)
    print(f"Meshcat: {meshcat.web_url()}", flush=True)
    return meshcat


def serve_until_interrupted(meshcat) -> None:
    """With a terminal, keep serving until Ctrl-C; without one, return."""
    if not sys.stdin.isatty():
        return
    print("Serving Meshcat; press Ctrl-C to exit.", flush=True)
    try:
        import time
        while True:
            time.sleep(1.0)
    except KeyboardInterrupt:
        pass


def save_figure(fig, path) -> None:
    """Write a matplotlib figure atomically (format from the suffix)."""
    fig.tight_layout()
    buf = io.BytesIO()
    fig.savefig(buf, dpi=120, format=Path(path).suffix.lstrip(".").lower() or "png")
    Path(path).parent.mkdir(parents=True, exist_ok=True)
    write_bytes(path, buf.getvalue())
    print(f"plot written to {path}")


def save_replay(visualizer, meshcat, path) -> None:
    """Stop the Meshcat recording and write it as a static HTML replay (atomically)."""
    visualizer.StopRecording()
    visualizer.PublishRecording()
    try:
        Path(path).parent.mkdir(parents=True, exist_ok=True)
        write_text(path, meshcat.StaticHtml())
    except OSError as e:
        if not _RUN["active"]:
            raise
        # a full disk: the (small) JSON of the finished records is still attempted; the
        # error is reported, naming this file, when the app returns (exit 2)
        _RUN["deferred"].append(e if e.filename else OSError(e.errno, e.strerror, str(path)))
        return
    print(f"replay written to {path}")


def add_workers_argument(p):
    """--workers N: episodes in parallel on a local Ray instance (apps.run_task, apps.insert)."""
    p.add_argument("--workers", type=int_in(1, 1024), default=1,
                   help="episodes in parallel on a local Ray instance of N CPUs (needs the [ray] "
                        "extra; default 1: serial, in this process); the same records, in seed order")


def check_workers(args) -> None:
    """--workers N > 1 needs Ray (the optional extra) and no Meshcat; checked before any work."""
    if args.workers > 1:
        if getattr(args, "meshcat", False) or getattr(args, "record", None):
            raise UsageError("--workers > 1 runs episodes in other processes: no --meshcat or --record")
        from training.parallel import require_ray
        require_ray("--workers")


# ---------------------------------------------------------------------------------------
# a recording's flags (apps.extract, and apps.reproduce's --video)


def add_video_arguments(p, *, video_positional: bool, calibration_flag: str = "--camera-calibration"):
    """The recording's flags, shared with apps.reproduce (``--video`` there)."""
    from classification.schema import DEFAULT_MAX_GAP
    from frontend.video.calibration import EXAMPLE_CALIBRATION
    if video_positional:
        p.add_argument("video", metavar="VIDEO", nargs="?",
                       help="the colour video (any file OpenCV reads); or --camera")
    else:
        p.add_argument("--video", metavar="VIDEO", help="a colour video of the demonstration instead of DEMO "
                       "(with --object-track; needs the [video] extra)")
    p.add_argument("--object-track", metavar="MOCAP.csv",
                   help="the object's motion-capture track (t, obj_x..obj_qz; s, m, table frame)")
    p.add_argument(calibration_flag, dest="camera_calibration", metavar="FILE.yaml",
                   help="the camera's calibration: intrinsics, pose in the table frame, clock offset "
                        f"(default: {EXAMPLE_CALIBRATION.relative_to(EXAMPLE_CALIBRATION.parents[2])})")
    p.add_argument("--timestamps", metavar="FILE",
                   help="one timestamp per frame (s, one per line) instead of the container's")
    p.add_argument("--depth", metavar="FOLDER",
                   help="depth images aligned to the colour frames (16-bit PNG/TIFF, one per frame)")
    p.add_argument("--max-gap", type=nonnegative_int, default=DEFAULT_MAX_GAP, metavar="FRAMES",
                   help=f"longest run of frames without a hand that is filled (default {DEFAULT_MAX_GAP})")


def add_offset_arguments(p):
    """The clock offset's flags (--estimate-offset and its options), shared by apps.extract and
    apps.reproduce --video; read back with :func:`offset_request`."""
    from frontend.video.clock import MIN_CORRELATION
    p.add_argument("--estimate-offset", action="store_true",
                   help="estimate the clock offset from the wrist's and the object's velocities instead of the "
                        "calibration's clock_offset (refused when they do not correlate)")
    p.add_argument("--max-offset", type=positive_float, metavar="S",
                   help="with --estimate-offset: search offsets within S seconds of 0 (default: every offset "
                        "with 2 s of overlap)")
    p.add_argument("--min-correlation", type=probability, default=MIN_CORRELATION, metavar="R",
                   help="with --estimate-offset: the least correlation (the concordance of the wrist's and the "
                        f"object's velocities while the object moves) accepted (default {MIN_CORRELATION:g})")


def offset_request(args) -> tuple[bool, dict]:
    """``(estimate_offset, offset_options)`` for :func:`run_extraction` from the flags of
    :func:`add_offset_arguments`; UsageError for an option without --estimate-offset."""
    from frontend.video.clock import MIN_CORRELATION
    if (args.max_offset is not None or args.min_correlation != MIN_CORRELATION) and not args.estimate_offset:
        raise UsageError("--max-offset/--min-correlation: only with --estimate-offset")
    return args.estimate_offset, dict(max_offset_s=args.max_offset, min_correlation=args.min_correlation)


def check_video_inputs(args, video, calibration_flag: str = "--camera-calibration", video_flag: str = "VIDEO"):
    """Everything about the recording that can be refused before any frame is processed:
    the calibration, the track, the sidecar and depth paths, the extra, the video itself.
    Returns ``(inputs, track, calibration)``; UsageError naming the flag or file."""
    from pathlib import Path

    from classification.schema import DemonstrationError
    from frontend.video import MissingExtra, require_extra
    from frontend.video.align import read_object_track
    from frontend.video.calibration import EXAMPLE_CALIBRATION, load_video_calibration
    if not args.object_track:
        raise UsageError(f"--object-track: the object's motion-capture track is needed with {video_flag}")
    camera = getattr(args, "camera", None)
    if camera is None:
        input_file(video, video_flag, kind="video")
    elif args.timestamps or args.depth is not None:
        raise UsageError(f"--camera: a live camera is read without {'--timestamps' if args.timestamps else '--depth'} "
                         "(record to files for those)")
    path = args.camera_calibration or EXAMPLE_CALIBRATION
    input_file(path, calibration_flag, suffixes=(".yaml", ".yml"))
    try:
        calibration = load_video_calibration(path)
    except ValueError as e:
        raise UsageError(f"{calibration_flag} {e}" if str(path) in str(e) else f"{calibration_flag} {path}: {e}") from None
    input_file(args.object_track, "--object-track", suffixes=(".csv",), kind="track")
    try:
        track = read_object_track(args.object_track)
    except DemonstrationError as e:
        raise UsageError(f"--object-track {e}") from None
    if args.timestamps:
        input_file(args.timestamps, "--timestamps", kind="track")
    if args.depth is not None:
        d = Path(args.depth)
        if not d.is_dir():
            raise UsageError(f"--depth {args.depth}: {'no such folder' if not d.exists() else 'not a folder'}")
    try:
        require_extra()
    except MissingExtra as e:
        raise UsageError(str(e)) from None
    from frontend.video.extract import open_inputs, open_stream
    try:
        if camera is not None:
            inputs = open_stream(int(camera) if camera.isdigit() else camera, calibration,
                                 max_frames=getattr(args, "frames", None))
        else:
            inputs = open_inputs(video, calibration, timestamps=args.timestamps, depth=args.depth,
                                 max_frames=getattr(args, "frames", None))
    except ValueError as e:   # the message names the video, the timestamps or the depth image
        raise UsageError(str(e)) from None
    return inputs, track, calibration


def run_extraction(inputs, track, calibration, max_gap, quiet=False, estimate_offset=False, offset_options=None):
    """The extraction with a progress bar over the frames (stderr) unless ``quiet``."""
    from frontend.video.extract import extract
    progress = None
    if not quiet:
        from tqdm import tqdm
        progress = lambda **kw: tqdm(desc="frames", unit="frame", **{"file": sys.stderr, **kw})  # noqa: E731
    try:
        return extract(inputs, track, calibration, max_gap=max_gap, progress=progress,
                       estimate_offset=estimate_offset, offset_options=offset_options)
    finally:
        inputs.release()


def describe(extraction, video) -> str:
    s = extraction.summary()
    text = (f"{video}: {s['frames']} frames, hand found in {s['frames_with_hand']} "
            f"({100 * s['detection_share']:.1f} %), {s['frame_ms_mean']:.1f} ms per frame; "
            f"{s['frames_in_demonstration']} frames ({s['duration_s']:.2f} s) in the demonstration")
    e = s.get("clock_offset_estimate")
    if e:
        text += (f"\nclock offset estimated: {e['offset_s']:.4f} s (t_track = t_video + offset; wrist and object "
                 f"velocities correlate with r = {e['correlation']:.2f}, margin {e['margin']:.2f} over the next "
                 f"peak, {e['overlap_s']:.1f} s overlap)")
    return text


# ---------------------------------------------------------------------------------------
# the hardware station's flags (apps.run_task, apps.reproduce, apps.lab_check)

#: Exit status when the safety gate stopped the commands (stale status, a
#: refused message, a limit or the workspace box).
EXIT_SAFETY_STOP = 4


def add_hardware_arguments(p, tasks: bool = True) -> None:
    if tasks:
        p.add_argument("--hardware", action="store_true",
                       help="run on the hardware station over Drake's Panda LCM protocol "
                            "(with the default --lcm-url memq:// against the simulated driver "
                            "in this process)")
    p.add_argument("--lcm-url", metavar="URL", default=None,
                   help="LCM URL of the driver (default: the scenario's, memq://: this "
                        "process only; the lab: e.g. udpm://239.255.76.67:7667?ttl=0)")
    p.add_argument("--dry-run", action="store_true",
                   help="read the status and print what would be commanded; publish nothing")


def hardware_scenario(scenario, args, allow_network: bool = False):
    """The scenario with ``hardware`` set from the flags: memq:// gives the
    rehearsal in this process; another URL a driver elsewhere (only where
    ``allow_network``). UsageError before any work on a bad combination."""
    if getattr(args, "dry_run", False) and not getattr(args, "hardware", True):
        raise UsageError("--dry-run: only with --hardware")
    if args.lcm_url is not None and not getattr(args, "hardware", True):
        raise UsageError("--lcm-url: only with --hardware")
    hw = scenario.hardware
    url = args.lcm_url if args.lcm_url is not None else hw.lcm_url
    if not (url.startswith("memq://") or url.startswith("udpm://") or url.startswith("tcpq://")):
        raise UsageError(f"--lcm-url {url}: not an LCM URL (memq://, udpm://HOST:PORT?ttl=N)")
    if url == "memq://":
        station = "rehearsal"
    elif allow_network:
        station, hw = "lcm", dataclasses.replace(hw, clock="wall")
    else:
        raise UsageError(f"--lcm-url {url}: a task reads the simulation's truth (object poses, "
                         "contact) to reset and to judge success, which a driver in another "
                         "process does not send; rehearse a task with memq:// and take the "
                         "lab steps with apps.lab_check (README: From simulation to the lab)")
    hw = dataclasses.replace(hw, station=station, lcm_url=url, dry_run=bool(args.dry_run))
    return dataclasses.replace(scenario, hardware=hw).validate()


def report_safety_stop(stop) -> int:
    """The one-line error and the exit status of a safety stop."""
    print(f"error: {stop}", file=sys.stderr)
    return EXIT_SAFETY_STOP
