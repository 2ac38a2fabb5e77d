"""Fuzz harness of the apps' arguments and input files: every bad input must be refused.

Each case is one command line with a bad flag value, a malformed or hostile input file
or an output that cannot be written. The expected outcome is always the convention of
``apps/common.py``: exit status 2, one line ``error: ...`` on stderr that names the
culprit (the flag or the file), and nothing written (no file created or changed under
the case's folders, no ``.tmp`` left). Outcomes are classified as

* ``ok``: the above;
* ``crash``: killed by a signal (segfault, abort), only observable in a subprocess;
* ``traceback``: an exception escaped, or "Traceback" on stderr;
* ``accepted``: exit status 0 (nonsense accepted), or still working after the watchdog
  (validation must reject before any work starts);
* ``bad_message``: exit status 2 but not one line naming the culprit;
* ``wrote``: refused, but something was written;
* ``other``: any other exit status.

The cases are declared by the apps themselves, beside their parsers: each module under
apps/ has a tuple ``BAD_INPUTS`` of ``apps.common.BadInput`` (so that a new flag comes
with its bad inputs; tests/test_fuzz_apps.py checks that every option of every parser has
one). This harness keeps what runs them: the input files they name (:func:`make_inputs`),
the runner (:func:`run_case`) and the classification of outcomes.

Cases run in-process (``main(argv)``) except the crash-prone ones (compiled DTW kernels
with mismatched channel counts), which run in a subprocess so that a regression fails
the case instead of killing the test runner. ``python tests/fuzz_apps.py`` runs every
case and prints the table of docs/hardening.md; ``tests/test_fuzz_apps.py`` asserts
each case is ``ok``.
"""

from __future__ import annotations

import contextlib
import importlib
import io
import json
import os
import pickle
import signal
import subprocess
import sys
import threading
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
if str(ROOT) not in sys.path:
    sys.path.insert(0, str(ROOT))

WATCHDOG_S = 30.0  # a refused case takes well under a second; longer means it started work


@dataclass
class Case:
    app: str            # module under apps/
    argv: list          # "{in}" and "{out}" are replaced by the inputs' and the case's folders
    culprit: str        # must appear in the error line (case-insensitive)
    what: str           # short description (the harness's table groups by app)
    subprocess: bool = False
    needs_video: bool = False   # reads the video: needs the [video] extra (skipped without it)
    forbidden: str = ""         # text that must not appear in the message (a file's contents)

    def id(self) -> str:
        return f"{self.app}: {self.what}"


class _Watchdog(BaseException):
    pass


# ---------------------------------------------------------------------------------------
# input files


class _Evil:
    """Unpickling runs exec: creates the file MARKER beside the inputs."""

    def __init__(self, marker):
        self.marker = str(marker)

    def __reduce__(self):
        return (exec, (f"open({self.marker!r}, 'w').close()",))


