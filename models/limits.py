"""Physical and size limits of every value the library receives, each with its reason.

One place for the ranges the typed configs' ``validate()`` check (scenes, the scenario,
the task configs), the sizes the readers enforce and the parameters a demonstration
yields. A value outside its range is refused with ``ValueError`` naming the field, the
value, the range and this reason, before a plant or a scene is built: a NaN or a 1e300
position reaches Drake's geometry code and ends in a segfault, an unreachable target in
an IK failure, a 1e-7 s time step or 1e9 substeps per mm in a run that never ends.

The ranges are orders of magnitude around the real parts (the Panda, a peg of
aluminium, a steel nut, a wooden support), wide enough for every shipped scenario and
study, narrow enough that the solver and the 1 kHz loop stay within what they handle.
Nothing here imports Drake.
"""

from __future__ import annotations

import dataclasses
import math
from typing import NamedTuple

import numpy as np


class Limit(NamedTuple):
    lo: float
    hi: float
    unit: str
    why: str


# --- the robot and its workspace ---------------------------------------------------------
#: Horizontal distance of a table-top target from the Panda's base axis (m).
REACH_XY = Limit(0.25, 0.80, "m", "where the Panda (855 mm reach) holds its hand pointing down "
                                  "over a table-top object (main performed a pick-and-place "
                                  "placed 0.753 m out); nearer is inside its own base")
#: Height of a demonstrated target above the table (m).
REACH_Z = Limit(-0.05, 0.5, "m", "a table-top object the hand reaches pointing down")
#: The Panda's joint limits (rad), Franka's datasheet (the URDF's values).
Q_MIN = (-2.8973, -1.7628, -2.8973, -3.0718, -2.8973, -0.0175, -2.8973)
Q_MAX = (2.8973, 1.7628, 2.8973, -0.0698, 2.8973, 3.7525, 2.8973)
#: The Panda hand's payload (kg).
PAYLOAD = Limit(1e-3, 3.0, "kg", "the Panda's 3 kg payload; lighter than a gram is no part")

# --- parts ------------------------------------------------------------------------------
LENGTH = Limit(1e-3, 0.5, "m", "parts the Panda hand holds or works on, 1 mm to 0.5 m")
CLEARANCE = Limit(1e-5, 0.05, "m", "a peg fits its hole with 10 um to 50 mm of radial clearance")
DENSITY = Limit(100.0, 25000.0, "kg/m^3", "foam (100) to tungsten (19300)")
MODULUS = Limit(1e4, 1e12, "Pa", "hydroelastic modulus: soft rubber (1e4) to steel (2e11)")
POINT_STIFFNESS = Limit(1e2, 1e10, "N/m", "point-contact stiffness the discrete solver resolves")
DISSIPATION = Limit(0.0, 1e3, "s/m", "Hunt-Crossley dissipation (real contacts 0.1 to 50 s/m)")
FRICTION = Limit(0.0, 2.0, "", "Coulomb friction of real material pairs (ice 0.02, rubber 1.2)")
POINT_RADIUS = Limit(1e-5, 0.01, "m", "a pad's contact point radius")

# --- meshes (how fine the geometry is tessellated) --------------------------------------
RESOLUTION_HINT = Limit(5e-4, 0.05, "m", "a mesh finer than 0.5 mm has millions of tetrahedra "
                                         "and takes minutes to build")
HOLE_FACETS = Limit(16, 1024, "", "a hole's polygon: 16 facets is coarse, 1024 is smooth to 1 um "
                                  "at 60 mm, more only slows contact queries")

# --- time and the loop --------------------------------------------------------------------
TIME_STEP = Limit(1e-4, 1e-2, "s", "the discrete SAP/TAMSI step: below 0.1 ms a second takes "
                                   "10^4 solves; the 1 kHz control loop needs <= 10 ms")
SUBSTEPS_PER_MM = Limit(0.1, 1000.0, "1/mm", "1000 set-points per mm are 10 000 per 10 mm step, "
                                            "10 simulated seconds per step at 1 ms a tick")
TICKS_PER_SUBSTEP = Limit(1, 1000, "", "ticks of the 1 kHz loop per set-point (1 s)")
SETTLE_TICKS = Limit(0, 10000, "", "ticks to settle after a step (10 s at 1 kHz)")
MAX_TRANSLATION = Limit(1e-4, 1.0, "m", "a learning step's clip, 0.1 mm to a transport across the Panda's workspace in one move (1 m)")
CONTINUE_THRESHOLD = Limit(0.0, 1.0, "m", "tracking error under which the sub-stepper goes on "
                                          "from its last goal; 1 m (beyond any error): always")
HORIZON = Limit(1, 100000, "", "learning steps per episode (a day of simulation at most)")

