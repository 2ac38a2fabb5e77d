"""The Franka Panda arm and hand, made loadable by Drake.

The description comes from the PyPI package ``example-robot-data`` (franka_ros,
Apache-2.0). Drake rejects its ``.stl`` collision and ``.dae`` visual meshes, so
at first use they are converted with trimesh into ``.obj`` files in a cache
directory (deterministic, written once, atomically). Nothing third-party is
committed to this repository.
"""

from __future__ import annotations

import hashlib
import os
import re
import shutil
import sys
import tempfile
from pathlib import Path

import numpy as np

PACKAGE_NAME = "d2a_panda"
ARM_JOINTS = tuple(f"panda_joint{i}" for i in range(1, 8))
# Effort limits of panda.urdf (Nm); the URDF has no transmissions.
ARM_EFFORT_LIMITS = np.array([87.0, 87.0, 87.0, 87.0, 12.0, 12.0, 12.0])
ARM_VELOCITY_LIMITS = np.array([2.175, 2.175, 2.175, 2.175, 2.61, 2.61, 2.61])
# The Panda's datasheet (and libfranka's limits): joint angles (rad) and the
# torque rate (Nm/s) that libfranka's rate limiter enforces.
ARM_POSITION_LOWER = np.array([-2.8973, -1.7628, -2.8973, -3.0718, -2.8973, -0.0175, -2.8973])
ARM_POSITION_UPPER = np.array([2.8973, 1.7628, 2.8973, -0.0698, 2.8973, 3.7525, 2.8973])
ARM_TORQUE_RATE_LIMIT = 1000.0
# The rest of the datasheet's motion limits (libfranka's kMaxJointAcceleration,
# kMaxJointJerk, kMaxTranslationalVelocity ... in rate_limiting.h): joint
# acceleration (rad/s^2) and jerk (rad/s^3); the hand's Cartesian translation
# speed (m/s), acceleration (m/s^2), and rotation speed (rad/s), acceleration
# (rad/s^2). The tasks' motion (the sub-stepper's set-point speeds) is checked
# against these (diagrams.scenario.check_motion_limits).
ARM_ACCELERATION_LIMITS = np.array([15.0, 7.5, 10.0, 12.5, 15.0, 20.0, 20.0])
ARM_JERK_LIMITS = np.array([7500.0, 3750.0, 5000.0, 6250.0, 7500.0, 10000.0, 10000.0])
CARTESIAN_TRANSLATION_SPEED_LIMIT = 1.7
CARTESIAN_TRANSLATION_ACCELERATION_LIMIT = 13.0
CARTESIAN_ROTATION_SPEED_LIMIT = 2.5
CARTESIAN_ROTATION_ACCELERATION_LIMIT = 25.0
FINGER_JOINTS = ("panda_finger_joint1", "panda_finger_joint2")
# The fingers' rubber tips (panda.urdf): the finger joints' origin along the
# hand's z (m), the tip box's centre in each finger's frame and its size (m).
FINGER_JOINT_Z = 0.0584
FINGER_PAD_CENTRE = (0.0, 0.00758, 0.04525)
FINGER_PAD_SIZE = (0.0175, 0.0152, 0.0185)
#: The pads' centre along the hand's z (m): where a grasp holds an object.
FINGERTIP_Z = FINGER_JOINT_Z + FINGER_PAD_CENTRE[2]
MESH_NAMES = ("link0", "link1", "link2", "link3", "link4", "link5", "link6",
              "link7", "hand", "finger")
_CONVERTER_VERSION = "2"


def panda_description_dir() -> Path:
    """Folder of franka's panda_description inside example-robot-data."""
    rel = Path("cmeel.prefix/share/example-robot-data/robots/panda_description")
    for entry in sys.path:
        candidate = Path(entry) / rel
        if (candidate / "urdf" / "panda.urdf").is_file():
            return candidate
    raise FileNotFoundError(
        "example-robot-data is not installed (pip install example-robot-data)")


def cache_root() -> Path:
    """Cache directory: $D2A_CACHE_DIR, else $XDG_CACHE_HOME/demo2assembly."""
    if os.environ.get("D2A_CACHE_DIR"):
        return Path(os.environ["D2A_CACHE_DIR"])
    xdg = os.environ.get("XDG_CACHE_HOME") or str(Path.home() / ".cache")
    return Path(xdg) / "demo2assembly"


def _source_digest(src: Path) -> str:
    h = hashlib.sha256(_CONVERTER_VERSION.encode())
    for name in MESH_NAMES:
        for sub, ext in (("visual", "dae"), ("collision", "stl")):
            h.update((src / "meshes" / sub / f"{name}.{ext}").read_bytes())
    h.update((src / "urdf" / "panda.urdf").read_bytes())
    return h.hexdigest()[:16]