def make_inputs(d: Path) -> Path:
    """Write every input file the cases use into ``d`` (seeded, a few seconds)."""
    from classification.io_csv_npz import demonstration_to_csv_text, write_dataset
    from classification.synthesize import clean, synthesize_dataset
    from classification.ts_format import write_ts

    d.mkdir(parents=True, exist_ok=True)
    evil = pickle.dumps(_Evil(d / "MARKER"), protocol=2)
    ds = clean(synthesize_dataset(2, seed=0))
    text = demonstration_to_csv_text(ds.demonstrations[0])
    (d / "good.csv").write_text(text)
    lines = text.splitlines()
    header, rows = lines[0], lines[1:]

    def variant(name, new_lines):
        (d / name).write_text("\n".join(new_lines) + "\n")

    variant("nonnumber.csv", [header, rows[0], rows[1].replace(",", ",x", 1)] + rows[2:])
    variant("inf.csv", [header, rows[0], ",".join(rows[1].split(",")[:-1] + ["inf"])] + rows[2:])
    variant("objnan.csv", [header, rows[0], ",".join(rows[1].split(",")[:-2] + ["nan", rows[1].split(",")[-1]])]
            + rows[2:])
    variant("badheader.csv", ["time" + header[1:]] + rows)
    variant("fewfields.csv", [header, rows[0], ",".join(rows[1].split(",")[:5])] + rows[2:])
    variant("onerow.csv", [header, rows[0]])
    variant("backwards.csv", [header, rows[1], rows[0]] + rows[2:])
    variant("zeroquat.csv", [header, ",".join(rows[0].split(",")[:-4] + ["0", "0", "0", "0"])] + rows[1:])
    (d / "empty.csv").write_text("")
    (d / "binary.csv").write_bytes(bytes(range(256)) * 4)
    (d / "pickle.csv").write_bytes(evil)
    # data sets
    one = type(ds)([x for x in ds.demonstrations if x.label == ds.demonstrations[0].label])
    write_dataset(one, d / "oneclass")
    (d / "emptyfolder").mkdir()
    (d / "labelsbad").mkdir()
    (d / "labelsbad" / "labels.csv").write_text("file,label\nmissing.csv,screw\n")
    (d / "badset").mkdir()
    (d / "badset" / "screw").mkdir()
    (d / "badset" / "screw" / "a.csv").write_text((d / "nonnumber.csv").read_text())
    (d / "notnpz.npz").write_bytes(evil)
    from classification.io_csv_npz import write_npz
    write_npz(ds, d / "set.npz")
    with np.load(d / "set.npz", allow_pickle=False) as z:
        good_npz = {k: z[k] for k in z.files}
    for name, change in (("npz_missing", lambda a: a.pop("values")),
                         ("npz_format", lambda a: a.update(format=np.array("something else"))),
                         ("npz_sizes", lambda a: a.update(lengths=a["lengths"] * 2)),
                         ("npz_object", lambda a: a.update(labels=np.array(list(a["labels"]), dtype=object))),
                         ("npz_inf", lambda a: a.update(values=np.where(np.arange(a["values"].size).reshape(
                             a["values"].shape) == 5, np.inf, a["values"]))),
                         ("npz_channels", lambda a: a.update(channels=np.array(["x"] * len(a["channels"]))))):
        arrays = dict(good_npz)
        change(arrays)
        np.savez(d / f"{name}.npz", **arrays)
    (d / "labelshead").mkdir()
    (d / "labelshead" / "labels.csv").write_text("name,class\na.csv,screw\n")
    variant("dupchannel.csv", [header.replace("wrist_y", "wrist_x", 1)] + rows)
    variant("unknownchannel.csv", [header.replace("wrist_y", "elbow_y", 1)] + rows)
    # .ts archives (X_TRAIN.ts with X_TEST.ts beside it)
    rng = np.random.default_rng(0)

    def ts_pair(name, Xtr, ytr, Xte, yte):
        write_ts(Xtr, ytr, d / f"{name}_TRAIN.ts")
        write_ts(Xte, yte, d / f"{name}_TEST.ts")

    ts_pair("Dims", [rng.normal(size=(12, 1)) for _ in range(4)], ["a", "b"] * 2,
            [rng.normal(size=(12, 3000)) for _ in range(2)], ["a", "b"])
    ts_pair("OneClass", [rng.normal(size=(12, 2)) for _ in range(4)], ["a"] * 4,
            [rng.normal(size=(12, 2)) for _ in range(2)], ["a", "a"])
    X = [rng.normal(size=(12, 2)) for _ in range(4)]
    X[1][3, 0] = np.nan
    ts_pair("Missing", X, ["a", "b"] * 2, [rng.normal(size=(12, 2)) for _ in range(2)], ["a", "b"])
    ts_pair("Good", [rng.normal(size=(12, 2)) for _ in range(4)], ["a", "b"] * 2,
            [rng.normal(size=(12, 2)) for _ in range(2)], ["a", "b"])
    good_ts = (d / "Good_TRAIN.ts").read_text()
    (d / "Inf_TRAIN.ts").write_text(good_ts.replace(good_ts.split("@data\n")[1].split(",")[0], "inf", 1))
    (d / "Inf_TEST.ts").write_text((d / "Good_TEST.ts").read_text())
    (d / "NoData_TRAIN.ts").write_text("@problemName x\n@classLabel true a b\n")
    (d / "NoData_TEST.ts").write_text((d / "Good_TEST.ts").read_text())
    (d / "Binary_TRAIN.ts").write_bytes(evil)
    (d / "Binary_TEST.ts").write_text((d / "Good_TEST.ts").read_text())
    (d / "Lonely_TRAIN.ts").write_text(good_ts)           # no _TEST beside it
    # model files (our NPZ format) with broken contents; a valid one to derive them from
    from classification.model_io import FORMAT, VERSION, read_meta, save_model
    from classification.presets import make_classifier
    from classification.conversions import to_sktime_panel
    labels = np.array([str(v) for v in ds.labels])
    clf = make_classifier("dtw", n_neighbors=1)
    clf.fit(to_sktime_panel(ds.series), labels)
    save_model(d / "model_dtw.npz", "dtw", clf, ds.series, labels)
    meta, arrays = read_meta(d / "model_dtw.npz")

    def model(name, meta_over=None, **array_over):
        m = {**meta, **(meta_over or {})}
        a = {**arrays, **array_over}
        np.savez(d / name, format=np.array(FORMAT), version=np.array(VERSION), meta=np.array(json.dumps(m)), **a)

    one_ch = [s[:, :1].copy() for s in ds.series]
    model("model_1ch.npz", {"channels": ["wrist_x"]}, values=np.concatenate(one_ch))
    model("model_1ch_lying.npz", values=np.concatenate(one_ch))          # meta says 34
    model("model_lengths.npz", lengths=arrays["lengths"] + 1)
    bad = arrays["values"].copy()
    bad[0, 0] = np.nan
    model("model_nan.npz", values=bad)
    model("model_method.npz", {"method": "rm -rf"})
    model("model_params.npz", {"params": {"n_neighbors": "many"}, "fitted_overrides": {}})
    model("model_version.npz")
    np.savez(d / "model_version.npz", format=np.array(FORMAT), version=np.array(99), meta=np.array("{}"))
    (d / "model_pickle.npz").write_bytes(evil)
    (d / "model.json").write_text("{}")
    # train_residual configs
    # train_residual configs (training.config.TrainConfig: seed, td3, env, task)
    scene = "task:\n  scenario:\n    scene: !PegHoleScene\n      "
    for name, body in {"unknown": "td3:\n  batch_sise: 3\n", "broken": "td3:\n  batch_size: [1\n",
                       "bs0": "td3:\n  batch_size: 0\n", "hidden": "td3:\n  hidden: 5\n",
                       "lr": "td3:\n  learning_rate: -1.0\n", "gamma": "td3:\n  gamma: 2.0\n",
                       "preset": scene + "hole_diameter: 0.01\n", "dims": "env:\n  action_dims: 4\n",
                       "list": "- 1\n- 2\n", "str": "td3:\n  total_steps: many\n",
                       "nanlr": "td3:\n  learning_rate: .nan\n", "bigbatch": "td3:\n  batch_size: 20000\n",
                       "hxy": "task:\n  hole_xy_error: 10.0\n", "wall": scene + "wall_contact: soft\n",
                       "bool": "seed: true\n", "huge": "td3:\n  learning_rate: 1e400\n", "scalar": "42\n",
                       "nested": "td3:\n  hidden: [[40]]\n", "negsteps": "td3:\n  total_steps: -3\n",
                       "flat": "batch_size: 3\n", "deep": "env:\n  end_depth: 0.5\n",
                       "tag": "task:\n  scenario:\n    scene: !PickPlaceScene {}\n",
                       "base": "env:\n  base: spiral\n",
                       "base_obs": "env:\n  base: force_search\n",
                       "rscale": "task:\n  mixer:\n    residual_scale: 1.5\n",
                       "probes_obs": "env:\n  base: search_probes\n  action_dims: 2\ntask:\n"
                                     "  observation:\n    wrench: true\n    tilt: true\n",
                       "probes_dims": "env:\n  base: search_probes\n  action_dims: 3\ntask:\n"
                                      "  observation:\n    wrench: true\n    tilt: true\n"
                                      "    search: true\n",
                       "shift": "task:\n  force_search:\n    probe_shift: -0.002\n"}.items():
        (d / f"{name}.yaml").write_text(body)
    (d / "binary.yaml").write_bytes(evil)
    # sweep specs (apps.experiments sweep)
    (d / "evilsweep" / "seed0").mkdir(parents=True)
    (d / "evilsweep" / "seed0" / "config.yaml").write_bytes(evil)
    for name, body in {"sweep_ok": "seeds: 1\n", "sweep_unknown": "sede: 3\n", "sweep_seeds": "seeds: 0\n",
                       "sweep_field": "conditions:\n  a: {td3.nope: 1}\n",
                       "sweep_type": "conditions:\n  a: {td3.batch_size: big}\n",
                       "sweep_base": "base:\n  td3: {learning_rate: -1.0}\n",
                       "sweep_name": "conditions:\n  ../x: {td3.batch_size: 8}\n",
                       "sweep_empty": "grid:\n  td3.batch_size: []\n", "sweep_broken": "seeds: [1\n",
                       "sweep_seed": "seed: -4\n",
                       "sweep_value": "grid:\n  task.scenario.scene.friction: [0.3, -1.0]\n"}.items():
        (d / f"{name}.yaml").write_text(body)
    # task scenarios (apps.run_task, insert, export_diagram)
    for name, body in {"scn_unknown": "horizn: 3\n", "scn_tag": "scenario:\n  scene: !Glue {}\n",
                       "scn_type": "horizon: many\n", "scn_range": "pose_error: 5.0\n",
                       "scn_scene": "scenario:\n  scene: !PickPlaceScene\n    object_size: 0.5\n",
                       "scn_broken": "horizon: [1\n", "scn_history": "observation:\n  history: 0\n",
                       "scn_spiral": "spiral:\n  pitch: -0.001\n",
                       "scn_policy": "policy: teleport\n",
                       "scn_policy_tag": "!PegInHole\npolicy: teleport\n",
                       "scn_policy_type": "!PegInHole\npolicy: [residual]\n",
                       "scn_fs_constant": "!PegInHole\npolicy: force_search\nmixer:\n  mode: constant\n",
                       "scn_fs_reading": "!PegInHole\npolicy: force_search\nforce_search:\n"
                                         "  reading_cap: 0.0\n",
                       "scn_fs_cone": "!PegInHole\nforce_search:\n  cone: 1.75\n",
                       "scn_fs_shift": "!PegInHole\nforce_search:\n  probe_shift: -0.002\n",
                       "scn_touch": "!Screw\npolicy:\n  touch_time: 0.5\n",
                       "scn_peg": "!PegInHole\nhorizon: 3\n",
                       "scn_old_squeeze": "!Screw\ngrasp_force: 30.0\n",
                       "scn_squeeze": "!PegInHole\nscenario:\n  grasp: !FingerGrasp {}\n"
                                      "squeeze_force: 80.0\n",
                       "scn_ramp": "!PickAndPlace\nscenario:\n  substepper:\n    ramp_ticks: -1\n",
                       "scn_ramp_jerk": "!PickAndPlace\nscenario:\n  substepper:\n    ramp_ticks: 1\n",
                       "scn_fast": "!PickAndPlace\nscenario:\n  substepper:\n    substeps_per_mm: 0.5\n",
                       "scn_fast_turn": "!Screw\nscenario:\n  substepper:\n"
                                        "    substeps_per_degree: 0.5\n",
                       "scn_free": "!PegInHole\nscenario:\n  substepper:\n"
                                   "    free_space_translation: 0.005\n"}.items():
        (d / f"{name}.yaml").write_text(body)
    (d / "calib_bad.yaml").write_text("xyz: [0, 0]\nrpy: [0, 0, 0]\n")
    # run folders: every file a code-running pickle
    run = d / "evilrun"
    for rel in ("config.yaml", "progress.csv", "result.json", "policy.pt", "checkpoints/state.json",
                "checkpoints/policy.pt", "checkpoints/optimizers.pt", "checkpoints/replay_buffer.npz",
                "checkpoints/model.zip", "checkpoints/replay_buffer.pkl"):
        (run / rel).parent.mkdir(parents=True, exist_ok=True)
        (run / rel).write_bytes(evil)
    (d / "otherrun").mkdir()
    from training.config import TrainConfig, dump_train_config
    (d / "otherrun" / "config.yaml").write_text(dump_train_config(TrainConfig(seed=12345)))
    fig = d / "evilfig63" / "big_constant" / "seed0"
    fig.mkdir(parents=True)
    for rel in ("progress.csv", "policy.pt"):
        (fig / rel).write_bytes(evil)
    (d / "badprogress").mkdir()
    (d / "badprogress" / "progress.csv").write_text(
        "timesteps,episode_return,episode_steps,success,mean_lambda,wall_s\n100,x,20,1,0.5,3\n")
    (d / "noepisodes").mkdir()
    (d / "noepisodes" / "progress.csv").write_text(
        "timesteps,episode_return,episode_steps,success,mean_lambda,wall_s\n")
    # policies
    import torch
    from models.residual_actor import FORMAT as PFORMAT
    torch.save({"format": PFORMAT, "version": 2, "obs_offset": [0.0] * 10, "obs_scale": [1.0] * 10,
                "state_dict": {}}, d / "nohidden.pt")
    torch.save({"format": PFORMAT, "version": 2, "hidden": ["x"], "obs_offset": [0.0] * 10,
                "obs_scale": [1.0] * 10, "state_dict": {}}, d / "badhidden.pt")
    torch.save({"format": PFORMAT, "version": 3, "hidden": [8], "observation_size": -4,
                "obs_offset": [0.0] * 10, "obs_scale": [1.0] * 10, "state_dict": {}},
               d / "badobs.pt")
    torch.save({"format": PFORMAT, "version": 3, "hidden": [8], "observation_size": 18,
                "wrench": True, "tilt": True, "obs_offset": [0.0] * 10, "obs_scale": [1.0] * 10,
                "state_dict": {}}, d / "shortnorm.pt")
    (d / "pickle.pt").write_bytes(evil)
    # trajectories for track_trajectory
    (d / "traj3.csv").write_text("t,x,y,z\n0,1,2\n1,2,3\n")
    (d / "trajnan.csv").write_text("t,x,y,z\n0,0.4,0,0.3\n1,nan,0,0.3\n")
    (d / "traj1.csv").write_text("t,x,y,z\n0,0.4,0,0.3\n")
    (d / "trajfar.csv").write_text("t,x,y,z\n0,0.4,0,0.3\n1,40,0,0.3\n")
    (d / "trajbin.csv").write_bytes(evil)
    # outputs that cannot be written
    (d / "afile").write_text("not a folder\n")
    (d / "adir").mkdir()
    (d / "nonempty").mkdir()
    (d / "nonempty" / "x.csv").write_text("x\n")
    _video_inputs(d, evil)
    _round_two_inputs(d, ds, good_npz, text, evil)
    return d


