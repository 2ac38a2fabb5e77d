"""Every example command the documentation gives (README.md, each app's --help) is
accepted by its app's own parser: a renamed flag or a value its type= refuses cannot ship
in an example again. ``python tools/check_examples.py --run`` runs them (docs/hardening.md)."""

import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from tools import check_examples  # noqa: E402

EXAMPLES = check_examples.all_examples()


def test_the_examples_are_found_in_the_readme_and_the_help_texts():
    sources = {s for s, _ in EXAMPLES}
    assert "README.md" in sources and any("--help" in s for s in sources)
    apps = {c.split()[2] for _, c in EXAMPLES}
    assert {"apps.reproduce", "apps.insert", "apps.run_task", "apps.train_residual", "apps.experiments",
            "apps.classify", "apps.extract"} <= apps
    assert len(EXAMPLES) >= 40


@pytest.mark.parametrize("source, cmd", EXAMPLES, ids=[c[:90] for _, c in EXAMPLES])
def test_example_is_accepted_by_its_apps_parser(source, cmd):
    assert check_examples.parse_check(cmd) is None, f"{source}: {cmd}"


def test_the_check_can_fail():
    assert "unrecognized" in check_examples.parse_check("python -m apps.insert --no-such-flag 3")
    assert "--episodes" in check_examples.parse_check("python -m apps.run_task screw --episodes 0")
    assert check_examples.parse_check("python -m apps.classify evaluate|train|juggle")
