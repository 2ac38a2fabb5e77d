"""Hardening, round two (issue 21): values that reach the physics, files that are not
files, run folders, records kept on SIGTERM, services on loopback, sweep folder names,
size limits. Each expectation comes from the physical part or the operating system, not
from the code under test: the Panda's datasheet reach, a FIFO that would block a reader,
a socket's bound address as the kernel reports it."""

import json
import math
import os
import re
import signal
import socket
import subprocess
import sys
import threading
import time
import zipfile
from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parents[1]


# ---------------------------------------------------------------------------------------
# 1. checks where the library receives a value


@pytest.mark.parametrize("xy, match", [([math.nan, math.nan], "finite"), ([1e300, 1e300], "out of reach"),
                                       ([3.0, 0.0], "reach is 0.25 to 0.8 m"), ([0.0, 0.0], "out of reach")])
def test_a_scene_out_of_the_pandas_reach_is_refused_stating_the_reach(xy, match):
    from models.scenes import NutBoltScene, PegHoleScene, PickPlaceScene
    with pytest.raises(ValueError, match=match):
        PegHoleScene(block_xy=xy).validate()
    with pytest.raises(ValueError, match="bolt_xy"):
        NutBoltScene(bolt_xy=xy).validate()
    with pytest.raises(ValueError, match="target"):
        PickPlaceScene(target=[*xy, 0.0]).validate()


@pytest.mark.parametrize("field, value, match", [
    ("peg_mass", 1e300, "peg_mass"), ("peg_mass", math.inf, "peg_mass"),
    ("hunt_crossley_dissipation", math.inf, "dissipation"),
    ("peg_hydroelastic_modulus", 1.0, "modulus"),          # 1 Pa: softer than any solid
    ("hole_facets", 10**8, "hole_facets"), ("peg_resolution_hint", 1e-7, "peg_resolution_hint"),
    ("hole_diameter", 0.3, "does not fit"),                # 125 mm of clearance: no fit at all
    ("friction", math.nan, "friction")])
def test_peg_hole_scene_values_outside_real_parts_are_refused(field, value, match):
    from models.scenes import PegHoleScene
    with pytest.raises(ValueError, match=match):
        PegHoleScene(**{field: value}).validate()


def test_scenario_time_step_gains_contact_model_q0_and_substepper_are_checked():
    from pydrake.multibody.plant import MultibodyPlantConfig

    from diagrams.scenario import ControllerConfig, RobotConfig, Scenario, SubstepperConfig
    Scenario().validate()
    cases = [
        (dict(plant_config=MultibodyPlantConfig(time_step=1e-7)), "time_step"),
        (dict(plant_config=MultibodyPlantConfig(time_step=0.001, contact_model="bogus")), "contact_model"),
        (dict(controller=ControllerConfig(translational_stiffness=1e12)), "translational_stiffness"),
        (dict(controller=ControllerConfig(damping_ratio=math.nan)), "damping_ratio"),
        (dict(robot=RobotConfig(q0=[0, -0.4, 0, -2.2, 0, 1.8, 10.0])), r"q0\[6\].*joint 7"),
        (dict(robot=RobotConfig(q0=[0, -0.4, 0, 0.5, 0, 1.8, 0.78])), r"q0\[3\]"),   # joint 4 < -0.07 rad
        (dict(substepper=SubstepperConfig(continue_threshold=-0.001)), "continue_threshold"),
        (dict(substepper=SubstepperConfig(continue_threshold=math.nan)), "continue_threshold"),
        (dict(substepper=SubstepperConfig(substeps_per_mm=1e9)), "substeps_per_mm")]
    for kwargs, match in cases:
        with pytest.raises(ValueError, match=match):
            Scenario(**kwargs).validate()