def have_video_extra() -> bool:
    """OpenCV and MediaPipe import (the [video] extra)."""
    from frontend.video import extra_available
    return extra_available()


def _video_inputs(d: Path, evil: bytes) -> None:
    """apps.extract's inputs: a 0.3 s clip (64 x 48 px, 30 Hz) when OpenCV is installed
    (otherwise a stand-in file that only the cases without ``needs_video`` name, which are
    refused before the video is opened), its track, calibrations, timestamps, depth folders."""
    rows = "\n".join(f"{k / 120.0!r},0.1,0.0,0.02,1,0,0,0" for k in range(-2, 50))
    header = "t,obj_x,obj_y,obj_z,obj_qw,obj_qx,obj_qy,obj_qz"
    (d / "track.csv").write_text(header + "\n" + rows + "\n")
    (d / "track_nonnumber.csv").write_text(header + "\n0,0.1,0,0.02,1,0,0,0\n0.01,x,0,0.02,1,0,0,0\n")
    (d / "track_backwards.csv").write_text(header + "\n0.1,0.1,0,0.02,1,0,0,0\n0.0,0.1,0,0.02,1,0,0,0\n")
    (d / "track_columns.csv").write_text("t,x,y,z\n0,1,2,3\n1,1,2,3\n")
    (d / "track_partial.csv").write_text(header + "\n0,0.1,0,0.02,1,0,0,0\n0.01,0.1,,0.02,1,0,0,0\n")
    (d / "track_one.csv").write_text(header + "\n0,0.1,0,0.02,1,0,0,0\n0.01,,,,,,,\n")
    (d / "track_zeroquat.csv").write_text(header + "\n0,0.1,0,0.02,0,0,0,0\n0.01,0.1,0,0.02,1,0,0,0\n")
    (d / "track_empty.csv").write_text("")
    (d / "track_pickle.csv").write_bytes(evil)
    cal = "intrinsics: {width: 64, height: 48, fx: 50.0, fy: 50.0, cx: 31.5, cy: 23.5}\n"
    (d / "cal.yaml").write_text(cal)
    (d / "cal_size.yaml").write_text(cal.replace("width: 64", "width: 640"))
    (d / "cal_fx.yaml").write_text(cal.replace("fx: 50.0", "fx: -50.0"))
    (d / "cal_unknown.yaml").write_text(cal + "fps: 30\n")
    (d / "cal_pose.yaml").write_text(cal + "X_TC: {translation: [0.0, 0.4]}\n")
    (d / "cal_random.yaml").write_text(cal + "X_TC: {rotation: !Uniform {}}\n")
    (d / "cal_syntax.yaml").write_text(cal + "clock_offset: [\n")
    (d / "cal_offset.yaml").write_text(cal + "clock_offset: .inf\n")
    (d / "cal_depth.yaml").write_text(cal + "depth_window: 4\n")
    (d / "cal_pickle.yaml").write_bytes(evil)
    (d / "ts_good.txt").write_text("\n".join(repr(k / 30.0) for k in range(9)) + "\n")
    (d / "ts_count.txt").write_text("\n".join(repr(k / 30.0) for k in range(5)) + "\n")
    (d / "ts_backwards.txt").write_text("t\n0.0\n0.1\n0.05\n0.2\n0.3\n0.4\n0.5\n0.6\n0.7\n")
    (d / "ts_nonnumber.txt").write_text("0.0\nnoon\n")
    (d / "ts_binary.txt").write_bytes(bytes(range(256)) * 4)
    (d / "depth_none").mkdir()
    (d / "depth_none" / "readme.txt").write_text("no images\n")
    (d / "notavideo.avi").write_bytes(evil)
    if not have_video_extra():
        (d / "clip.avi").write_text("a stand-in: OpenCV is not installed\n")
        return
    import cv2
    writer = cv2.VideoWriter(str(d / "clip.avi"), cv2.VideoWriter_fourcc(*"MJPG"), 30.0, (64, 48))
    for i in range(9):
        writer.write(np.full((48, 64, 3), 40 + 10 * i, np.uint8))
    writer.release()
    for name, image in (("depth_count", [np.zeros((48, 64), np.uint16)] * 3),
                        ("depth_size", [np.zeros((24, 32), np.uint16)] * 9),
                        ("depth_colour", [np.zeros((48, 64, 3), np.uint8)] * 9)):
        (d / name).mkdir()
        for k, im in enumerate(image):
            cv2.imwrite(str(d / name / f"{k:04d}.png"), im)


