"""tools/probe_teacher_study.py's analysis on hand-built records (no simulation):
its scores are checked against distances worked out here."""

import numpy as np
import pytest

from apps.common import run_main

from tools.probe_teacher_study import CLEARANCE, analyse, main

N_OBS, SHIFT = 29, 0.002    # the observation's size; the tight scenario's probe_shift (m)


def _records(path, rng, rows=200):
    """Probes at the origin; the true hole at 1.5 mm x the observation's first two
    components, so the teacher's move is linear in the observation."""
    obs = rng.uniform(-1, 1, (rows, N_OBS))
    hole = 0.0015 * obs[:, :2]
    teacher = hole / SHIFT
    seeds = np.repeat(np.arange(rows // 4), 4)
    table = np.c_[seeds, np.zeros(rows), obs, np.zeros((rows, 2)), hole, teacher]
    candidates = np.array([[0.0, 0.0], [0.001, 0.0], [-0.001, 0.0], [0.0, 0.001], [0.0, -0.001]])
    costs = np.tile([0.0, 5.0, 5.0, 5.0, 5.0], (rows, 1))   # the origin alone is in the band
    np.savez(path, rows=table, costs=costs, results=np.zeros((1, 3)), candidates=candidates)
    return hole


def test_scores_are_the_distances_to_the_true_hole(tmp_path):
    hole = _records(tmp_path / "r.npz", np.random.default_rng(0))
    r = analyse([tmp_path / "r.npz"])
    d = np.linalg.norm(hole, axis=1)              # the search's probe is the origin
    assert r["decisions"] == 200 and r["seeds"] == 50
    assert r["search"]["median_error_mm"] == pytest.approx(1e3 * np.median(d))
    assert r["search"]["within_clearance"] == pytest.approx(np.mean(d <= CLEARANCE))
    assert r["least_cost"] == r["search"]         # the least-cost candidate is the origin
    # the truth is in the band where the origin is its nearest candidate
    nearest_origin = np.all(np.abs(hole) <= 0.0005, axis=1)
    assert r["truth_in_band"] == pytest.approx(np.mean(nearest_origin))
    # a linear move is learnt exactly by the ridge regression: every probe drops in
    assert r["ridge"]["within_clearance"] > 0.95 > r["search"]["within_clearance"]
    assert r["ridge"]["mean_error_mm"] < 0.2


def test_a_missing_record_is_refused_before_any_work(tmp_path, capsys):
    rc = run_main(main, ["analyse", str(tmp_path / "none.npz"), "--json", str(tmp_path / "a.json")])
    assert rc == 2 and "none.npz" in capsys.readouterr().err
    assert not (tmp_path / "a.json").exists()
