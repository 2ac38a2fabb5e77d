"""No code from data files: a run folder whose every file is a malicious pickle is refused
by ``train_residual --resume`` and ``experiments fig63`` (exit 2) and nothing runs.

The pickle, if ever unpickled, would create a marker file; the tests check the exit
status, the one-line message and that the marker never appears.
"""

import os
import pickle
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]


class _Evil:
    def __init__(self, marker):
        self.marker = str(marker)

    def __reduce__(self):  # unpickling runs exec(...): creates the marker file
        return (exec, (f"open({self.marker!r}, 'w').close()",))


def _evil_bytes(marker) -> bytes:
    return pickle.dumps(_Evil(marker), protocol=2)


def test_the_planted_pickle_does_run_code_when_unpickled(tmp_path):
    """The probe is real: plain pickle.loads of it creates the marker."""
    marker = tmp_path / "ran"
    pickle.loads(_evil_bytes(marker))
    assert marker.exists()


@pytest.fixture(scope="module")
def run_folder(tmp_path_factory):
    """A real smoke-run folder (100 steps, checkpoints at 50 and 100)."""
    from apps import train_residual
    run = tmp_path_factory.mktemp("runs") / "run"
    assert train_residual.main(["--out", str(run), "--test"]) == 0
    return run


def _plant(folder: Path, marker: Path, only=None):
    files = sorted(p for p in folder.rglob("*") if p.is_file())
    for p in files:
        if only is None or p.relative_to(folder).as_posix() == only:
            p.write_bytes(_evil_bytes(marker))
    return files


def _resume(run, capsys):
    from apps import train_residual
    code = train_residual.main(["--out", str(run), "--resume", "--steps", "120"])
    err = capsys.readouterr().err.strip().splitlines()
    return code, err


def test_resume_refuses_a_run_folder_of_pickles(run_folder, tmp_path, capsys):
    run = tmp_path / "run"
    shutil.copytree(run_folder, run)
    marker = tmp_path / "marker"
    files = _plant(run, marker)
    assert len(files) >= 8  # config, progress, result, policy, checkpoint files, snapshots
    code, err = _resume(run, capsys)
    assert code == 2 and len(err) == 1 and err[0].startswith("error: ")
    assert not marker.exists()


@pytest.mark.parametrize("name", ["config.yaml", "result.json", "progress.csv", "checkpoints/state.json",
                                  "checkpoints/policy.pt", "checkpoints/optimizers.pt",
                                  "checkpoints/replay_buffer.npz"])
def test_resume_refuses_each_planted_file_naming_it(run_folder, tmp_path, capsys, name):
    run = tmp_path / "run"
    shutil.copytree(run_folder, run)
    marker = tmp_path / "marker"
    _plant(run, marker, only=name)
    code, err = _resume(run, capsys)
    assert code == 2 and len(err) == 1 and Path(name).name in err[0], err
    assert not marker.exists()


def test_resume_never_opens_the_former_sb3_zip_and_pickle(run_folder, tmp_path, capsys):
    run = tmp_path / "run"
    shutil.copytree(run_folder, run)
    marker = tmp_path / "marker"
    for p in (run / "checkpoints").iterdir():
        p.unlink()
    (run / "checkpoints" / "model.zip").write_bytes(_evil_bytes(marker))
    (run / "checkpoints" / "replay_buffer.pkl").write_bytes(_evil_bytes(marker))
    code, err = _resume(run, capsys)
    assert code == 2 and "former format" in err[0] and not marker.exists()


def test_a_checkpoint_that_does_not_fit_the_run_is_refused(run_folder, tmp_path, capsys):
    """Data-only but wrong: another network width in config.yaml."""
    run = tmp_path / "run"
    shutil.copytree(run_folder, run)
    text = (run / "config.yaml").read_text()
    assert "  hidden: [40]\n" in text
    (run / "config.yaml").write_text(text.replace("  hidden: [40]\n", "  hidden: [41]\n"))
    code, err = _resume(run, capsys)      # config.yaml edited: the checkpoint's record disagrees
    assert code == 2 and "trained with td3.hidden = [40]" in err[0]
    import json
    # A crafted folder edits the checkpoint's record too: the networks' shapes still refuse it.
    state = json.loads((run / "checkpoints" / "state.json").read_text())
    state["run"]["config"] = state["run"]["config"].replace("  hidden: [40]\n", "  hidden: [41]\n")
    (run / "checkpoints" / "state.json").write_text(json.dumps(state))
    code, err = _resume(run, capsys)
    assert code == 2 and "policy.pt" in err[0] and "does not fit" in err[0]


@pytest.mark.parametrize("finished", [True, False])
def test_fig63_refuses_planted_run_folders(run_folder, tmp_path, capsys, finished):
    """fig63 reuses finished runs (reads progress.csv) and resumes unfinished ones."""
    from apps import experiments
    out = tmp_path / "fig63"
    run = out / "big_constant" / "seed0"
    shutil.copytree(run_folder, run)
    marker = tmp_path / "marker"
    _plant(run, marker)
    if not finished:
        (run / "policy.pt").unlink()
    code = experiments.main(["fig63", "--seeds", "1", "--steps", "120", "--out", str(out)])
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 2 and len(err) == 1 and err[0].startswith("error: "), err
    assert not marker.exists() and not (out / "fig63.json").exists()


def test_resume_refusal_in_a_subprocess_exits_2(run_folder, tmp_path):
    """The same through the real entry point (python -m), exit status as a shell sees it."""
    run = tmp_path / "run"
    shutil.copytree(run_folder, run)
    marker = tmp_path / "marker"
    _plant(run, marker)
    r = subprocess.run([sys.executable, "-m", "apps.train_residual", "--out", str(run), "--resume"],
                       cwd=ROOT, capture_output=True, text=True, timeout=120,
                       env={**os.environ, "PYTHONPATH": str(ROOT)})
    assert r.returncode == 2 and r.stderr.count("\n") == 1, r.stderr
    assert "Traceback" not in r.stderr and not marker.exists()


@pytest.mark.parametrize("name", ["policy.pt", "optimizers.pt", "replay_buffer.npz"])
def test_resume_refuses_a_pickle_even_with_forged_checksums(run_folder, tmp_path, capsys, name):
    """Whoever crafts a run folder controls state.json too: the checksums only catch torn
    checkpoints; the loaders themselves never unpickle."""
    import hashlib
    import json
    run = tmp_path / "run"
    shutil.copytree(run_folder, run)
    marker = tmp_path / "marker"
    evil = _evil_bytes(marker)
    (run / "checkpoints" / name).write_bytes(evil)
    state = json.loads((run / "checkpoints" / "state.json").read_text())
    state["sha256"][name] = hashlib.sha256(evil).hexdigest()
    (run / "checkpoints" / "state.json").write_text(json.dumps(state))
    code, err = _resume(run, capsys)
    assert code == 2 and len(err) == 1 and name in err[0] and "never unpickled" in err[0], err
    assert not marker.exists()


def test_a_torn_checkpoint_is_detected(run_folder, tmp_path, capsys):
    run = tmp_path / "run"
    shutil.copytree(run_folder, run)
    with open(run / "checkpoints" / "replay_buffer.npz", "ab") as f:
        f.write(b"\0")
    code, err = _resume(run, capsys)
    assert code == 2 and "torn" in err[0]