# ---------------------------------------------------------------------------------------
# the cases: each app's BAD_INPUTS, declared beside its parser (apps/common.py's BadInput)


def app_modules() -> list:
    """The names of the apps (modules under apps/ with a ``main``), sorted."""
    import pkgutil

    import apps
    return sorted(m.name for m in pkgutil.iter_modules(apps.__path__)
                  if m.name != "common" and hasattr(importlib.import_module(f"apps.{m.name}"), "main"))


def cases() -> list:
    """Every app's declared bad inputs, as cases of the harness."""
    out = []
    for app in app_modules():
        for b in getattr(importlib.import_module(f"apps.{app}"), "BAD_INPUTS", ()):
            out.append(Case(app, list(b.argv), b.culprit, b.what, subprocess=b.subprocess,
                            needs_video=b.needs_video, forbidden=b.forbidden))
    return out


# ---------------------------------------------------------------------------------------
# round two's input files (issue 21): values that reach the physics, files that are not
# files, run folders, sizes, plain defects. Every case of round two (the apps' bad inputs
# whose ``what`` starts "r2:") failed on main at 8e6358a (docs/hardening.md has the
# before/after table).

# A system file's first line: a message may show a short excerpt (20 characters), never more.
SECRET = "root:x:0:0:root-user:SECRET-PART:/root:/bin/bash"