def test_task_configs_refuse_non_finite_tolerances_and_huge_horizons():
    from diagrams.peg_in_hole import PegInHoleConfig
    from diagrams.screw import ScrewConfig
    PegInHoleConfig().validate()
    for kwargs, match in ((dict(success_tolerance=math.inf), "success_tolerance"),
                          (dict(horizon=10**9), "horizon"),
                          (dict(initial_min=[math.nan, 0.0, 0.0]), "initial_min")):
        with pytest.raises(ValueError, match=match):
            PegInHoleConfig(**kwargs).validate()
    with pytest.raises(ValueError, match="seat_tolerance"):
        ScrewConfig(seat_tolerance=math.inf).validate()


def test_task_parameters_of_a_demonstration_are_checked_before_any_scene():
    from classification.task_parameters import ObjectPose, PegInHoleParameters
    from frontend import pipeline
    pick = ObjectPose(position=np.array([0.5, 0.1, 0.05]), yaw=0.0, frame="world")
    for hole_xyz, match in (([3.0, 0.0, 0.0], "3 m from the Panda's base|out of reach"),
                            ([math.nan, 0.0, 0.0], "finite"), ([1e300, 0.0, 0.0], "out of reach")):
        params = PegInHoleParameters(pick=pick, hole=ObjectPose(position=np.array(hole_xyz), yaw=0.0,
                                                                 frame="world"))
        with pytest.raises(ValueError, match=match):
            pipeline.prepare_task("peg_in_hole", params)


def test_a_duplicate_yaml_key_and_a_deep_yaml_are_refused_naming_the_line(tmp_path):
    from diagrams.scenario import Scenario, load_yaml
    with pytest.raises(ValueError, match=r"line 3: duplicate key 'time_step'"):
        load_yaml(Scenario, data="plant_config:\n  time_step: 0.001\n  time_step: 0.002\n")
    with pytest.raises(ValueError, match="nested deeper than 64"):
        load_yaml(Scenario, data="[" * 100000 + "]" * 100000)
    (tmp_path / "big.yaml").write_text("#" * (2 << 20))
    with pytest.raises(ValueError, match="larger than the 1 MB"):
        load_yaml(Scenario, path=str(tmp_path / "big.yaml"))


# ---------------------------------------------------------------------------------------
# 2. files that are not files; 3. sizes


def test_a_fifo_is_refused_at_once_and_a_symlinked_system_file_is_not_echoed(tmp_path):
    from apps.common import UsageError, input_file
    from classification.io_csv_npz import read_csv
    from classification.schema import DemonstrationError
    fifo = tmp_path / "pipe.csv"
    os.mkfifo(fifo)
    t0 = time.monotonic()
    with pytest.raises(UsageError, match="FIFO"):
        input_file(fifo, "--scenario")
    with pytest.raises(DemonstrationError, match="FIFO"):
        read_csv(fifo)                           # a reader opening it would block for ever
    assert time.monotonic() - t0 < 30.0      # a hang guard (a reader blocks until a writer), not a speed check
    secret = tmp_path / "secret.txt"
    secret.write_text("root:x:0:0:the-first-line-of-a-system-file:/root:/bin/bash\n" * 3)
    link = tmp_path / "demo.csv"
    link.symlink_to(secret)
    with pytest.raises(DemonstrationError) as e:
        read_csv(link)
    assert "the-first-line-of-a-system-file" not in str(e.value)
    assert len(str(e.value)) < 300


def test_an_npz_declaring_1e10_samples_is_refused_from_its_header(tmp_path):
    from classification.io_csv_npz import read_npz
    from classification.schema import DemonstrationError
    from numpy.lib import format as npy
    path = tmp_path / "huge.npz"
    with zipfile.ZipFile(path, "w") as z:             # 1e10 x 35 float64 declared, no data
        with z.open("values.npy", "w") as f:
            npy.write_array_header_1_0(f, {"descr": "<f8", "fortran_order": False,
                                           "shape": (10**10, 35)})
    assert path.stat().st_size < 2000
    with pytest.raises(DemonstrationError, match="declare"):
        read_npz(path)
    arrays = dict(format=np.array("x"), values=np.ones((3, 2), complex))
    np.savez(tmp_path / "complex.npz", **arrays)
    with pytest.raises(DemonstrationError, match="complex"):
        read_npz(tmp_path / "complex.npz")


