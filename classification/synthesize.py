"""Seeded synthesis of realistic demonstrations of the three tasks (thesis section 5.1).

A demonstration is generated from a small kinematic model of one human hand and one
object, sampled the way the thesis recorded it. The modelling assumptions, each from the
thesis's protocol or from typical figures of the sensors and of human reaching, are:

Scene and sensors
* The camera (Azure Kinect + MediaPipe) looks straight down from 0.40 m above the table
  (thesis 5.1). Landmarks are in the camera frame: x_c = x_table, y_c = -y_table,
  z_c = 0.40 - z_table (depth). It runs at 30 Hz with +-2 ms timestamp jitter and drops
  2 % of the frames.
* Motion capture (OptiTrack) gives the object pose in the table frame at 120 Hz; as in the
  thesis the object is sampled only at image timestamps (the latest mocap sample before
  each image). Noise: 0.3 mm in position, 0.1 degree in orientation.
* MediaPipe landmark noise, larger in depth than in the image plane: per coordinate white
  noise of 1.5 mm (x, y) and 6 mm (z) plus a correlated component (AR(1), rho = 0.8) of
  1 mm / 4 mm and a per-frame common depth offset of 2 mm. Per demonstration a Poisson
  number (mean 1) of dropouts of 1-4 frames (all landmarks NaN: the hand was not found),
  of swaps (mean 0.3, 1-3 frames, thumb tip and index tip exchanged) and of single-landmark
  outliers (mean 0.5, 1-2 cm).

Human
* The hand is a 9-landmark template (wrist, thumb CMC/MCP/IP/TIP, index MCP/PIP/DIP/TIP)
  of an average adult hand, blended between an open hand (10 cm between the tips) and a
  pinch; scaled by a hand size factor N(1, 0.07) clipped to [0.85, 1.15]; mirrored for a
  left hand (``left_handed_fraction``, default 0.1, about the share of left-handers).
  Its pose is given by the point between the tips ("pinch point"), a yaw about the
  vertical and a downward pitch (30-70 degrees: back of the hand to the camera, fingers
  exposed, as the thesis asked of its demonstrators).
* Movements between key poses follow minimum-jerk profiles (Flash & Hogan 1985) with a
  lateral bow of up to 4 cm on the long moves; the person's overall pace is log-normal
  (sigma 0.2) and each segment varies by a further +-25 %; pauses of 0.1-0.6 s occur
  between segments with probability 0.25; physiological tremor of 0.3 mm at 8-12 Hz.
* The hand starts 6-18 cm above the table and lifts the object by 4-10 cm: with the wrist
  up to 13 cm above the fingertips, that keeps the hand below a camera 40 cm up.
* The object (a peg 5-7 cm long, 2.5-4 cm wide) is grasped at its top with thumb and
  index; while held, it hangs rigidly below the pinch point, turns with the hand's yaw and
  swings back by 0.1 rad per m/s of horizontal hand speed.

Tasks (section 5.1: start at a random place, random height - possibly stacked on another
object - and random direction; reach, grasp, transport, then)
* pick-and-place: put it down at a random place and height, release, withdraw;
* peg-in-hole: hover above a hole, align with 2-4 decaying corrections of a few mm, descend
  slowly (1-2.5 cm/s) by the hole depth (3-4.5 cm) with 1-3 small corrections and possibly
  a short jam, release, withdraw;
* screw: align above a threaded hole, then 3-6 twists of 60-110 degrees (clockwise seen
  from above, the object turning with the hand and sinking by the thread pitch of 2-5 mm
  per turn), each followed by a regrasp (open a little, turn back, close), release,
  withdraw.

Motion-capture dropouts (off by default, ``mocap_dropout_rate``): a Poisson number of
runs of 3-15 image frames (0.1-0.5 s) during which the tracker has lost the object and the
recorder repeats its last pose (a held value, which the readers accept); drawn after every
other random number, so the default set is the same with and without this option.

Ground truth: :func:`synthesize_with_truth` also returns the task parameters the script
used (:mod:`classification.task_parameters` types, table frame): the object's noise-free
pose at the first and the last motion-capture tick (pick; place, hole or screw end pose)
and, for screw, the sum of the twists in turns (negative: clockwise seen from above).

Nothing here was adjusted after looking at any classifier's accuracy.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.spatial.transform import Rotation

from .schema import CHANNELS, Dataset, Demonstration
from .labels import LABELS as TASKS
from .task_parameters import ObjectPose, PegInHoleParameters, PickAndPlaceParameters, ScrewParameters

CAMERA_HEIGHT = 0.40
CAMERA_RATE = 30.0
MOCAP_RATE = 120.0

# hand template: landmarks relative to the pinch point, hand frame (x: wrist -> fingers,
# y: thumb side of a right hand, z: back of the hand), metres; open hand and pinch
_OPEN = np.array([
    [-0.140, 0.000, 0.010],   # wrist
    [-0.100, 0.020, -0.005],  # thumb CMC
    [-0.070, 0.050, -0.010],  # thumb MCP
    [-0.045, 0.065, -0.012],  # thumb IP
    [-0.020, 0.080, -0.012],  # thumb TIP
    [-0.060, -0.010, 0.020],  # index MCP
    [-0.020, -0.012, 0.020],  # index PIP
    [0.005, -0.013, 0.018],   # index DIP
    [0.025, -0.014, 0.015],   # index TIP
])
_PINCH = np.array([
    [-0.140, 0.000, 0.010],
    [-0.100, 0.020, -0.005],
    [-0.065, 0.035, -0.010],
    [-0.035, 0.030, -0.008],
    [0.000, 0.003, 0.000],
    [-0.060, -0.010, 0.020],
    [-0.030, -0.012, 0.025],
    [-0.012, -0.008, 0.012],
    [0.000, -0.003, 0.000],
])
_TIP_GAP_OPEN = float(np.linalg.norm(_OPEN[4] - _OPEN[8]))
_TIP_GAP_PINCH = float(np.linalg.norm(_PINCH[4] - _PINCH[8]))


@dataclass(frozen=True)
class SynthesisConfig:
    """Knobs of the generator (defaults: the assumptions of the module docstring)."""

    n_per_class: int = 31
    left_handed_fraction: float = 0.1
    landmark_noise_xy: float = 0.0015
    landmark_noise_z: float = 0.006
    dropout_rate: float = 1.0
    swap_rate: float = 0.3
    outlier_rate: float = 0.5
    frame_drop: float = 0.02
    mocap_noise_pos: float = 0.0003
    mocap_noise_deg: float = 0.1
    mocap_dropout_rate: float = 0.0
    tasks: tuple = TASKS


def _minjerk(tau):
    tau = np.clip(tau, 0.0, 1.0)
    return tau ** 3 * (10 - 15 * tau + 6 * tau * tau)


class _Script:
    """Piecewise minimum-jerk key poses of the hand: pinch point p, yaw, pitch, aperture."""

    def __init__(self, p, yaw, pitch, aperture):
        self.t = [0.0]
        self.state = [np.array([*p, yaw, pitch, aperture], dtype=float)]
        self.bump = [np.zeros(3)]
        self.attached = [False]  # attachment during the segment ending at this key

    @property
    def last(self):
        return self.state[-1].copy()

    def move(self, T, p=None, yaw=None, pitch=None, aperture=None, attached=None, bump=None):
        s = self.last
        if p is not None:
            s[:3] = p
        if yaw is not None:
            s[3] = yaw
        if pitch is not None:
            s[4] = pitch
        if aperture is not None:
            s[5] = aperture
        self.t.append(self.t[-1] + float(T))
        self.state.append(s)
        self.bump.append(np.zeros(3) if bump is None else np.asarray(bump, float))
        self.attached.append(self.attached[-1] if attached is None else bool(attached))

    def evaluate(self, t):
        t = np.asarray(t, float)
        keys = np.asarray(self.t)
        S = np.asarray(self.state)
        B = np.asarray(self.bump)
        seg = np.clip(np.searchsorted(keys, t, side="right"), 1, len(keys) - 1)
        t0, t1 = keys[seg - 1], keys[seg]
        tau = np.clip((t - t0) / np.maximum(t1 - t0, 1e-9), 0.0, 1.0)
        s = _minjerk(tau)[:, None]
        out = S[seg - 1] + (S[seg] - S[seg - 1]) * s
        out[:, :3] += B[seg] * np.sin(np.pi * tau)[:, None]
        att = np.asarray(self.attached)[seg]
        return out, att

    @property
    def duration(self):
        return self.t[-1]


def _hand_rotation(yaw, pitch):
    """R_WH = Rz(yaw) Ry(pitch): pitch > 0 points the fingers down."""
    return Rotation.from_euler("ZY", np.stack([yaw, pitch], axis=-1)).as_matrix()


def _landmarks_world(state, size, left):
    """(n, 9, 3) landmark positions in the table frame."""
    a = np.clip(state[:, 5], 0.0, 1.0)[:, None, None]
    tmpl = (1 - a) * _OPEN[None] + a * _PINCH[None]
    tmpl = tmpl * size
    if left:
        tmpl = tmpl * np.array([1.0, -1.0, 1.0])
    R = _hand_rotation(state[:, 3], state[:, 4])
    return state[:, None, :3] + np.einsum("nij,nkj->nki", R, tmpl)


def _table_to_camera(p):
    out = np.empty_like(p)
    out[..., 0] = p[..., 0]
    out[..., 1] = -p[..., 1]
    out[..., 2] = CAMERA_HEIGHT - p[..., 2]
    return out


def _aperture_for(width, size):
    """Blend factor whose tip gap equals the object width."""
    gap_open = _TIP_GAP_OPEN * size
    gap_pinch = _TIP_GAP_PINCH * size
    return float(np.clip((gap_open - width) / (gap_open - gap_pinch), 0.0, 1.0))


def _random_place(rng, avoid=None, min_dist=0.08):
    for _ in range(100):
        xy = np.array([rng.uniform(-0.15, 0.15), rng.uniform(-0.10, 0.12)])
        if avoid is None or np.linalg.norm(xy - avoid) >= min_dist:
            return xy
    return xy


def _script_task(task, rng, size, pace):
    """Build the key-pose script; returns (script, object dict)."""
    def dur(nominal):
        return nominal * pace * rng.uniform(0.8, 1.25)

    h_obj = rng.uniform(0.05, 0.07)
    width = rng.uniform(0.025, 0.04)
    grip = _aperture_for(width, size)
    stack = rng.choice([0.0, 0.0, 0.03, 0.05])
    start_xy = _random_place(rng)
    yaw0 = rng.uniform(-np.pi, np.pi)
    top0 = np.array([*start_xy, stack + h_obj])
    # the person sits at -y; the hand comes from a random direction on that side
    yaw_base = np.pi / 2 + rng.normal(0, np.deg2rad(20))
    direction = rng.uniform(-np.pi, 0.0)
    dist0 = rng.uniform(0.15, 0.35)
    p_start = top0 + np.array([dist0 * np.cos(direction), dist0 * np.sin(direction), 0.0])
    p_start[2] = rng.uniform(0.06, 0.18)  # the camera is only 0.40 m up
    pitch_reach = np.deg2rad(rng.uniform(20, 40))
    pitch_grasp = np.deg2rad(rng.uniform(45, 70))
    S = _Script(p_start, yaw_base + rng.normal(0, np.deg2rad(15)), pitch_reach, rng.uniform(0.2, 0.6))

    def pause():
        if rng.random() < 0.25:
            S.move(rng.uniform(0.1, 0.6))

    def bow(a, b):
        d = np.asarray(b, float) - np.asarray(a, float)
        perp = np.cross(d, [0, 0, 1.0])
        nrm = np.linalg.norm(perp)
        if nrm < 1e-9:
            return np.zeros(3)
        return perp / nrm * rng.uniform(-0.04, 0.04) + np.array([0, 0, rng.uniform(0, 0.03)])

    S.move(rng.uniform(0.2, 0.8))  # recording starts before the motion
    pre = top0 + np.array([0, 0, rng.uniform(0.04, 0.08)])
    yaw_grasp = yaw_base + rng.normal(0, np.deg2rad(25))
    S.move(dur(np.linalg.norm(pre - p_start) / 0.4 + 0.3), p=pre, yaw=yaw_grasp, pitch=pitch_grasp,
           aperture=rng.uniform(0.0, 0.15), bump=bow(p_start, pre))
    pause()
    S.move(dur(0.6), p=top0)
    S.move(dur(0.35), aperture=grip)
    S.move(0.0, attached=True)
    pause()
    lift = rng.uniform(0.04, 0.10)
    S.move(dur(0.6), p=S.last[:3] + np.array([0, 0, lift]))
    obj = dict(h=h_obj, width=width, yaw0=yaw0, yaw_grasp=yaw_grasp, top0=top0, grip=grip, twists=[])

    def transport_to(xy, z_above):
        a = S.last[:3]
        b = np.array([*xy, z_above])
        S.move(dur(np.linalg.norm(b - a) / 0.35 + 0.3), p=b, yaw=S.last[3] + rng.normal(0, np.deg2rad(20)),
               bump=bow(a, b))

    def release_and_withdraw():
        S.move(dur(0.3), aperture=rng.uniform(0.1, 0.3), attached=False)
        S.move(dur(0.6), p=S.last[:3] + np.array([rng.normal(0, 0.02), rng.normal(-0.02, 0.02), rng.uniform(0.05, 0.10)]),
               pitch=pitch_reach)
        S.move(rng.uniform(0.3, 0.8))

    if task == "pick_and_place":
        xy = _random_place(rng, avoid=start_xy)
        support = rng.choice([0.0, 0.0, 0.03, 0.05])
        transport_to(xy, support + h_obj + lift)
        pause()
        S.move(dur(0.8), p=np.array([*xy, support + h_obj]))
        release_and_withdraw()
    elif task == "peg_in_hole":
        xy = _random_place(rng, avoid=start_xy)
        fixture = rng.uniform(0.02, 0.04)
        depth = rng.uniform(0.03, 0.045)
        entry = fixture + h_obj  # pinch height when the peg's tip is at the hole
        transport_to(xy, entry + rng.uniform(0.03, 0.05))
        n_corr = rng.integers(2, 5)
        for k in range(n_corr):
            err = rng.normal(0, 0.004, size=2) * (0.5 ** k)
            z = entry + (0.02 * (1 - (k + 1) / n_corr)) + 0.003
            S.move(dur(0.45), p=np.array([xy[0] + err[0], xy[1] + err[1], z]))
        S.move(dur(0.3), p=np.array([*xy, entry]))
        speed = rng.uniform(0.01, 0.025)
        n_steps = rng.integers(1, 4)
        z = entry
        for k in range(n_steps + 1):
            dz = depth / (n_steps + 1)
            z -= dz
            err = rng.normal(0, 0.0015, size=2) if k < n_steps else np.zeros(2)
            S.move(dur(dz / speed), p=np.array([xy[0] + err[0], xy[1] + err[1], z]))
            if rng.random() < 0.3:
                S.move(rng.uniform(0.2, 0.5))  # jam
        release_and_withdraw()
    elif task == "screw":
        xy = _random_place(rng, avoid=start_xy)
        fixture = rng.uniform(0.02, 0.04)
        entry = fixture + h_obj
        transport_to(xy, entry + rng.uniform(0.02, 0.04))
        for k in range(rng.integers(1, 3)):
            err = rng.normal(0, 0.003, size=2) * (0.5 ** k)
            S.move(dur(0.4), p=np.array([xy[0] + err[0], xy[1] + err[1], entry + 0.01]))
        S.move(dur(0.4), p=np.array([*xy, entry]))
        pitch_mm = rng.uniform(0.002, 0.005)
        z = entry
        n_twists = rng.integers(3, 7)
        for k in range(n_twists):
            turn = np.deg2rad(rng.uniform(60, 110))
            obj["twists"].append(-turn)  # yaw of the object about +z (rad)
            z -= pitch_mm * turn / (2 * np.pi)
            S.move(dur(0.7), p=np.array([*xy, z]), yaw=S.last[3] - turn)  # clockwise from above
            if k < n_twists - 1:
                S.move(dur(0.2), aperture=grip - rng.uniform(0.15, 0.3), attached=False)
                S.move(dur(0.45), p=np.array([*xy, z + 0.005]), yaw=S.last[3] + turn * rng.uniform(0.8, 1.0))
                S.move(dur(0.3), p=np.array([*xy, z]), aperture=grip)
                S.move(0.0, attached=True)
        release_and_withdraw()
    else:
        raise ValueError(f"unknown task {task!r}")
    return S, obj


def _object_track(S, obj, t_mocap):
    """Noise-free object pose at the mocap ticks: position (n, 3) m, rotation, yaw (n,) rad (T)."""
    state, att = S.evaluate(t_mocap)
    n = len(t_mocap)
    pos = np.empty((n, 3))
    yaw = np.empty(n)
    cur_pos = obj["top0"] - np.array([0, 0, obj["h"] / 2])
    cur_yaw = obj["yaw0"]
    rel_yaw = None
    for i in range(n):
        if att[i]:
            if rel_yaw is None:
                rel_yaw = cur_yaw - state[i, 3]
            cur_pos = state[i, :3] - np.array([0, 0, obj["h"] / 2])
            cur_yaw = state[i, 3] + rel_yaw
        else:
            rel_yaw = None
        pos[i] = cur_pos
        yaw[i] = cur_yaw
    # swing: tilt against the horizontal velocity while carried
    vel = np.gradient(pos, t_mocap, axis=0)
    vel[:, 2] = 0.0
    tilt = 0.1 * np.cross(vel, [0.0, 0.0, 1.0]) * att[:, None]
    # smooth the tilt (the object's own inertia, ~0.1 s)
    k = 12
    ker = np.ones(k) / k
    tilt = np.stack([np.convolve(tilt[:, j], ker, mode="same") for j in range(3)], axis=1)
    rot = Rotation.from_rotvec(tilt) * Rotation.from_euler("Z", yaw[:, None])
    return pos, rot, yaw


def _truth(task, obj, pos, yaw):
    """The task parameters the script used (table frame), from the noise-free track."""
    pick = ObjectPose(pos[0], yaw[0])
    end = ObjectPose(pos[-1], yaw[-1])
    if task == "pick_and_place":
        return PickAndPlaceParameters(pick=pick, place=end)
    if task == "peg_in_hole":
        return PegInHoleParameters(pick=pick, hole=end)
    return ScrewParameters(pick=pick, end=end, turns=float(np.sum(obj["twists"]) / (2 * np.pi)))


def _hold_mocap_dropouts(obj_values, rng, rate):
    """Runs of 3-15 frames that repeat the last pose before them (a tracker that lost the object)."""
    n = len(obj_values)
    for _ in range(rng.poisson(rate)):
        i = int(rng.integers(1, n))
        obj_values[i:i + int(rng.integers(3, 16))] = obj_values[i - 1]
    return obj_values


def synthesize_demonstration(task: str, seed, config: SynthesisConfig = SynthesisConfig()) -> Demonstration:
    """One demonstration of ``task``; ``seed`` is an int or a numpy SeedSequence."""
    return synthesize_with_truth(task, seed, config)[0]


def synthesize_with_truth(task: str, seed, config: SynthesisConfig = SynthesisConfig()):
    """``(demonstration, parameters)``: the demonstration of :func:`synthesize_demonstration`
    (same seed, same values) and the task parameters it was scripted with (table frame)."""
    rng = np.random.default_rng(seed)
    size = float(np.clip(rng.normal(1.0, 0.07), 0.85, 1.15))
    left = bool(rng.random() < config.left_handed_fraction)
    pace = float(np.exp(rng.normal(0.0, 0.2)))
    S, obj = _script_task(task, rng, size, pace)
    T = S.duration
    # camera timestamps with jitter and dropped frames
    n_cam = int(np.floor(T * CAMERA_RATE)) + 1
    t_cam = np.arange(n_cam) / CAMERA_RATE + rng.uniform(-0.002, 0.002, n_cam)
    t_cam[0] = 0.0
    keep = rng.random(n_cam) >= config.frame_drop
    keep[0] = keep[-1] = True
    t_cam = np.sort(np.clip(t_cam[keep], 0.0, T))
    t_cam = t_cam[np.concatenate(([True], np.diff(t_cam) > 1e-4))]
    # hand landmarks at the image timestamps (tremor on the pinch point)
    state, _ = S.evaluate(t_cam)
    f_tr = rng.uniform(8, 12)
    state[:, :3] += 0.0003 * np.sin(2 * np.pi * f_tr * t_cam[:, None] + rng.uniform(0, 2 * np.pi, 3))
    lm = _table_to_camera(_landmarks_world(state, size, left))  # (n, 9, 3)
    n = len(t_cam)
    sig = np.array([config.landmark_noise_xy, config.landmark_noise_xy, config.landmark_noise_z])
    white = rng.normal(size=(n, 9, 3)) * sig
    ar = np.zeros((n, 9, 3))
    e = rng.normal(size=(n, 9, 3)) * (sig * 2.0 / 3.0) * np.sqrt(1 - 0.8 ** 2)
    for i in range(1, n):
        ar[i] = 0.8 * ar[i - 1] + e[i]
    lm = lm + white + ar
    lm[:, :, 2] += rng.normal(0, 0.002, size=(n, 1))
    for _ in range(rng.poisson(config.outlier_rate)):
        i = rng.integers(n)
        j = rng.integers(9)
        lm[i:i + rng.integers(1, 3), j] += rng.normal(0, 0.015, 3)
    for _ in range(rng.poisson(config.swap_rate)):
        i = rng.integers(n)
        L = rng.integers(1, 4)
        lm[i:i + L, [4, 8]] = lm[i:i + L, [8, 4]]
    hand = lm.reshape(n, 27)
    taken = np.zeros(n, dtype=bool)
    for _ in range(rng.poisson(config.dropout_rate)):
        i = int(rng.integers(1, max(2, n - 5)))
        L = int(rng.integers(1, 5))
        if taken[max(0, i - 1):i + L + 1].any():
            continue  # never merge two dropouts into a longer gap
        hand[i:i + L] = np.nan
        taken[i:i + L] = True
    # object from motion capture at 120 Hz, sampled at the image timestamps
    offset = rng.uniform(0, 1 / MOCAP_RATE)
    t_mocap = np.arange(offset - 1 / MOCAP_RATE, T + 1 / MOCAP_RATE, 1 / MOCAP_RATE)
    pos, rot, yaw = _object_track(S, obj, t_mocap)
    truth = _truth(task, obj, pos, yaw)
    pos = pos + rng.normal(0, config.mocap_noise_pos, pos.shape)
    rot = Rotation.from_rotvec(rng.normal(0, np.deg2rad(config.mocap_noise_deg), (len(t_mocap), 3))) * rot
    quat = rot.as_quat(scalar_first=True)
    for i in range(1, len(quat)):  # keep one hemisphere along the track
        if np.dot(quat[i], quat[i - 1]) < 0:
            quat[i] = -quat[i]
    idx = np.clip(np.searchsorted(t_mocap, t_cam, side="right") - 1, 0, len(t_mocap) - 1)
    obj_values = np.concatenate([pos[idx], quat[idx]], axis=1)
    if config.mocap_dropout_rate > 0:  # after every other draw: the default outputs are unchanged
        obj_values = _hold_mocap_dropouts(obj_values, rng, config.mocap_dropout_rate)
    values = np.concatenate([hand, obj_values], axis=1)
    assert values.shape[1] == len(CHANNELS)
    return Demonstration(t=t_cam - t_cam[0], values=values, label=task, source=f"synthetic:{task}"), truth


def synthesize_dataset(n_per_class: int | None = None, seed: int = 0,
                       config: SynthesisConfig = SynthesisConfig()) -> Dataset:
    """``n_per_class`` demonstrations of each task (default 31, 93 in all, like the thesis).

    Deterministic per seed; demonstration i of a task does not depend on ``n_per_class``.
    Landmark dropouts are NaN, as a recorder writes them; :func:`clean` fills them.
    """
    n = config.n_per_class if n_per_class is None else int(n_per_class)
    demos = []
    for ti, task in enumerate(config.tasks):
        for i in range(n):
            ss = np.random.SeedSequence([int(seed), ti, i])
            d = synthesize_demonstration(task, ss, config)
            d.source = f"synthetic:seed={seed}:{task}:{i}"
            demos.append(d)
    return Dataset(demos)


def clean(dataset: Dataset, max_gap=None) -> Dataset:
    """Validate every demonstration (fills the short dropouts) as a reader would."""
    import warnings

    from .schema import DEFAULT_MAX_GAP, DemonstrationWarning
    from .validation import validate

    out = []
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", DemonstrationWarning)
        for d in dataset.demonstrations:
            v = validate(d.t, d.values, d.channels, file=d.source, label=d.label,
                         max_gap=DEFAULT_MAX_GAP if max_gap is None else max_gap)
            v.source = d.source
            out.append(v)
    return Dataset(out)