def _round_two_inputs(d: Path, ds, good_npz: dict, demo_text: str, evil: bytes) -> None:
    from classification.schema import CHANNELS
    # task scenarios whose values reach the physics
    peg = "scenario:\n  scene: !PegHoleScene\n    "
    for name, body in {"r2_nan_xy": peg + "block_xy: [.nan, .nan]\n",
                       "r2_huge_xy": peg + "block_xy: [1.0e+300, 1.0e+300]\n",
                       "r2_far_xy": peg + "block_xy: [3.0, 0.0]\n",
                       "r2_mass": peg + "peg_mass: 1.0e+300\n",
                       "r2_dissipation": peg + "hunt_crossley_dissipation: .inf\n",
                       "r2_facets": peg + "hole_facets: 100000000\n",
                       "r2_hint": peg + "peg_resolution_hint: 1.0e-7\n",
                       "r2_q0": "scenario:\n  robot:\n    q0: [0, -0.4, 0, -2.2, 0, 1.8, 20.0]\n",
                       "r2_contact": "scenario:\n  plant_config:\n    contact_model: bogus\n",
                       "r2_dt": "scenario:\n  plant_config:\n    time_step: 1.0e-7\n",
                       "r2_gain": "scenario:\n  controller:\n    translational_stiffness: 1.0e+12\n",
                       "r2_thresh_neg": "scenario:\n  substepper:\n    continue_threshold: -0.001\n",
                       "r2_thresh_nan": "scenario:\n  substepper:\n    continue_threshold: .nan\n",
                       "r2_substeps": "scenario:\n  substepper:\n    substeps_per_mm: 1.0e+9\n",
                       "r2_tolerance": "success_tolerance: .inf\n",
                       "r2_horizon": "horizon: 1000000000\n",
                       "r2_dup": "horizon: 3\nhorizon: 40\n",
                       "r2_deep": "[" * 100000 + "]" * 100000 + "\n"}.items():
        (d / f"{name}.yaml").write_text(body)
    (d / "r2_big.yaml").write_text("# padding\n" * 200000)                     # 2 MB
    (d / "r2_cal_deep.yaml").write_text("xyz: " + "[" * 100000 + "]" * 100000 + "\n")
    (d / "r2_cal_big.yaml").write_text("xyz: [0.6, 0, 0]\nrpy: [0, 0, 0]\n" + "# pad\n" * 400000)
    (d / "r2_cal_dup.yaml").write_text("xyz: [0.6, 0, 0]\nxyz: [0.6, 0, 0]\nrpy: [0, 0, 0]\n")
    # sweeps: a repeated value, a 1e7-point grid
    (d / "r2_sweep_repeat.yaml").write_text("grid:\n  td3.learning_rate: [0.001, 0.001]\n")
    (d / "r2_sweep_huge.yaml").write_text(
        "grid:\n  td3.learning_rate: [" + ", ".join(repr(1e-4 + 1e-8 * k) for k in range(4000)) + "]\n"
        "  td3.tau: [" + ", ".join(repr(1e-3 + 1e-7 * k) for k in range(2500)) + "]\n")
    # demonstrations whose task parameters are out of reach: 3 m away, at 1e300
    lines = demo_text.splitlines()
    header = lines[0].split(",")
    ix = header.index("obj_x")

    def shifted(name, f):
        rows = []
        for ln in lines[1:]:
            v = ln.split(",")
            v[ix] = repr(f(float(v[ix])))
            rows.append(",".join(v))
        (d / name).write_text("\n".join([lines[0]] + rows) + "\n")
    peg_demo = next(x for x in ds.demonstrations if x.label == "peg_in_hole")
    from classification.io_csv_npz import demonstration_to_csv_text
    lines = demonstration_to_csv_text(peg_demo).splitlines()
    shifted("r2_demo_far.csv", lambda v: v + 3.0)
    shifted("r2_demo_huge.csv", lambda v: 1e300)
    shifted("r2_demo_x1000.csv", lambda v: v * 1000.0)
    # files that are not files; a link to a "system file" whose first line must not be echoed
    for name in ("r2_fifo.yaml", "r2_fifo.csv", "r2_fifo.txt", "r2_fifo.avi"):
        os.mkfifo(d / name)
    (d / "r2_secret.txt").write_text(SECRET + "\n" + SECRET + "\n")
    (d / "r2_passwd.csv").symlink_to(d / "r2_secret.txt")
    # sizes: a demonstration of more than an hour at 120 Hz; an NPZ that declares 1e10 samples
    (d / "r2_long.csv").write_text("t," + ",".join(CHANNELS) + "\n" + "0\n" * (120 * 3600 + 10))
    import zipfile
    from numpy.lib import format as npy
    with zipfile.ZipFile(d / "r2_declared.npz", "w") as z:
        for k, v in good_npz.items():
            if k != "values":
                with z.open(f"{k}.npy", "w") as f:
                    npy.write_array(f, np.asarray(v), allow_pickle=False)
        with z.open("values.npy", "w") as f:
            npy.write_array_header_1_0(f, {"descr": "<f8", "fortran_order": False, "shape": (10**10, 34)})
    arrays = dict(good_npz)
    arrays["values"] = arrays["values"] + 1e-3j
    np.savez(d / "r2_complex.npz", **arrays)
    # run folders whose links point out of them
    from training.config import TrainConfig, dump_train_config, replace
    tiny = replace(TrainConfig(), **{"td3.total_steps": 40, "td3.n_envs": 1, "td3.learning_starts": 20,
                                     "td3.checkpoint_every": 20, "td3.buffer_size": 500, "td3.batch_size": 16,
                                     "task.horizon": 4})
    (d / "r2_elsewhere").mkdir()
    for name in ("r2_linkrun", "r2_danglerun"):
        (d / name).mkdir()
        (d / name / "config.yaml").write_text(dump_train_config(tiny))
    (d / "r2_linkrun" / "checkpoints").symlink_to(d / "r2_elsewhere")
    (d / "r2_danglerun" / "progress.csv").symlink_to(d / "r2_nowhere" / "progress.csv")
    # model files: a MiniRocket of 1e9 kernels; an actor with NaN weights
    from classification.model_io import FORMAT, VERSION, read_meta
    meta, arrays = read_meta(d / "model_dtw.npz")
    meta = {**meta, "method": "minirocket", "params": {"num_kernels": 10**9}, "fitted_overrides": {}}
    np.savez(d / "r2_kernels.npz", format=np.array(FORMAT), version=np.array(VERSION),
             meta=np.array(json.dumps(meta)), **arrays)
    import torch
    from models.residual_actor import ResidualActor, save_actor
    actor = ResidualActor((8,))
    with torch.no_grad():
        next(actor.mu.parameters()).fill_(float("nan"))
    save_actor(actor, d / "r2_nanweights.pt")
    if not have_video_extra():
        return
    import cv2
    # a container that declares 1e6 fps: clip.avi with its AVI stream rate patched (OpenCV's
    # writer caps AVI at 600 fps): strh dwScale = 1, dwRate = 1e6; avih 1 us per frame
    import struct
    data = bytearray((d / "clip.avi").read_bytes())
    strh, avih = data.find(b"strh") + 8, data.find(b"avih") + 8
    struct.pack_into("<II", data, strh + 20, 1, 1000000)
    struct.pack_into("<I", data, avih, 1)
    (d / "r2_fast.avi").write_bytes(bytes(data))
    (d / "r2_depth8").mkdir()
    for k in range(9):
        cv2.imwrite(str(d / "r2_depth8" / f"{k:04d}.png"), np.full((48, 64), 100, np.uint8))
    track_header = "t,obj_x,obj_y,obj_z,obj_qw,obj_qx,obj_qy,obj_qz"
    (d / "r2_track_short.csv").write_text(track_header + "\n" + "\n".join(
        f"{k / 1000.0!r},0.1,0.0,0.02,1,0,0,0" for k in range(5)) + "\n")
    (d / "r2_track_x1000.csv").write_text(track_header + "\n" + "\n".join(
        f"{k / 120.0!r},100.0,0.0,20.0,1,0,0,0" for k in range(-2, 50)) + "\n")
    (d / "r2_track_huge.csv").write_text(track_header + "\n" + "\n".join(
        f"{k / 120.0!r},1e300,0.0,0.02,1,0,0,0" for k in range(-2, 50)) + "\n")


