"""Ray (training.parallel): sweeps of training runs and evaluation episodes on a local Ray
instance. Skipped, with the reason, where the [ray] extra is not installed; the missing
extra's message is tested without Ray either way."""

import json
import os
import sys
from pathlib import Path

import pytest
from interruptible import take_ctrl_c

ROOT = Path(__file__).resolve().parents[1]

SPEC = """seed: 5
seeds: 1
base:
  td3: {total_steps: 40, n_envs: 1, learning_starts: 20, checkpoint_every: 20, buffer_size: 500,
        batch_size: 16}
  task:
    horizon: 5
    initial_min: [-0.01, -0.01, 0.145]
    initial_max: [0.01, 0.01, 0.155]
conditions:
  short: {td3.total_steps: 40}
  long: {td3.total_steps: %d}
"""


def _mtimes(folder: Path) -> dict:
    return {p: p.stat().st_mtime_ns for p in folder.rglob("*") if p.is_file()}


@pytest.fixture(scope="module")
def ray_local():
    pytest.importorskip("ray", reason="the [ray] extra is not installed")
    from training.parallel import ray_session
    with ray_session(num_cpus=2) as ray:
        yield ray


def test_missing_ray_is_one_line_and_exit_2(tmp_path, monkeypatch, capsys):
    """Without the extra (import fails), every Ray option exits 2 before any work."""
    from apps import experiments, insert, run_task
    monkeypatch.setitem(sys.modules, "ray", None)       # `import ray` raises ImportError
    (tmp_path / "s.yaml").write_text(SPEC % 40)
    calls = [(experiments, ["sweep", str(tmp_path / "s.yaml"), "--out", str(tmp_path / "sw")]),
             (experiments, ["fig63", "--seeds", "1", "--steps", "20", "--out", str(tmp_path / "f")]),
             (insert, ["--policy", "spiral", "--episodes", "2", "--workers", "2", "--json",
                       str(tmp_path / "i.json")]),
             (run_task, ["screw", "--episodes", "2", "--workers", "2", "--json", str(tmp_path / "r.json")])]
    for app, argv in calls:
        assert app.main(argv) == 2, argv
        err = capsys.readouterr().err.strip().splitlines()
        assert len(err) == 1 and "needs Ray" in err[0] and ".[ray]" in err[0], err
    assert sorted(p.name for p in tmp_path.iterdir()) == ["s.yaml"]      # nothing written


def test_smoke_sweep_writes_both_runs_and_a_rerun_skips_them(tmp_path, capsys):
    """The app's own local Ray instance (2 CPUs): both trials' run folders, then the same
    command again trains nothing and changes nothing. Nothing is written into the repo."""
    pytest.importorskip("ray", reason="the [ray] extra is not installed")
    from apps import experiments
    import ray
    if ray.is_initialized():
        pytest.skip("a Ray session of this process is already running")
    (tmp_path / "s.yaml").write_text(SPEC % 40)
    out = tmp_path / "sweep"
    repo_before = sorted(p.name for p in ROOT.iterdir())
    assert experiments.main(["sweep", str(tmp_path / "s.yaml"), "--out", str(out), "--num-cpus", "2"]) == 0
    assert not ray.is_initialized()                       # shut down on leaving
    for name in ("short/seed0", "long/seed0"):
        run = out / name
        assert {"config.yaml", "checkpoints", "progress.csv", "policy.pt", "result.json"} <= \
            {p.name for p in run.iterdir()}
        assert json.loads((run / "result.json").read_text())["finished"]
    summary = json.loads((out / "sweep.json").read_text())
    from training.sweep import trial_seeds
    assert [t["seed"] for t in summary["trials"]] == trial_seeds(5, 1) * 2
    assert not any(t["skipped"] for t in summary["trials"])
    before = _mtimes(out / "short") | _mtimes(out / "long")
    capsys.readouterr()
    assert experiments.main(["sweep", str(tmp_path / "s.yaml"), "--out", str(out), "--num-cpus", "2"]) == 0
    assert capsys.readouterr().out.count("(already finished)") == 2
    assert _mtimes(out / "short") | _mtimes(out / "long") == before
    assert all(t["skipped"] for t in json.loads((out / "sweep.json").read_text())["trials"])
    assert sorted(p.name for p in ROOT.iterdir()) == repo_before


def _processes_mentioning(text: str) -> list[int]:
    found = []
    for p in Path("/proc").iterdir():
        if p.name.isdigit():
            try:
                if text in (p / "cmdline").read_bytes().decode(errors="replace"):
                    found.append(int(p.name))
            except OSError:
                pass
    return found


