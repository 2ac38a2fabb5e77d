"""Issue 22, part 3: each peg-in-hole scenario file names the policy that performs it
(``PegInHoleConfig.policy``), and apps.reproduce and apps.run_task run the one it names.

The runs are shortened (a copy of the shipped file with a horizon of 1-2 steps): what is
checked is the diagram that ran (its Graphviz, written from the episode's own diagram)
and that it ran (the record's steps), not a string echoed from the file."""

import json

import pytest

from apps import reproduce, run_task
from classification.io_csv_npz import write_csv
from classification.synthesize import SynthesisConfig, synthesize_with_truth
from diagrams.tasks import SCENARIOS, TASKS, load_task_config

PEG_DEMO_SEED = 900001      # held out; classified peg_in_hole (tests/test_reproduce.py)
# The systems that only the residual's and only the search's diagrams hold.
RESIDUAL, SEARCH = "residual_policy", "force_search"


def _short(tmp_path, name, horizon=2, replace=()):
    """A copy of a shipped peg-in-hole scenario whose episodes end after ``horizon``
    steps (and with each (old, new) of ``replace`` replaced)."""
    text = (SCENARIOS / name).read_text()
    assert "\nhorizon: 60\n" in text
    text = text.replace("\nhorizon: 60\n", f"\nhorizon: {horizon}\n")
    for old, new in replace:
        assert old in text
        text = text.replace(old, new)
    path = tmp_path / f"short_{name}"
    path.write_text(text)
    return path


@pytest.fixture(scope="module")
def demo_csv(tmp_path_factory):
    demo, _ = synthesize_with_truth("peg_in_hole", PEG_DEMO_SEED, SynthesisConfig())
    return str(write_csv(demo, tmp_path_factory.mktemp("demo") / "peg.csv"))


def test_the_shipped_scenarios_name_their_policies():
    assert load_task_config("peg_in_hole").policy == "residual"
    tight = load_task_config("peg_in_hole", SCENARIOS / "peg_in_hole_tight.yaml")
    assert tight.policy == "force_search"
    assert TASKS["peg_in_hole"].perform_options(tight) == {"force_search": True}


def test_apps_reproduce_runs_the_policy_the_scenario_names(demo_csv, tmp_path):
    """The tight file performs with the force search (its diagram estimates the wrench
    the search reads): it ran its 2 steps, and the diagram written is the episode's. The
    thesis file plans the residual actor's diagram."""
    scenario = _short(tmp_path, "peg_in_hole_tight.yaml")
    out, dot = tmp_path / "tight.json", tmp_path / "tight.dot"
    assert reproduce.main([demo_csv, "--scenario", str(scenario), "--no-meshcat",
                           "--json", str(out), "--graphviz", str(dot)]) == 1   # 2 steps: no insertion
    result = json.loads(out.read_text())
    assert result["task"] == "peg_in_hole" and result["scenario"] == str(scenario)
    assert result["episode"]["steps"] == 2 and result["episode"]["reason"] == "horizon"
    text = dot.read_text()
    assert SEARCH in text and "wrench_estimator" in text and RESIDUAL not in text
    thesis = str(SCENARIOS / "peg_in_hole.yaml")
    assert reproduce.main([demo_csv, "--scenario", thesis, "--plan-only", "--json", str(out),
                           "--graphviz", str(dot)]) == 0
    text = dot.read_text()
    assert RESIDUAL in text and SEARCH not in text and "wrench_estimator" not in text


def test_run_task_shipped_is_the_scenario_policy(tmp_path):
    tight = str(SCENARIOS / "peg_in_hole_tight.yaml")
    for policy, runs, absent in (("shipped", SEARCH, RESIDUAL), ("residual", RESIDUAL, SEARCH)):
        out, dot = tmp_path / f"{policy}.json", tmp_path / f"{policy}.dot"
        assert run_task.main(["peg_in_hole", "--scenario", tight, "--policy", policy,
                              "--episodes", "1", "--horizon", "1", "--json", str(out),
                              "--graphviz", str(dot)]) == 0
        assert json.loads(out.read_text())["records"][0]["steps"] == 1
        text = dot.read_text()
        assert runs in text and absent not in text


def _one_error_line(capsys) -> str:
    lines = capsys.readouterr().err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("error: "), lines
    return lines[0]


def test_a_scenario_naming_an_unknown_policy_is_refused(demo_csv, tmp_path, capsys):
    bad = _short(tmp_path, "peg_in_hole.yaml", replace=[("policy: residual", "policy: teleport")])
    with pytest.raises(ValueError, match="policy = 'teleport': must be one of residual, force_search"):
        load_task_config("peg_in_hole", bad)
    out = tmp_path / "r.json"
    assert reproduce.main([demo_csv, "--scenario", str(bad), "--no-meshcat",
                           "--json", str(out)]) == 2
    line = _one_error_line(capsys)
    assert "--scenario" in line and "teleport" in line and "residual, force_search" in line
    assert run_task.main(["peg_in_hole", "--scenario", str(bad), "--json", str(out)]) == 2
    assert "teleport" in _one_error_line(capsys)
    assert not out.exists()


def test_scenarios_that_cannot_perform_are_refused_before_any_work(demo_csv, tmp_path, capsys):
    # The search acts through the region mixer.
    constant = _short(tmp_path, "peg_in_hole_tight.yaml",
                      replace=[("\nmixer:\n", "\nmixer:\n  mode: constant\n")])
    assert reproduce.main([demo_csv, "--scenario", str(constant), "--no-meshcat"]) == 2
    assert "region mixer" in _one_error_line(capsys)
    assert run_task.main(["peg_in_hole", "--scenario", str(constant)]) == 2
    assert "region mixer" in _one_error_line(capsys)
    # Two files of one task; a policy of another task.
    assert reproduce.main([demo_csv, "--scenario", str(SCENARIOS / "peg_in_hole.yaml"),
                           "--scenario", str(constant), "--no-meshcat"]) == 2
    assert "a second peg_in_hole scenario" in _one_error_line(capsys)
    assert run_task.main(["screw", "--policy", "residual"]) == 2
    assert "peg_in_hole policy" in _one_error_line(capsys)


def test_a_scenario_file_configures_only_its_own_task():
    from frontend.runtime import ScenarioFiles
    tight, screw = SCENARIOS / "peg_in_hole_tight.yaml", SCENARIOS / "screw.yaml"
    assert ScenarioFiles([tight, screw]) == {"peg_in_hole": str(tight), "screw": str(screw)}
