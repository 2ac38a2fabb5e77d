"""tests/mutmut_stats_plugin.py, the plugin of mutmut's stats run: with it every
test sets up its module- and session-scoped fixtures itself (each user's setup calls
are then credited to it, docs/testing.md, "Tenth pass"); without it pytest sets such a
fixture up once, in its first user. Run in a child pytest on a module written here."""

import os
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]

MODULE = '''
import pytest

@pytest.fixture(scope="session")
def once_a_session():
    with open("setups.txt", "a") as f:
        f.write("session\\n")

@pytest.fixture(scope="module")
def built(request, once_a_session):
    with open("setups.txt", "a") as f:
        f.write("module %s\\n" % request.node.name)
    yield 3
    with open("setups.txt", "a") as f:
        f.write("torn down\\n")

def test_first(built):
    assert built == 3

def test_second(built):
    assert built == 3

def test_third_without_it():
    pass
'''


def _setups(tmp_path, *plugin):
    (tmp_path / "pytest.ini").write_text("[pytest]\n")
    (tmp_path / "test_m.py").write_text(MODULE)
    (tmp_path / "setups.txt").write_text("")
    env = dict(os.environ, PYTHONPATH=str(ROOT))
    run = subprocess.run([sys.executable, "-m", "pytest", "-q", "-p", "no:cacheprovider",
                          *plugin, "test_m.py"], cwd=tmp_path, env=env,
                         capture_output=True, text=True, timeout=60)
    assert run.returncode == 0, run.stdout + run.stderr
    assert "3 passed" in run.stdout
    return (tmp_path / "setups.txt").read_text().splitlines()


def test_without_the_plugin_a_module_fixture_is_set_up_once_in_its_first_user(tmp_path):
    assert _setups(tmp_path) == ["session", "module test_m.py", "torn down"]


def test_with_the_plugin_each_user_sets_the_fixture_up_and_tears_it_down(tmp_path):
    assert _setups(tmp_path, "-p", "tests.mutmut_stats_plugin") == [
        "session", "module test_m.py", "torn down",
        "session", "module test_m.py", "torn down"]


def test_the_stats_run_loads_the_plugin():
    import tomllib
    mutmut = tomllib.loads((ROOT / "pyproject.toml").read_text())["tool"]["mutmut"]
    assert mutmut["pytest_add_cli_args_stats_run"] == ["-p", "tests.mutmut_stats_plugin"]
