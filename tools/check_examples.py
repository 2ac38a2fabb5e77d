"""Check the example commands the documentation gives: README.md and every app's ``--help``.

An example is a line ``python -m apps.NAME ...`` in a README code block or inline code, or
in the text ``--help`` prints (a module docstring used as the description, an epilogue),
backslash continuations joined, trailing ``# comments`` dropped. Templates (``DEMO.csv``,
``[--task NAME]``, ``evaluate|train``, ``SPEC.yaml``: a placeholder in capitals, brackets
or alternatives) are parsed with their placeholders as given but not run.

* :func:`parse_check` parses an example with its app's own parser and stops there (the
  app's ``main`` is called with ``ArgumentParser.parse_args`` wrapped so that it returns
  control right after parsing): a flag that no longer exists, a value its ``type=``
  refuses, a missing positional are found in milliseconds. ``tests/test_examples.py``
  runs this over every example (CI).
* ``python tools/check_examples.py --run [--timeout S]`` runs every example that is not a
  template in a scratch folder (``models/`` and ``docs/`` linked in; outputs land there),
  each with a timeout, and prints one line per example: ``ok`` (exit 0), ``running`` (still
  working at the timeout: it started, which is what a long training example does),
  ``FAILED rc=N`` with the last line of stderr.
"""

from __future__ import annotations

import argparse
import contextlib
import importlib
import io
import os
import re
import shlex
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
if str(ROOT) not in sys.path:
    sys.path.insert(0, str(ROOT))

#: Apps whose --help is read for examples (every module under apps/ with a main).
SKIP_MODULES = {"__init__", "common", "step_profile"}
_CMD = re.compile(r"python -m apps\.([a-z_]+)((?:[^`#\n\\]|\\\n)*)")


class _Parsed(Exception):
    def __init__(self, namespace=None, parser=None):
        self.namespace, self.parser = namespace, parser


def _clean(text: str) -> str:
    return " ".join(text.replace("\\\n", " ").split())


def examples_in(text: str, source: str) -> list[tuple[str, str]]:
    """(source, command) of every ``python -m apps.X ...`` in ``text``."""
    out = []
    joined = re.sub(r"\\\s*\n\s*", " ", text)          # continuations
    for m in _CMD.finditer(joined):
        cmd = _clean(f"python -m apps.{m.group(1)}{m.group(2)}")
        if m.group(1) == "NAME" or not m.group(1).islower():
            continue
        out.append((source, cmd))
    return out


def readme_examples() -> list[tuple[str, str]]:
    return examples_in((ROOT / "README.md").read_text(), "README.md")


#: Input files the examples name that a user brings (a recording, a track): not run.
PLACEHOLDER_FILES = {"rec.mp4", "mocap.csv", "set_up.yaml", "demo.csv", "video.mp4", "video.mkv"}


def is_template(cmd: str) -> bool:
    """A command with placeholders: DEMO.csv, NAME, [--task NAME], a|b alternatives, ``...``,
    or one of :data:`PLACEHOLDER_FILES` as an input."""
    words = shlex.split(cmd)[3:]
    if any(w in PLACEHOLDER_FILES for w in words):
        return True
    return any("[" in w or "]" in w or "|" in w or "..." in w or re.fullmatch(r"[A-Z][A-Z_0-9]*(\.\w+)?", w)
               or re.match(r"[A-Z]{2,}[A-Z_]*\.\w+$", w) for w in words)


@contextlib.contextmanager
def _stop_after_parsing(capture_parser: bool = False):
    real = argparse.ArgumentParser.parse_args

    def parse_args(self, args=None, namespace=None):
        if capture_parser:
            raise _Parsed(parser=self)
        return_ns = real(self, args, namespace)
        raise _Parsed(return_ns)
    argparse.ArgumentParser.parse_args = parse_args
    try:
        yield
    finally:
        argparse.ArgumentParser.parse_args = real


def concrete(cmd: str) -> str:
    """A template made parseable: optional ``[...]`` groups dropped, the first of ``a|b``."""
    cmd = re.sub(r"\s*\[[^\]]*\]", "", cmd)
    return " ".join(w.split("|")[0] for w in cmd.split())