def test_a_demonstration_of_more_than_an_hour_at_120_hz_is_refused_before_parsing():
    from classification.io_csv_npz import parse_csv_text
    from classification.schema import DemonstrationError
    from models.limits import MAX_SAMPLES
    assert MAX_SAMPLES == 3600 * 120
    with pytest.raises(DemonstrationError, match="samples"):
        parse_csv_text("t\n" + "0\n" * (MAX_SAMPLES + 10))


def test_run_folder_links_pointing_out_are_refused_before_anything_is_written(tmp_path):
    from training.config import TrainConfig
    from training.train import train
    elsewhere = tmp_path / "elsewhere"
    elsewhere.mkdir()
    (elsewhere / "keep.txt").write_text("mine")
    run = tmp_path / "run"
    run.mkdir()
    (run / "checkpoints").symlink_to(elsewhere)
    with pytest.raises(ValueError, match="outside the run folder"):
        train(TrainConfig(), run, progress=False)
    assert sorted(p.name for p in elsewhere.iterdir()) == ["keep.txt"]
    (run / "checkpoints").unlink()
    (run / "progress.csv").symlink_to(tmp_path / "nowhere" / "p.csv")     # dangling
    with pytest.raises(ValueError, match="broken link"):
        train(TrainConfig(), run, progress=False)
    assert not (tmp_path / "nowhere").exists()
    assert sorted(p.name for p in run.iterdir()) == ["progress.csv"]


def test_a_write_error_names_the_file(tmp_path, monkeypatch):
    import errno

    import d2a_io.atomic as atomic

    def full(fd):
        raise OSError(errno.ENOSPC, "No space left on device")
    monkeypatch.setattr(atomic.os, "fsync", full)
    with pytest.raises(OSError) as e:
        atomic.write_text(tmp_path / "r.json", "{}")
    assert e.value.filename == str(tmp_path / "r.json") and e.value.errno == errno.ENOSPC
    assert list(tmp_path.iterdir()) == []


# ---------------------------------------------------------------------------------------
# 5. records kept on SIGTERM


def test_sigterm_keeps_the_finished_records_marked_interrupted_exit_143(tmp_path):
    out = tmp_path / "r.json"
    kps = [str(1000 + 50 * i) for i in range(40)]
    p = subprocess.Popen([sys.executable, "-m", "apps.step_response", "--kp", *kps, "--substeps", "10",
                          "--json", str(out)], cwd=ROOT, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                         text=True, env={**os.environ, "PYTHONPATH": str(ROOT), "MPLBACKEND": "Agg"})
    t0, seen = time.monotonic(), ""
    while not re.search(r"\b[1-9]\d*/40\b", seen) and time.monotonic() - t0 < 120:   # one finished
        chunk = os.read(p.stderr.fileno(), 4096).decode(errors="replace")
        if not chunk:
            break
        seen += chunk
    assert re.search(r"\b[1-9]\d*/40\b", seen), seen[-2000:]
    p.send_signal(signal.SIGTERM)
    _, err = p.communicate(timeout=120)
    assert p.returncode == 143, (seen + err)[-2000:]
    assert "Traceback" not in err
    data = json.loads(out.read_text())
    assert data["interrupted"] is True and 1 <= data["n_records"] == len(data["records"]) < len(kps)


# ---------------------------------------------------------------------------------------
# 4. services on loopback


def _listeners(pids) -> list[tuple[str, int]]:
    """(address, pid) of every TCP listener of ``pids``, from ``ss -ltnp``."""
    out = subprocess.run(["ss", "-ltnpH"], capture_output=True, text=True, check=True).stdout
    found = []
    for line in out.splitlines():
        for pid in map(int, re.findall(r"pid=(\d+)", line)):
            if pid in pids:
                found.append((line.split()[3], pid))
    return found