# --- gains ----------------------------------------------------------------------------------
#: Acceleration-level stiffness (s^-2): sqrt(1e5) = 316 rad/s keeps the explicit 1 kHz loop
#: (stable below 2 / dt = 2000 rad/s) a factor of six away from instability.
IMPEDANCE_STIFFNESS = Limit(0.0, 1e5, "s^-2", "stable in the 1 kHz loop (omega*dt < 0.32)")
NULLSPACE_STIFFNESS = Limit(0.0, 1e4, "s^-2", "the nullspace task, below the main task's gains")
DAMPING_RATIO = Limit(0.1, 10.0, "", "from under-damped to heavily over-damped")
TORQUE_RATE = Limit(1.0, 1e5, "N m/s", "the Panda's own limit is 1000 N m/s")
FINGER_FORCE = Limit(0.0, 140.0, "N", "the Panda hand: 70 N continuous, 140 N peak")
FINGER_STIFFNESS = Limit(0.0, 1e5, "N/m", "a 15 g finger at 1 ms: sqrt(k/m) * dt < 2.6")
#: A 1 ms loop on a 15 g finger goes unstable above m / dt = 15 N s/m.
FINGER_DAMPING = Limit(0.0, 15.0, "N s/m", "a 15 g finger in a 1 ms loop is unstable above 15")
TOLERANCE = Limit(0.0, 0.1, "m", "a success tolerance larger than 10 cm accepts anything")

# --- names Drake accepts --------------------------------------------------------------------
CONTACT_MODELS = ("point", "hydroelastic", "hydroelastic_with_fallback")
CONTACT_APPROXIMATIONS = ("", "tamsi", "sap", "similar", "lagged")

#: A position in a demonstration (m, any of its frames: table, camera).
MAX_ABS_POSITION = Limit(-10.0, 10.0, "m", "a table-top recording spans a metre; beyond 10 m is a "
                                           "unit error (mm read as m) or garbage")

#: Frame rate of a video container without sidecar timestamps (Hz).
MAX_VIDEO_FPS = 1000.0     # high-speed cameras aside, more is a broken header (1e6 fps seen)
#: Share of a video's frames the object track must cover.
MIN_TRACK_COVERAGE = 0.5   # a track covering 5 of 189 frames is the wrong track or clock offset

# --- sizes of what the readers take -------------------------------------------------------
#: Samples of one demonstration: an hour at 120 Hz (the synthetic ones have ~200).
MAX_SAMPLES = 120 * 3600
#: Values of one data set (NPZ or .ts archive): 10^8 float64 = 800 MB.
MAX_DATASET_VALUES = 10**8
#: Points of a sweep grid (trials before seeds): each trains for minutes to hours.
MAX_GRID_POINTS = 10000
#: Kernels of a MiniRocket model (the default is 10 000, sktime's maximum useful 50 000).
MAX_KERNELS = 100000
#: Parameters of a stored classifier (model files): sizes that would run for hours.
MODEL_PARAMS = {
    "num_kernels": Limit(84, MAX_KERNELS, "", "MiniRocket: 84 is its minimum, the default 10 000"),
    "n_estimators": Limit(1, 5000, "", "TSF trees: the default is 200"),
}
_MB = 1 << 20
#: Largest file of each kind a reader takes (bytes; d2a_io.inputs.check_input_file), and why.
MAX_FILE_BYTES = {
    # a demonstration: an hour at 120 Hz of 34 channels as CSV text is ~300 MB
    "demonstration": 512 * _MB,
    # a data set (NPZ, .ts archive, labels.csv): the synthetic sets are a few MB
    "dataset": 1024 * _MB,
    # YAML: a scenario, a training config, a sweep spec, a calibration are a few KB
    "yaml": 1 * _MB,
    # a model file (classifier NPZ, actor .pt): the shipped ones are < 10 MB
    "model": 256 * _MB,
    # a motion-capture track or timestamps CSV: an hour at 1 kHz is ~150 MB
    "track": 512 * _MB,
    # a video container: an hour of 1080p H.264 is a few GB
    "video": 16 * 1024 * _MB,
    # anything else the apps read (a trajectory CSV, text)
    "data": 512 * _MB,
}
MAX_YAML_BYTES = MAX_FILE_BYTES["yaml"]
#: Nesting of a YAML document: a scenario nests 5 deep; 64 stops a recursion bomb.
MAX_YAML_DEPTH = 64


def check(owner: str, name: str, value, limit: Limit, *, integer: bool = False):
    """``value`` (a number) within ``limit``; ValueError naming ``owner.name`` otherwise."""
    where = f"{owner}.{name}" if owner else name
    ok = isinstance(value, (int, float, np.integer, np.floating)) and not isinstance(value, bool)
    if ok:
        v = float(value)
        ok = math.isfinite(v) and limit.lo <= v <= limit.hi and (not integer or v == int(v))
    if not ok:
        unit = f" {limit.unit}" if limit.unit else ""
        kind = "an integer" if integer else "a finite number"
        raise ValueError(f"{where} = {value!r}: must be {kind} in [{limit.lo:g}, {limit.hi:g}]{unit} "
                         f"({limit.why})")
    return value


