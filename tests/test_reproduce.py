"""The front end from a demonstration file to the task the robot performs."""

import json
import re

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


def _shifted(demo, d):
    """The demonstration with its object moved by ``d`` (m, table frame) throughout."""
    import dataclasses
    import numpy as np
    from classification.schema import CHANNELS, OBJECT_POSITION_CHANNELS
    values = demo.values.copy()
    values[:, [CHANNELS.index(c) for c in OBJECT_POSITION_CHANNELS]] += d
    return dataclasses.replace(demo, values=values)


def test_the_demonstrated_hole_moves_the_block():
    """The hole is where the demonstration's peg came to rest, mapped to the world: moving
    the object by d in the table frame moves the hole and the block by R_WT d. With the
    table turned 90 degrees about z, d = (40, -30, 0) mm is (30, 40, 0) mm in the world."""
    import numpy as np
    from classification.task_parameters import TableFrame
    from frontend import pipeline
    from models.scenes.peg_hole import PegHoleScene
    demo, _ = synthesize_with_truth("peg_in_hole", DEMO_SEED["peg_in_hole"], SynthesisConfig())
    calibration = TableFrame(xyz=[0.55, 0.05, 0.0], rpy=[0.0, 0.0, np.pi / 2]).validate()
    d = np.array([0.04, -0.03, 0.0])
    here = pipeline.task_parameters(demo, "peg_in_hole", calibration)
    there = pipeline.task_parameters(_shifted(demo, d), "peg_in_hole", calibration)
    np.testing.assert_allclose(there.hole.position - here.hole.position, [0.03, 0.04, 0.0], atol=1e-9)
    blocks = []
    for params in (here, there):
        config, options = pipeline.prepare_task("peg_in_hole", params)
        np.testing.assert_allclose(config.scene.block_xy, params.hole.position[:2], atol=1e-12)
        np.testing.assert_array_equal(options["estimate"].vector(), np.zeros(4))   # a recording: the estimate is the truth
        blocks.append(np.array(config.scene.block_xy))
    np.testing.assert_allclose(blocks[1] - blocks[0], [0.03, 0.04], atol=1e-9)
    assert np.linalg.norm(blocks[0] - PegHoleScene().block_xy) > 0.01      # not the default block


def test_a_demonstration_is_performed_with_its_parameters(tmp_path):
    """The whole app on a demonstration whose object was moved by d: it succeeds, at the
    hole moved by d (the default calibration is a translation)."""
    import numpy as np
    from frontend import pipeline
    from frontend.runtime import LoadTableFrame
    demo, _ = synthesize_with_truth("peg_in_hole", DEMO_SEED["peg_in_hole"], SynthesisConfig())
    base = pipeline.task_parameters(demo, "peg_in_hole", LoadTableFrame(None))
    moved = write_csv(_shifted(demo, [0.03, -0.02, 0.0]), tmp_path / "moved.csv")
    out = tmp_path / "run.json"
    assert reproduce.main([str(moved), "--task", "peg_in_hole", "--no-meshcat", "--json", str(out)]) == 0
    run = json.loads(out.read_text())
    assert run["success"] and run["episode"]["success"]
    np.testing.assert_allclose(np.array(run["parameters"]["hole"]["position"]) - base.hole.position,
                               [0.03, -0.02, 0.0], atol=1e-6)


@pytest.fixture(scope="module")
def classifier():
    from frontend import pipeline
    return pipeline.load_classifier()


def _plan(classifier, path, min_confidence=None, task=None):
    """frontend.Reproduce on ``path``, planning only, with one loaded model."""
    from frontend.runtime import Reproduce, ReproduceRequest
    return Reproduce(ReproduceRequest(demo_path=str(path), min_confidence=min_confidence, task=task,
                                      plan_only=True), classifier=classifier)


def _top(classifier, path):
    from frontend import pipeline
    return pipeline.classify(classifier, pipeline.read_demonstration(path)).top_two()[0][1]


def test_the_confidence_threshold_at_its_boundary(tmp_path, classifier, capsys):
    """Acted on at a threshold equal to the top probability, refused (the top two named) at
    the next float above it; --task overrides any threshold."""
    import numpy as np
    path = _demo(tmp_path, "peg_in_hole", DEMO_SEED["peg_in_hole"])
    p = _top(classifier, path)
    assert 0.0 < p < 1.0
    acted = _plan(classifier, path, min_confidence=p)
    assert not acted.refused and acted.task == "peg_in_hole"
    refused = _plan(classifier, path, min_confidence=float(np.nextafter(p, 1.0)))
    assert refused.refused and refused.task is None
    assert re.search(r"not confident enough to act: peg_in_hole .*--task", refused.refusal)
    plan = _plan(classifier, path, min_confidence=1.0, task="screw")
    assert plan.task == "screw" and plan.overridden and plan.label == "peg_in_hole"


def test_check_confidence_compares_the_top_probability_only():
    from frontend.pipeline import Classification, LowConfidence, check_confidence
    r = Classification("screw", {"screw": 0.6, "peg_in_hole": 0.3, "pick_and_place": 0.1})
    check_confidence(r, 0.6)                                # at the threshold: acted on
    check_confidence(r, 0.0)
    with pytest.raises(LowConfidence, match=r"screw 0\.60, peg_in_hole 0\.30 \(below --min-confidence 0\.61\)"):
        check_confidence(r, 0.61)


def test_an_unsure_demonstration_is_refused_at_the_default_threshold(tmp_path, classifier, capsys):
    """The default threshold applies without the flag: a demonstration whose top
    probability is below it (measured here, not assumed) exits 3 and writes nothing;
    --task overrides it."""
    from classification.probability_calibration import DEFAULT_MIN_CONFIDENCE
    path = _demo(tmp_path, *UNSURE)
    assert _top(classifier, path) < DEFAULT_MIN_CONFIDENCE
    out = tmp_path / "never.json"
    assert reproduce.main([str(path), "--no-meshcat", "--json", str(out)]) == 3
    err = capsys.readouterr().err.strip().splitlines()[-1]
    assert "pick_and_place" in err and "peg_in_hole" in err and "--task" in err
    assert not out.exists()
    assert _plan(classifier, path, task="peg_in_hole").overridden


def test_a_corrupt_file_exits_2(tmp_path, capsys):
    path = tmp_path / "corrupt.csv"
    path.write_bytes(b"t,\x00\xff\xfe garbage\n1,2\n")
    assert reproduce.main([str(path), "--no-meshcat"]) == 2
    assert "corrupt.csv" in capsys.readouterr().err
