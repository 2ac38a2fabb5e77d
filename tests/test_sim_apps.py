import json
import shutil

import numpy as np
import pytest


def test_step_response_at_the_thesis_gain_settles_without_overshoot():
    from apps.step_response import measure
    record, (t, x) = measure(3900, 10, duration=0.4)
    assert record["steady_state_error_m"] < 1e-4
    assert record["overshoot_pct"] < 5.0
    assert not record["limits_violated"]
    assert record["settling_time_s"] < 0.4


def test_track_trajectory_helpers():
    from apps.track_trajectory import SAMPLE, distance_to_polyline, load_path, resample
    pts = resample(load_path(SAMPLE))
    assert np.max(np.linalg.norm(np.diff(pts, axis=0), axis=1)) <= 0.01 + 1e-12
    poly = np.array([[0, 0, 0], [1, 0, 0]], float)
    assert distance_to_polyline(np.array([0.5, 0.2, 0]), poly) == pytest.approx(0.2)


def test_track_trajectory_rejects_a_bad_csv(tmp_path, capsys):
    from apps import track_trajectory
    bad = tmp_path / "bad.csv"
    bad.write_text("t,x,y,z\n0,1,2\n")
    out = tmp_path / "o.json"
    assert track_trajectory.main(["--csv", str(bad), "--json", str(out)]) == 2
    assert not out.exists()


@pytest.mark.parametrize("name", ["station", "compliant", "peg_in_hole"])
def test_export_diagram_writes_dot(tmp_path, name):
    from apps import export_diagram
    out = tmp_path / f"{name}.dot"
    assert export_diagram.main([name, "--out", str(out)]) == 0
    assert "plant" in out.read_text()


def test_export_diagram_draws_the_policy_the_scenario_names(tmp_path):
    """The tight scenario names the force-guided search: its diagram holds it;
    the thesis scenario's (the residual) does not."""
    from apps import export_diagram
    dots = {}
    for stem in ("peg_in_hole", "peg_in_hole_tight"):
        out = tmp_path / f"{stem}.dot"
        assert export_diagram.main(["peg_in_hole", "--scenario",
                                    f"models/scenarios/{stem}.yaml", "--out", str(out)]) == 0
        dots[stem] = out.read_text()
    assert "force_search" in dots["peg_in_hole_tight"]
    assert "force_search" not in dots["peg_in_hole"]


def test_export_diagram_svg_when_dot_exists(tmp_path):
    if shutil.which("dot") is None:
        pytest.skip("graphviz `dot` is not installed (.ci/run installs it)")
    from apps import export_diagram
    assert export_diagram.main(["peg_in_hole", "--out", str(tmp_path / "d.svg")]) == 0
    assert (tmp_path / "d.svg").read_text().lstrip().startswith(("<?xml", "<svg"))


def test_export_diagram_unknown_name_exits_2(tmp_path):
    from apps import export_diagram
    assert export_diagram.main(["nonsense", "--out", str(tmp_path / "x.dot")]) == 2


def test_insert_bad_inputs_exit_2(tmp_path):
    from apps import insert
    out = tmp_path / "r.json"
    assert insert.main(["--policy", "dance", "--json", str(out)]) == 2
    assert insert.main(["--preset", "loose", "--json", str(out)]) == 2
    assert insert.main(["--episodes", "0", "--json", str(out)]) == 2
    assert not out.exists()


def test_insert_runs_a_short_episode_and_writes_json(tmp_path):
    from apps import insert
    out = tmp_path / "r.json"
    assert insert.main(["--episodes", "1", "--horizon", "3", "--json", str(out)]) == 0
    data = json.loads(out.read_text())
    for key in ("success_rate", "n_episodes", "mean_steps", "mean_sim_s", "mean_wall_s", "rtf",
                "max_contact_force_n", "slip_count", "records"):
        assert key in data
    assert data["records"][0]["steps"] == 3


def test_nested_diagrams_build_with_meshcat():
    """The visualizers take the station's exported ports (the regression that
    broke `make demo`)."""
    from pydrake.geometry import Meshcat
    from diagrams.compliant import MakeCompliantStation
    from diagrams.scenario import Scenario
    from diagrams.tasks import TASKS
    meshcat = Meshcat()
    diagrams = [MakeCompliantStation(Scenario(), meshcat).diagram] + [
        spec.make(spec.config_type(), meshcat).diagram for spec in TASKS.values()]
    for diagram in diagrams:
        dot = diagram.GetGraphvizString()
        assert "meshcat_visualizer" in dot and "contact_visualizer" in dot