def _status_while_written(folder, config):
    """run_status of a run folder that another process is writing: "being set up" while
    the folder exists before its config.yaml does (the trainer writes it atomically once
    the folder is there, so a poll can fall between the two)."""
    from training.train import RunFolderError, run_status
    try:
        return run_status(folder, config)
    except RunFolderError:
        if (Path(folder) / "config.yaml").exists():
            raise
        return "being set up"


def test_ctrl_c_after_one_trial_keeps_it_and_the_rerun_resumes_the_other(tmp_path):
    """SIGINT to `apps.experiments sweep` once the short trial has finished: exit 130, the
    finished run folder intact, the long one cancelled after a checkpoint, no Ray process
    left and its temporary folder gone; the same command again skips the short trial and
    resumes the long one from its checkpoint."""
    pytest.importorskip("ray", reason="the [ray] extra is not installed")
    import signal
    import subprocess
    import tempfile
    import time
    from training.sweep import load_spec, trials
    from training.train import run_status
    (tmp_path / "s.yaml").write_text(SPEC % 300)
    short, long = trials(load_spec(tmp_path / "s.yaml"))
    out = tmp_path / "sweep"
    ray_tmp = Path(tempfile.mkdtemp(prefix="r", dir="/tmp"))     # short: Ray's socket paths
    env = {**os.environ, "TMPDIR": str(ray_tmp), "PYTHONPATH": str(ROOT)}
    cmd = [sys.executable, "-m", "apps.experiments", "sweep", str(tmp_path / "s.yaml"), "--out", str(out),
           "--num-cpus", "2"]
    try:
        proc = subprocess.Popen(cmd, cwd=ROOT, env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                                text=True, preexec_fn=take_ctrl_c)
        deadline = time.monotonic() + 240
        while _status_while_written(out / short.name, short.config) != "finished":
            assert proc.poll() is None and time.monotonic() < deadline, proc.communicate()
            time.sleep(0.2)
        proc.send_signal(signal.SIGINT)
        _, err = proc.communicate(timeout=240)
        assert proc.returncode == 130, err
        assert "finished trials are kept" in err and "Traceback" not in err, err
        assert run_status(out / short.name, short.config) == "finished"
        assert run_status(out / long.name, long.config) == "started"
        stopped_at = json.loads((out / long.name / "checkpoints" / "state.json").read_text())["num_timesteps"]
        assert 0 < stopped_at < 300
        time.sleep(1.0)
        assert _processes_mentioning(str(ray_tmp)) == []
        left = [p.name for p in ray_tmp.iterdir() if p.name.startswith(("d2a-ray-", "SB3-", "ray"))]
        assert left == []                # (torch may leave its own torchinductor_* cache here)
        kept = _mtimes(out / short.name)
        r = subprocess.run(cmd, cwd=ROOT, env=env, capture_output=True, text=True, timeout=400)
        assert r.returncode == 0, r.stderr
        assert _mtimes(out / short.name) == kept
        result = json.loads((out / long.name / "result.json").read_text())
        assert result["finished"] and result["num_timesteps"] == 300
        rows = (out / long.name / "progress.csv").read_text().splitlines()
        assert rows.count(rows[0]) == 1
        assert (out / long.name / "checkpoints" / f"policy_{stopped_at:06d}.pt").is_file()
        assert _processes_mentioning(str(ray_tmp)) == []
    finally:
        for pid in _processes_mentioning(str(ray_tmp)):
            os.kill(pid, signal.SIGKILL)
        import shutil
        shutil.rmtree(ray_tmp, ignore_errors=True)


def test_parallel_evaluation_equals_serial(ray_local):
    """4 seeded episodes across 2 Ray workers: the serial run's records (but wall time), in
    seed order; the residual actor and the policy travel to the workers."""
    import dataclasses
    from diagrams.peg_in_hole_baselines import NominalPolicy
    from diagrams.tasks import load_task_config
    from frontend.runtime import RunEpisodes
    from models.residual_actor import load_actor
    config = dataclasses.replace(load_task_config("peg_in_hole"), hole_xy_error=0.008, horizon=8)
    actor = load_actor(ROOT / "models" / "policies" / "residual.pt")
    runs = {}
    for workers in (1, 2):
        records, interrupted = RunEpisodes("peg_in_hole", config, range(300, 304), workers,
                                           policy=NominalPolicy(), ray=ray_local,
                                           builder_options=dict(residual_actor=actor))
        assert not interrupted
        runs[workers] = [{k: v for k, v in r.items() if k != "wall_s"} for r in records]
    assert [r["seed"] for r in runs[2]] == [300, 301, 302, 303]
    assert runs[2] == runs[1]
    assert len({json.dumps(r, sort_keys=True) for r in runs[1]}) == 4      # four different episodes