def parse_check(cmd: str) -> str | None:
    """None when the app's parser accepts ``cmd`` (a template: :func:`concrete`); else the
    reason (its error line)."""
    alternatives = [w for w in shlex.split(cmd) if "|" in w]
    if alternatives:      # a listing (``classify evaluate|train|...``): each one's --help
        head = cmd.split(alternatives[0])[0]
        for alt in alternatives[0].split("|"):
            reason = parse_check(f"{head}{alt} --help")
            if reason:
                return reason
        return None
    words = shlex.split(concrete(cmd))
    if words[:2] != ["python", "-m"] or not words[2].startswith("apps."):
        return f"not a 'python -m apps.NAME' command: {cmd}"
    try:
        module = importlib.import_module(words[2])
    except ImportError as e:
        return f"{words[2]}: {e}"
    err = io.StringIO()
    with _stop_after_parsing(), contextlib.redirect_stderr(err), contextlib.redirect_stdout(io.StringIO()):
        try:
            rc = module.main(words[3:])
        except _Parsed:
            return None
        except SystemExit as e:
            rc = e.code
    if rc == 0:           # --help
        return None
    lines = [ln for ln in err.getvalue().splitlines() if ln.strip()]
    return f"exit {rc}: {lines[-1] if lines else 'no parse (main returned before parsing)'}"


def _parsers_of(module) -> list:
    """The app's parser and its sub-parsers (main([]) is stopped at parsing)."""
    with _stop_after_parsing(capture_parser=True), contextlib.redirect_stderr(io.StringIO()), \
            contextlib.redirect_stdout(io.StringIO()):
        try:
            module.main([])
        except _Parsed as p:
            parser = p.parser
        except SystemExit:
            return []
        else:
            return []
    found = [parser]
    for action in parser._actions:
        if isinstance(action, argparse._SubParsersAction):
            found += list(dict.fromkeys(action.choices.values()))
    return found


def help_examples() -> list[tuple[str, str]]:
    """Examples in every app's --help text (description and epilogue), sub-commands too."""
    out = []
    for path in sorted((ROOT / "apps").glob("*.py")):
        if path.stem in SKIP_MODULES:
            continue
        module = importlib.import_module(f"apps.{path.stem}")
        if not hasattr(module, "main"):
            continue
        for parser in _parsers_of(module):     # the text as written (format_help wraps lines)
            text = "\n".join(t for t in (parser.description, parser.epilog) if t)
            out += examples_in(text, f"{parser.prog} --help")
    return out


def all_examples() -> list[tuple[str, str]]:
    seen, out = set(), []
    for src, cmd in readme_examples() + help_examples():
        if cmd not in seen:
            seen.add(cmd)
            out.append((src, cmd))
    return out


def run_example(cmd: str, cwd: Path, timeout_s: float) -> tuple[str, str]:
    env = {**os.environ, "PYTHONPATH": str(ROOT), "MPLBACKEND": "Agg"}
    t0 = time.monotonic()
    p = subprocess.Popen([sys.executable] + shlex.split(cmd)[1:], cwd=cwd, env=env,
                         stdin=subprocess.DEVNULL, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True,
                         start_new_session=True)
    try:
        _, err = p.communicate(timeout=timeout_s)
    except subprocess.TimeoutExpired:
        os.killpg(p.pid, 15)
        with contextlib.suppress(subprocess.TimeoutExpired):
            p.communicate(timeout=30)
        if p.poll() is None:
            os.killpg(p.pid, 9)
            p.communicate()
        return "running", f"still working after {timeout_s:g} s"
    last = [ln for ln in err.splitlines() if ln.strip()]
    if p.returncode == 0:
        return "ok", f"{time.monotonic() - t0:.1f} s"
    return f"FAILED rc={p.returncode}", last[-1][:200] if last else ""


def main(argv=None) -> int:
    p = argparse.ArgumentParser(prog="python tools/check_examples.py", description=__doc__.split("\n\n")[0])
    p.add_argument("--run", action="store_true", help="run the examples that are not templates")
    p.add_argument("--timeout", type=float, default=60.0, help="seconds per example when running (default 60)")
    p.add_argument("--only", nargs="+", help="examples whose command contains one of these")
    args = p.parse_args(argv)
    examples = [(s, c) for s, c in all_examples() if not args.only or any(t in c for t in args.only)]
    bad = 0
    for src, cmd in examples:
        reason = parse_check(cmd)
        if reason:
            bad += 1
            print(f"PARSE FAILED  {cmd}  ({src}): {reason}")
    print(f"{len(examples)} examples parsed, {bad} refused by their app's parser")
    if not args.run:
        return 1 if bad else 0
    with tempfile.TemporaryDirectory(prefix="d2a-examples-") as tmp:
        for name in ("models", "docs"):
            os.symlink(ROOT / name, Path(tmp) / name)
        counts: dict = {}
        for src, cmd in examples:
            if is_template(cmd):
                outcome, note = "template", "placeholders, not run"
            else:
                outcome, note = run_example(cmd, Path(tmp), args.timeout)
            counts[outcome.split()[0]] = counts.get(outcome.split()[0], 0) + 1
            print(f"{outcome:>16s}  {cmd}  [{src}] {note}", flush=True)
        print(", ".join(f"{k}: {v}" for k, v in sorted(counts.items())))
    return 1 if bad or counts.get("FAILED") else 0


if __name__ == "__main__":
    sys.exit(main())