# ---------------------------------------------------------------------------------------
# running one case


def _snapshot(*folders) -> dict:
    out = {}
    for f in folders:
        for p in Path(f).rglob("*"):
            if p.is_file():
                st = p.stat()
                out[str(p)] = (st.st_size, st.st_mtime_ns)
    return out


def _argv(case: Case, inputs: Path, out: Path) -> list:
    return [a.replace("{in}", str(inputs)).replace("{out}", str(out)) for a in case.argv]


def _on_alarm(signum, frame):
    raise _Watchdog()


def run_case(case: Case, inputs: Path, out: Path, root: Path = ROOT, timeout_s: float | None = None) -> dict:
    """Run one case; returns {"outcome": ..., "rc": ..., "stderr": ..., "seconds": ...}.

    ``root``: another checkout to run the case against (always in a subprocess; used to
    measure a baseline), with ``timeout_s`` as its watchdog."""
    out.mkdir(parents=True, exist_ok=True)
    argv = _argv(case, inputs, out)
    before = _snapshot(inputs, out)
    t0 = time.perf_counter()
    rc, err, escaped, killed = None, "", None, False
    if case.subprocess or Path(root) != ROOT:
        env = {**os.environ, "PYTHONPATH": str(root), "D2A_CACHE_DIR": str(out.parent / "cache")}
        try:
            r = subprocess.run([sys.executable, "-m", f"apps.{case.app}"] + argv, cwd=root, capture_output=True,
                               text=True, timeout=timeout_s or WATCHDOG_S * 4, env=env)
            rc, err = r.returncode, r.stderr
        except subprocess.TimeoutExpired:
            rc, err = None, "timeout"
        killed = rc is not None and (rc < 0 or rc >= 128 and rc != 130)
    else:
        module = importlib.import_module(f"apps.{case.app}")
        buf_err, buf_out = io.StringIO(), io.StringIO()
        watch = threading.current_thread() is threading.main_thread()  # signals need the main thread
        if watch:
            old = signal.signal(signal.SIGALRM, _on_alarm)
            signal.setitimer(signal.ITIMER_REAL, WATCHDOG_S)
        try:
            with contextlib.redirect_stderr(buf_err), contextlib.redirect_stdout(buf_out):
                rc = module.main(argv)
        except _Watchdog:
            rc = "watchdog"
        except BaseException as e:  # noqa: BLE001 - anything escaping main is a finding
            escaped = e
        finally:
            if watch:
                signal.setitimer(signal.ITIMER_REAL, 0)
                signal.signal(signal.SIGALRM, old)
        err = buf_err.getvalue()
    seconds = time.perf_counter() - t0
    after = _snapshot(inputs, out)
    changed = sorted(k for k in after if before.get(k) != after[k])
    tmp_left = [k for k in after if k.endswith(".tmp") or "/.tmp" in k]
    marker = (inputs / "MARKER").exists()
    lines = [ln for ln in err.splitlines() if ln.strip() and not ln.startswith("warning:")]
    if killed:
        outcome = "crash"
    elif escaped is not None or "Traceback" in err or marker:
        outcome = "traceback"
    elif rc == 0 or rc == "watchdog" or rc is None:
        outcome = "accepted"
    elif rc != 2:
        outcome = "other"
    elif changed or tmp_left:
        outcome = "wrote"
    elif len(lines) != 1 or not lines[0].startswith("error: ") or case.culprit.lower() not in lines[0].lower() \
            or (case.forbidden and case.forbidden in err):
        outcome = "bad_message"
    else:
        outcome = "ok"
    return {"outcome": outcome, "rc": rc, "stderr": err.strip()[-600:], "seconds": seconds, "changed": changed[:5],
            "escaped": None if escaped is None else f"{type(escaped).__name__}: {escaped}", "marker": marker}


