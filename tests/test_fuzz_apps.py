"""The fuzz harness (tests/fuzz_apps.py) in the test suite: every bad input of every app
we own is refused with exit status 2, one line naming the culprit, and nothing written.
Each app declares its bad inputs beside its parser (``BAD_INPUTS``): every app has
them, and every option of its parser has at least one, so a new flag comes with its own.

About 710 inputs in about a minute: validation rejects them before any work (a case still
running after the harness's watchdog counts as accepted nonsense).
"""

import argparse
import importlib
import os
from pathlib import Path

import pytest

import fuzz_apps
from apps.common import BadInput

CASES = fuzz_apps.cases()
NO_VIDEO = pytest.mark.skip(reason="opens a video: the [video] extra (OpenCV, MediaPipe) cannot be imported")
PARAMS = [pytest.param(c, marks=NO_VIDEO) if c.needs_video and not fuzz_apps.have_video_extra() else c
          for c in CASES]


@pytest.fixture(scope="module")
def inputs(tmp_path_factory):
    return fuzz_apps.make_inputs(tmp_path_factory.mktemp("fuzz") / "in")


@pytest.fixture(autouse=True)
def _cache(tmp_path, monkeypatch):
    monkeypatch.setenv("D2A_CACHE_DIR", str(tmp_path / "cache"))  # no default model trained in the repo


def test_every_app_has_cases():
    apps = {c.app for c in CASES}
    assert apps >= {"classify", "bench_dtw", "train_residual", "experiments", "step_response",
                    "track_trajectory", "show_scene", "bench_sim", "extract"}
    assert len(CASES) >= 561 and len({c.id() for c in CASES}) >= 400   # 561 before they moved


def _options(parser, subcommand=()):
    """(subcommand path, action) for every action of ``parser`` (and of its
    sub-parsers) with option strings."""
    for action in parser._actions:
        if isinstance(action, argparse._SubParsersAction):
            for name, sub in action.choices.items():
                yield from _options(sub, subcommand + (name,))
        elif action.option_strings:
            yield subcommand, action


#: Actions whose option takes no value: no bad value exists (--help, pure flags).
FLAGS = (argparse._HelpAction, argparse._StoreTrueAction, argparse._StoreFalseAction,
         argparse._StoreConstAction, argparse._CountAction, argparse._VersionAction)


def test_every_app_declares_its_bad_inputs_beside_its_parser():
    """Every module under apps/ with a ``main`` builds its parser in ``build_parser()``
    and declares a non-empty tuple ``BAD_INPUTS`` of apps.common.BadInput."""
    apps = fuzz_apps.app_modules()
    assert len(apps) >= 22 and "run_task" in apps and "common" not in apps
    for app in apps:
        module = importlib.import_module(f"apps.{app}")
        assert callable(getattr(module, "build_parser", None)), f"apps.{app}: no build_parser()"
        bad = getattr(module, "BAD_INPUTS", None)
        assert isinstance(bad, tuple) and bad, f"apps.{app}: no BAD_INPUTS"
        assert all(isinstance(b, BadInput) for b in bad), app


def _names(argv, option) -> bool:
    return any(a in option.option_strings or a.split("=")[0] in option.option_strings
               for a in argv)


def test_every_option_of_every_parser_has_a_bad_input():
    """Each option that takes a value (every argparse action with option strings but
    --help and pure flags), of each sub-command, appears in at least one of its app's
    bad inputs (with that sub-command)."""
    missing = []
    for app in fuzz_apps.app_modules():
        module = importlib.import_module(f"apps.{app}")
        argvs = [list(b.argv) for b in module.BAD_INPUTS]
        for subcommand, action in _options(module.build_parser()):
            if isinstance(action, FLAGS):
                continue
            if not any(_names(argv, action) and all(s in argv for s in subcommand) for argv in argvs):
                missing.append(f"{app} {' '.join(subcommand)} {action.option_strings[0]}".replace("  ", " "))
    assert not missing, f"options without a bad input: {missing}"


def test_the_option_check_can_fail():
    """An option added to a parser without a bad input is found."""
    p = argparse.ArgumentParser()
    p.add_argument("--speed", type=float)
    p.add_argument("--quiet", action="store_true")
    found = [a.option_strings[0] for _, a in _options(p) if not isinstance(a, FLAGS)
             and not _names(["--quiet"], a)]
    assert found == ["--speed"]


@pytest.mark.parametrize("case", PARAMS, ids=[f"{i:03d}-{c.id()}" for i, c in enumerate(CASES)])
def test_bad_input_is_refused(case, inputs, tmp_path):
    r = fuzz_apps.run_case(case, inputs, tmp_path / "out")
    assert r["outcome"] == "ok", r


def test_the_harness_can_fail(inputs, tmp_path):
    """A good command is *not* 'ok' for the harness (it is accepted), and a wrong culprit
    is a bad message: the classification has teeth."""
    good = fuzz_apps.Case("classify", ["predict", "{in}/good.csv", "--model", "{in}/model_dtw.npz", "--quiet"],
                          "x", "good input")
    assert fuzz_apps.run_case(good, inputs, tmp_path / "a")["outcome"] == "accepted"
    wrong = fuzz_apps.Case("bench_dtw", ["--repeats", "0"], "--seed", "wrong culprit")
    assert fuzz_apps.run_case(wrong, inputs, tmp_path / "b")["outcome"] == "bad_message"
    assert not (Path(inputs) / "MARKER").exists()
