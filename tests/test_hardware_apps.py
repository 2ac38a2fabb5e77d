"""The hardware apps in-process over memq:// (never multicast)."""

import json

import pytest

from apps import lab_check, run_task, sim_driver

PEG = """# peg_in_hole with a workspace box that ends 1 cm above the start
scenario:
  plant_config:
    time_step: 0.001
    contact_model: hydroelastic_with_fallback
    discrete_contact_approximation: lagged
  grasp: !WeldGrasp {}
  scene: !PegHoleScene
    peg_diameter: 0.05
    hole_diameter: 0.06
  hardware:
    workspace_max: [0.9, 0.6, 0.30]
"""


def test_gravity_check_holds_and_reports(tmp_path, capsys):
    out = tmp_path / "g.json"
    assert lab_check.main(["gravity", "--duration", "0.1", "--json", str(out)]) == 0
    printed = capsys.readouterr().out
    assert "memq://" in printed and "PANDA_COMMAND" in printed and "PANDA_STATUS" in printed
    result = json.loads(out.read_text())
    assert result["joint_drift_rad"] < 1e-3 and result["sim_s"] == pytest.approx(0.1)


def test_first_move_out_of_the_workspace_box_stops_with_exit_4(tmp_path, capsys):
    scenario = tmp_path / "peg.yaml"
    scenario.write_text(PEG)
    # The tool frame starts at z = 0.29 m; 15 mm up crosses the box's 0.30 m.
    assert lab_check.main(["first-move", "--scenario", str(scenario), "--duration", "0.1",
                           "--up", "0.015", "--speed", "0.05"]) == 4
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("error: ") and "workspace box" in err[0]


def test_a_task_on_another_process_is_refused_before_any_work(capsys):
    # A udpm:// URL is only parsed and refused: no LCM instance is made.
    code = run_task.main(["peg_in_hole", "--hardware", "--lcm-url",
                          "udpm://239.255.76.67:7667?ttl=0"])
    assert code == 2 and "error: --lcm-url" in capsys.readouterr().err
    assert run_task.main(["peg_in_hole", "--dry-run"]) == 2          # --dry-run needs --hardware


def test_sim_driver_serves_memq_and_refuses_other_urls(capsys):
    assert sim_driver.main(["peg_in_hole", "--lcm-url", "memq://", "--duration", "0.05"]) == 0
    assert "PANDA_STATUS" in capsys.readouterr().out
    assert sim_driver.main(["peg_in_hole", "--lcm-url", "http://x"]) == 2