def _process_tree(root_pid: int) -> set:
    parents = {}
    for d in Path("/proc").iterdir():
        if d.name.isdigit():
            try:
                parents[int(d.name)] = int((d / "stat").read_text().rsplit(")", 1)[1].split()[1])
            except (OSError, IndexError, ValueError):
                pass
    tree, grown = {root_pid}, True
    while grown:
        new = {p for p, pp in parents.items() if pp in tree} - tree
        tree |= new
        grown = bool(new)
    return tree


def _loopback(address: str) -> bool:
    host = address.rsplit(":", 1)[0].strip("[]")
    return host in ("127.0.0.1", "::1", "::ffff:127.0.0.1", "localhost")


@pytest.mark.skipif(subprocess.run(["which", "ss"], capture_output=True).returncode != 0,
                    reason="ss (iproute2) is not installed")
def test_every_listener_the_product_starts_is_on_loopback():
    """The listeners that appear while Meshcat (the apps' default host) and a local Ray
    session start; those this process held before (another test's Meshcat on a host it
    chose) are not counted."""
    from apps.common import start_meshcat
    before = set(_listeners(_process_tree(os.getpid())))
    meshcat = start_meshcat("localhost")
    listeners = []
    try:
        pytest.importorskip("ray", reason="the [ray] extra is not installed")
        from training.parallel import ray_session
        with ray_session(num_cpus=1) as ray:
            tree = _process_tree(os.getpid())
            session_dir = ray._private.worker._global_node.get_session_dir_path()
            for d in Path("/proc").iterdir():       # Ray's daemons are not all our children
                try:
                    if d.name.isdigit() and session_dir.encode() in (d / "cmdline").read_bytes():
                        tree |= _process_tree(int(d.name))
                except OSError:
                    pass
            listeners = [x for x in _listeners(tree) if x not in before]
            assert os.environ.get("RAY_AUTH_MODE") == "token" and len(os.environ["RAY_AUTH_TOKEN"]) >= 32
            gcs = ray._private.worker._global_node.gcs_address
            from training.local_ray import probe_ray_head
            probe_ray_head(*gcs.rsplit(":", 1)[0:1], int(gcs.rsplit(":", 1)[1]))   # a real head answers
        names = {pid for _, pid in listeners}
        assert len(names) >= 3, listeners           # the driver, Meshcat's, the GCS, raylet, ...
    finally:
        del meshcat
    outside = [a for a, _ in listeners if not _loopback(a)]
    assert not outside, f"listening beyond loopback: {outside}"


def test_an_address_that_answers_tcp_but_is_not_ray_fails_within_seconds():
    from training.parallel import RayUnavailable, _probe
    server = socket.socket()
    server.bind(("127.0.0.1", 0))
    server.listen(4)
    port = server.getsockname()[1]
    stop = threading.Event()

    def serve():          # a silent service: accepts, reads, never answers
        server.settimeout(0.2)
        conns = []
        while not stop.is_set():
            try:
                conns.append(server.accept()[0])
            except OSError:
                pass
        for c in conns:
            c.close()
    t = threading.Thread(target=serve, daemon=True)
    t.start()
    try:
        t0 = time.monotonic()
        with pytest.raises(RayUnavailable, match=f"--address 127.0.0.1:{port}: no answer"):
            _probe(f"127.0.0.1:{port}", timeout_s=1.0)
        assert time.monotonic() - t0 < 30.0  # a hang guard (Ray retried for minutes), not a speed check
    finally:
        stop.set()
        t.join()
        server.close()


# ---------------------------------------------------------------------------------------
# 6. sweep folders


def test_sweep_values_that_print_alike_get_folders_of_their_own_and_repeats_are_refused():
    from training.config import TrainConfig
    from training.sweep import SweepSpec, trials
    spec = SweepSpec(base=TrainConfig(), grid={"td3.learning_rate": [0.0003, 0.00030000001]})
    names = [t.name for t in trials(spec)]
    assert len(set(names)) == 2 and all(n.startswith("td3.learning_rate=0.0003~") for n in names)
    assert names == [t.name for t in trials(spec)]           # stable across calls
    with pytest.raises(ValueError, match="listed twice"):
        trials(SweepSpec(base=TrainConfig(), grid={"td3.learning_rate": [0.001, 0.001]}))
    with pytest.raises(ValueError, match="more than 10000"):
        trials(SweepSpec(base=TrainConfig(), grid={"td3.learning_rate": list(np.linspace(1e-4, 1e-2, 10**4)),
                                                   "td3.tau": [0.005, 0.01]}))


