"""The front end from a demonstration file to the task the robot performs."""

import json

import pytest

from apps import reproduce
from classification.io_csv_npz import write_csv
from classification.labels import LABELS
from classification.synthesize import SynthesisConfig, synthesize_with_truth
from diagrams.tasks import TASKS
from frontend.runtime import DEFAULT_TABLE_FRAME

# Held-out seeds (training uses the synthetic set of seed 0). 920025 is a
# peg-in-hole demonstration the calibrated model is unsure of: pick_and_place
# 0.50, peg_in_hole 0.45 (one of 10 below 0.85 among 450 held-out seeds).
DEMO_SEED = {"pick_and_place": 900000, "peg_in_hole": 900001, "screw": 900002}
UNSURE = ("peg_in_hole", 920025)
# The systems that only each task's diagram holds.
TASK_SYSTEMS = {"pick_and_place": "pick_place_policy", "peg_in_hole": "nominal_policy",
                "screw": "screw_policy"}


def _demo(tmp_path, task, seed):
    demo, _ = synthesize_with_truth(task, seed, SynthesisConfig())
    return write_csv(demo, tmp_path / f"{task}_{seed}.csv")


def test_the_registry_maps_every_classifier_label_to_a_task():
    assert set(LABELS) == set(TASKS)
    for label in LABELS:
        spec = TASKS[label]
        assert callable(spec.make) and callable(spec.reset) and callable(spec.from_demonstration)


@pytest.mark.parametrize("task", sorted(DEMO_SEED))
def test_each_demonstration_chooses_its_diagram(tmp_path, task):
    path = _demo(tmp_path, task, DEMO_SEED[task])
    out, dot = tmp_path / "plan.json", tmp_path / "plan.dot"
    rc = reproduce.main([str(path), "--plan-only", "--json", str(out), "--graphviz", str(dot)])
    assert rc == 0
    plan = json.loads(out.read_text())
    assert plan["label"] == task == plan["task"] and not plan["overridden"]
    text = dot.read_text()
    assert TASK_SYSTEMS[task] in text
    assert all(TASK_SYSTEMS[t] not in text for t in TASK_SYSTEMS if t != task)


def test_task_overrides_the_classifier(tmp_path):
    path = _demo(tmp_path, "peg_in_hole", DEMO_SEED["peg_in_hole"])
    out, dot = tmp_path / "plan.json", tmp_path / "plan.dot"
    assert reproduce.main([str(path), "--plan-only", "--task", "pick_and_place",
                           "--json", str(out), "--graphviz", str(dot)]) == 0
    plan = json.loads(out.read_text())
    assert plan["label"] == "peg_in_hole" and plan["task"] == "pick_and_place"
    assert plan["overridden"] and "pick_place_policy" in dot.read_text()


def test_a_demonstration_is_performed_with_its_parameters(tmp_path):
    path = _demo(tmp_path, "peg_in_hole", DEMO_SEED["peg_in_hole"])
    out = tmp_path / "run.json"
    assert reproduce.main([str(path), "--no-meshcat", "--json", str(out)]) == 0
    run = json.loads(out.read_text())
    assert run["success"] and run["episode"]["success"]
    # The hole the policy aimed at is the demonstration's, mapped to the world.
    hole = run["parameters"]["hole"]["position"]
    assert hole[0] == pytest.approx(DEFAULT_TABLE_FRAME["xyz"][0], abs=0.16)


def test_a_low_confidence_demonstration_exits_3_and_writes_nothing(tmp_path, capsys):
    path = _demo(tmp_path, *UNSURE)
    out = tmp_path / "never.json"
    assert reproduce.main([str(path), "--no-meshcat", "--json", str(out)]) == 3
    err = capsys.readouterr().err.strip().splitlines()[-1]
    assert "pick_and_place" in err and "peg_in_hole" in err and "--task" in err
    assert not out.exists()


def test_a_corrupt_file_exits_2(tmp_path, capsys):
    path = tmp_path / "corrupt.csv"
    path.write_bytes(b"t,\x00\xff\xfe garbage\n1,2\n")
    assert reproduce.main([str(path), "--no-meshcat"]) == 2
    assert "corrupt.csv" in capsys.readouterr().err