def _convert_meshes(src: Path, dst: Path) -> None:
    import trimesh
    from trimesh.exchange.obj import export_obj

    (dst / "meshes" / "visual").mkdir(parents=True)
    (dst / "meshes" / "collision").mkdir(parents=True)
    for name in MESH_NAMES:
        col = trimesh.load(src / "meshes" / "collision" / f"{name}.stl",
                           force="mesh")
        (dst / "meshes" / "collision" / f"{name}.obj").write_text(
            export_obj(col, include_normals=False, include_texture=False,
                       header=None))
        scene = trimesh.load(src / "meshes" / "visual" / f"{name}.dae",
                             force="scene")
        text, files = export_obj(scene, include_normals=True,
                                 include_texture=True, return_texture=True,
                                 mtl_name=f"{name}.mtl", header=None)
        (dst / "meshes" / "visual" / f"{name}.obj").write_text(text)
        for fname, data in sorted(files.items()):
            (dst / "meshes" / "visual" / fname).write_bytes(data)


def _rewrite_urdf(text: str) -> str:
    old = "package://example-robot-data/robots/panda_description/meshes/"
    new = f"package://{PACKAGE_NAME}/meshes/"
    text = re.sub(re.escape(old) + r"(visual|collision)/(\w+)\.(dae|stl)",
                  lambda m: f"{new}{m.group(1)}/{m.group(2)}.obj", text)
    # Drake ignores (and warns about) ROS-only tags.
    return re.sub(r"\s*<safety_controller[^>]*/>", "", text)


def ensure_panda_package(root: Path | None = None) -> Path:
    """Return the converted package folder, converting on first use only."""
    src = panda_description_dir()
    root = Path(root) if root is not None else cache_root()
    dst = root / f"{PACKAGE_NAME}_{_source_digest(src)}"
    if (dst / "package.xml").is_file():
        return dst
    root.mkdir(parents=True, exist_ok=True)
    tmp = Path(tempfile.mkdtemp(prefix=".tmp_panda_", dir=root))
    try:
        _convert_meshes(src, tmp)
        (tmp / "urdf").mkdir()
        (tmp / "urdf" / "panda.urdf").write_text(
            _rewrite_urdf((src / "urdf" / "panda.urdf").read_text()))
        shutil.copy(src / "LICENSE", tmp / "LICENSE")
        (tmp / "package.xml").write_text(
            f'<?xml version="1.0"?>\n<package format="2">\n  <name>{PACKAGE_NAME}'
            "</name>\n  <version>0.0.0</version>\n  <description>Panda "
            "converted from example-robot-data</description>\n  <maintainer "
            'email="none@example.com">none</maintainer>\n  <license>Apache-2.0'
            "</license>\n</package>\n")
        try:
            tmp.rename(dst)
        except OSError:  # another process won the race
            if not (dst / "package.xml").is_file():
                raise
    finally:
        if tmp.exists():
            shutil.rmtree(tmp, ignore_errors=True)
    return dst


def panda_urdf_text(package_dir: Path, finger_opening: float | None) -> str:
    """The converted URDF; with ``finger_opening`` (m) the fingers are welded
    open by that amount each (a rigid grasp), else they stay prismatic."""
    text = (package_dir / "urdf" / "panda.urdf").read_text()
    if finger_opening is None:
        return text
    for joint, sign in (("panda_finger_joint1", 1.0), ("panda_finger_joint2", -1.0)):
        pattern = (r'<joint name="%s" type="prismatic">(.*?)</joint>' % joint)
        y = sign * finger_opening
        replacement = (
            f'<joint name="{joint}" type="fixed">\n'
            f'        <parent link="panda_hand"/>\n'
            f'        <child link="panda_{"left" if sign > 0 else "right"}finger"/>\n'
            f'        <origin rpy="0 0 0" xyz="0 {y:.6f} 0.0584"/>\n    </joint>')
        text, n = re.subn(pattern, replacement, text, flags=re.S)
        if n != 1:
            raise RuntimeError(f"could not find {joint} in panda.urdf")
    return text


def AddPanda(plant, *, finger_opening: float | None = None,
             package_dir: Path | None = None):
    """Parse the Panda into ``plant``, weld its base to the world and add the
    arm actuators with the URDF effort limits (and the finger actuators when
    the fingers are prismatic). Returns the model instance."""
    from pydrake.math import RigidTransform
    from pydrake.multibody.parsing import Parser

    package_dir = package_dir or ensure_panda_package()
    parser = Parser(plant, "panda")
    parser.package_map().Add(PACKAGE_NAME, str(package_dir))
    (panda,) = parser.AddModelsFromString(
        panda_urdf_text(package_dir, finger_opening), "urdf")
    plant.WeldFrames(plant.world_frame(),
                     plant.GetFrameByName("panda_link0", panda), RigidTransform())
    for name, limit in zip(ARM_JOINTS, ARM_EFFORT_LIMITS):
        joint = plant.GetJointByName(name, panda)
        plant.AddJointActuator(name, joint, effort_limit=float(limit))
    if finger_opening is None:
        for name in FINGER_JOINTS:
            plant.AddJointActuator(name, plant.GetJointByName(name, panda),
                                   effort_limit=100.0)
    return panda