def test_a_replay_that_cannot_be_written_comes_after_the_json(tmp_path, monkeypatch, capsys):
    """On a full disk the (small) JSON of the finished records is attempted first; the
    replay's failure is reported naming its file, exit 2."""
    import errno

    from pydrake.geometry import Meshcat, MeshcatVisualizer
    from pydrake.multibody.plant import AddMultibodyPlantSceneGraph
    from pydrake.systems.framework import DiagramBuilder

    import d2a_io.atomic as atomic
    from apps.common import ResultsWriter, run_main, save_replay
    real_fsync = atomic.os.fsync
    names = {}

    def fsync(fd):
        if os.readlink(f"/proc/self/fd/{fd}").endswith(".tmp") and ".r.html." in os.readlink(f"/proc/self/fd/{fd}"):
            raise OSError(errno.ENOSPC, "No space left on device")
        return real_fsync(fd)
    monkeypatch.setattr(atomic.os, "fsync", fsync)
    meshcat = Meshcat()
    builder = DiagramBuilder()
    plant, scene_graph = AddMultibodyPlantSceneGraph(builder, 0.001)
    plant.Finalize()
    vis = MeshcatVisualizer.AddToBuilder(builder, scene_graph, meshcat)
    builder.Build()
    vis.StartRecording()

    def app(argv):
        with ResultsWriter(tmp_path / "r.json") as results:
            results.add({"episode": 0})
            save_replay(vis, meshcat, tmp_path / "r.html")
        names["json"] = (tmp_path / "r.json").exists()
        return 0
    assert run_main(app, []) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert err == [f"error: {tmp_path / 'r.html'}: No space left on device"]
    assert json.loads((tmp_path / "r.json").read_text())["n_records"] == 1
    assert sorted(p.name for p in tmp_path.iterdir()) == ["r.json"]


# ---------------------------------------------------------------------------------------
# 7. plain defects


def test_files_written_with_the_users_umask(tmp_path):
    from classification.probability_calibration import _write_json_atomic
    old = os.umask(0o022)
    try:
        _write_json_atomic(tmp_path / "t.json", {"temperature": 1.5})
    finally:
        os.umask(old)
    assert (tmp_path / "t.json").stat().st_mode & 0o777 == 0o644          # not 0600


def test_an_actor_with_nan_weights_is_refused_naming_the_file(tmp_path):
    import torch

    from models.residual_actor import PolicyFileError, ResidualActor, load_actor, save_actor
    actor = ResidualActor((8,))
    with torch.no_grad():
        next(actor.mu.parameters())[0, 0] = float("nan")
    save_actor(actor, tmp_path / "nan.pt")
    with pytest.raises(PolicyFileError, match=r"nan\.pt: weight .* NaN"):
        load_actor(tmp_path / "nan.pt")


def test_a_model_of_another_channel_count_is_refused_by_the_library(tmp_path):
    from classification.probability_calibration import calibrated_model_file
    from classification.model_io import ModelFormatError, save_model
    from classification.presets import make_classifier
    from classification.conversions import to_sktime_panel
    rng = np.random.default_rng(0)
    series = [rng.normal(size=(20, 1)) for _ in range(6)]
    labels = np.array(["a", "b"] * 3)
    clf = make_classifier("dtw", n_neighbors=1).fit(to_sktime_panel(series), labels)
    save_model(tmp_path / "m.npz", "dtw", clf, series, labels, channels=("wrist_x",))
    with pytest.raises(ModelFormatError, match="trained on 1 channels"):
        calibrated_model_file(tmp_path / "m.npz")