# ---------------------------------------------------------------------------------------
# the table


def table(results) -> str:
    apps = sorted({c.app for c, _ in results})
    rows = ["| app | inputs tried | refused as specified | crashes | tracebacks | nonsense accepted | "
            "other findings |", "|---|---|---|---|---|---|---|"]
    tot = dict(n=0, ok=0, crash=0, traceback=0, accepted=0, other=0)
    for app in apps:
        rs = [r for c, r in results if c.app == app]
        n = dict(n=len(rs), ok=sum(r["outcome"] == "ok" for r in rs),
                 crash=sum(r["outcome"] == "crash" for r in rs),
                 traceback=sum(r["outcome"] == "traceback" for r in rs),
                 accepted=sum(r["outcome"] == "accepted" for r in rs))
        n["other"] = n["n"] - n["ok"] - n["crash"] - n["traceback"] - n["accepted"]
        for k in tot:
            tot[k] += n[k]
        rows.append(f"| {app} | {n['n']} | {n['ok']} | {n['crash']} | {n['traceback']} | {n['accepted']} | "
                    f"{n['other']} |")
    rows.append(f"| **all** | {tot['n']} | {tot['ok']} | {tot['crash']} | {tot['traceback']} | {tot['accepted']} | "
                f"{tot['other']} |")
    return "\n".join(rows)