def check_xy(owner: str, name: str, xy) -> None:
    """A table-top position (x, y) in the world (m): finite, within the Panda's reach."""
    where = f"{owner}.{name}" if owner else name
    try:
        v = np.asarray(xy, dtype=float).reshape(-1)
    except (TypeError, ValueError):
        raise ValueError(f"{where} = {xy!r}: must be numbers (m)") from None
    if v.size < 2 or not np.all(np.isfinite(v)):
        raise ValueError(f"{where} = {list(xy)!r}: must be finite (x, y) in m")
    r = math.hypot(v[0], v[1])
    if not REACH_XY.lo <= r <= REACH_XY.hi:
        raise ValueError(f"{where} = ({v[0]:.4g}, {v[1]:.4g}) m is {r:.3g} m from the Panda's base: "
                         f"out of reach; the reach is {REACH_XY.lo:g} to {REACH_XY.hi:g} m "
                         f"({REACH_XY.why})")


def check_q0(owner: str, q0) -> None:
    """An arm configuration: 7 finite joint angles within the Panda's joint limits (rad)."""
    try:
        q = np.asarray(q0, dtype=float).reshape(-1)
    except (TypeError, ValueError):
        raise ValueError(f"{owner}.q0 = {q0!r}: must be 7 joint angles (rad)") from None
    if q.size != 7 or not np.all(np.isfinite(q)):
        raise ValueError(f"{owner}.q0 = {list(q0)!r}: must be 7 finite joint angles (rad)")
    for i, (v, lo, hi) in enumerate(zip(q, Q_MIN, Q_MAX)):
        if not lo <= v <= hi:
            raise ValueError(f"{owner}.q0[{i}] = {v:g} rad: outside joint {i + 1}'s limits "
                             f"[{lo:g}, {hi:g}] rad (Franka's datasheet)")


def check_finite(config, owner: str | None = None) -> None:
    """Every number in a (nested) dataclass is finite: NaN or inf in any field is refused,
    naming its dotted path. Lists and tuples of numbers are walked too."""
    owner = owner or type(config).__name__

    def walk(value, where):
        if isinstance(value, bool) or value is None or isinstance(value, str):
            return
        if isinstance(value, (int, float, np.integer, np.floating)):
            if not math.isfinite(float(value)):
                raise ValueError(f"{where} = {value!r}: must be finite")
            return
        if dataclasses.is_dataclass(value) and not isinstance(value, type):
            for f in dataclasses.fields(value):
                walk(getattr(value, f.name), f"{where}.{f.name}")
        elif isinstance(value, (list, tuple)):
            for i, v in enumerate(value):
                walk(v, f"{where}[{i}]")
        elif isinstance(value, np.ndarray) and value.dtype.kind in "fc":
            if not np.all(np.isfinite(value)):
                raise ValueError(f"{where}: must be finite (holds {value.ravel()[~np.isfinite(value.ravel())][0]})")

    walk(config, owner)


def check_plant_config(owner: str, p) -> None:
    """Drake's MultibodyPlantConfig: a time step the loop allows, contact names Drake knows,
    finite tolerances."""
    check(owner, "time_step", p.time_step, TIME_STEP)
    for name, allowed in (("contact_model", CONTACT_MODELS),
                          ("discrete_contact_approximation", CONTACT_APPROXIMATIONS)):
        v = getattr(p, name)
        if v not in allowed:
            raise ValueError(f"{owner}.{name} = {v!r}: choose one of {', '.join(repr(a) for a in allowed)}")
    for name in ("penetration_allowance", "stiction_tolerance"):
        v = getattr(p, name)
        if not (math.isfinite(v) and 0 < v <= 1.0):
            raise ValueError(f"{owner}.{name} = {v!r}: must be a finite number in (0, 1]")


def check_task_parameters(params, what: str = "demonstration") -> None:
    """Task parameters from a demonstration (classification.task_parameters, world frame):
    every pose finite and within the Panda's reach, every number finite. Refused before any
    scene is built (a NaN or 1e300 hole reaches the geometry code, a hole 3 m away the IK)."""
    if params is None:
        return
    for f in dataclasses.fields(params):
        v = getattr(params, f.name)
        name = f"{what} {f.name}"
        if hasattr(v, "position"):
            p = np.asarray(v.position, dtype=float)
            if not (np.all(np.isfinite(p)) and math.isfinite(float(v.yaw))):
                raise ValueError(f"{name}: position {p.tolist()} m / yaw {v.yaw} rad must be finite")
            check_xy("", f"{name} position", p[:2])
            check("", f"{name} height", float(p[2]), REACH_Z)
        elif isinstance(v, (int, float, np.ndarray, np.floating)):
            a = np.asarray(v, dtype=float)
            if not np.all(np.isfinite(a)):
                raise ValueError(f"{name} = {a.tolist()}: must be finite")