def main(argv=None) -> int:
    """``python tests/fuzz_apps.py``: every case, the table. ``--root DIR --only TEXT...``:
    the cases whose id contains one of the TEXTs, against the checkout DIR (a baseline),
    each in a subprocess with a 20 s watchdog."""
    import argparse
    import tempfile
    p = argparse.ArgumentParser(prog="python tests/fuzz_apps.py")
    p.add_argument("--root", type=Path, default=ROOT)
    p.add_argument("--only", nargs="+")
    args = p.parse_args(argv)
    os.environ.setdefault("MPLBACKEND", "Agg")
    chosen = [c for c in cases() if not args.only or any(t in c.id() for t in args.only)]
    if not have_video_extra():
        skipped = [c for c in chosen if c.needs_video]
        chosen = [c for c in chosen if not c.needs_video]
        if skipped:
            print(f"{len(skipped)} cases skipped: they open a video and the [video] extra cannot be imported",
                  file=sys.stderr)
    with tempfile.TemporaryDirectory() as tmp:
        os.environ["D2A_CACHE_DIR"] = str(Path(tmp) / "cache")
        inputs = make_inputs(Path(tmp) / "in")
        results = []
        t0 = time.perf_counter()
        for i, case in enumerate(chosen):
            r = run_case(case, inputs, Path(tmp) / "out" / str(i), root=args.root.resolve(),
                         timeout_s=None if args.root.resolve() == ROOT else 20.0)
            if args.root.resolve() != ROOT:
                print(f"{r['outcome']:>11s}  rc={r['rc']}  {case.id()}  "
                      f"{(r['stderr'].splitlines() or [''])[-1][:120]}")
            results.append((case, r))
            if r["outcome"] != "ok":
                print(f"{r['outcome']:>11s}  {case.id()}  rc={r['rc']}  {r['escaped'] or r['stderr'][-300:]}",
                      file=sys.stderr)
        print(table(results))
        print(f"\n{len(results)} inputs in {time.perf_counter() - t0:.1f} s "
              f"({sum(c.subprocess for c, _ in results) if args.root.resolve() == ROOT else len(results)} "
              "in a subprocess)")
    return 0 if all(r["outcome"] == "ok" for _, r in results) else 1


if __name__ == "__main__":
    sys.exit(main())
