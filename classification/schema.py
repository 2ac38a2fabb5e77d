"""The demonstration schema: timestamps plus 34 named channels, variable length.

A *demonstration* is one recording of a human performing one task. Each frame holds

* ``t``: time in seconds since the start of the recording (strictly increasing);
* 27 hand channels: the MediaPipe hand landmarks 0-8 (wrist, thumb CMC/MCP/IP/TIP,
  index MCP/PIP/DIP/TIP), each with ``x, y, z`` in metres in the **camera frame**
  (x right, y down in the image, z the depth away from the camera);
* 7 object channels from motion capture: position ``obj_x, obj_y, obj_z`` in metres in
  the **table frame** (z up, origin on the table surface) and the orientation quaternion
  ``obj_qw, obj_qx, obj_qy, obj_qz`` (unit norm, scalar first).

That is the thesis's state vector (H_p, O_p, O_o) in R^34 (section 4.1.1). This module
holds the channel names, the containers (:class:`Demonstration`, :class:`Dataset`) and the
error and warning types; :mod:`.validation` checks and repairs data, :mod:`.io_csv_npz`
reads and writes CSV files, data set folders and NPZ files, :mod:`.ts_format` the UEA/UCR
``.ts`` format and :mod:`.archive` finds archive data sets.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from .labels import LABELS

HAND_LANDMARKS = (
    "wrist",
    "thumb_cmc",
    "thumb_mcp",
    "thumb_ip",
    "thumb_tip",
    "index_mcp",
    "index_pip",
    "index_dip",
    "index_tip",
)
HAND_CHANNELS = tuple(f"{name}_{axis}" for name in HAND_LANDMARKS for axis in "xyz")
OBJECT_POSITION_CHANNELS = ("obj_x", "obj_y", "obj_z")
OBJECT_QUATERNION_CHANNELS = ("obj_qw", "obj_qx", "obj_qy", "obj_qz")
OBJECT_CHANNELS = OBJECT_POSITION_CHANNELS + OBJECT_QUATERNION_CHANNELS
CHANNELS = HAND_CHANNELS + OBJECT_CHANNELS
N_CHANNELS = len(CHANNELS)  # 34
TIME_COLUMN = "t"
TASKS = LABELS   # the classifier's labels (classification.labels)

#: default longest landmark dropout (frames) that is filled by interpolation (0.17 s at 30 Hz)
DEFAULT_MAX_GAP = 5
#: relative deviation of a quaternion norm from 1 that is accepted silently
QUATERNION_TOLERANCE = 1e-3
NPZ_FORMAT = "demo2assembly-demonstrations"
NPZ_VERSION = 1

_QUAT_IDX = np.array([CHANNELS.index(c) for c in OBJECT_QUATERNION_CHANNELS])
_HAND_IDX = np.arange(len(HAND_CHANNELS))


class DemonstrationError(ValueError):
    """Invalid demonstration data; ``file``, ``row`` and ``column`` say where.

    ``row`` is the 1-based line number in a CSV or ``.ts`` file, and the 0-based frame
    index elsewhere (the message says which).
    """

    def __init__(self, message: str, *, file=None, row=None, column=None, row_kind="frame"):
        self.file = None if file is None else str(file)
        self.row = row
        self.column = column
        self.row_kind = row_kind
        self.reason = message
        parts = []
        if self.file is not None:
            parts.append(self.file)
        if row is not None:
            parts.append(f"{row_kind} {row}")
        if column is not None:      # a name from the file: shown short and escaped
            text = str(column)
            parts.append(f"column {text[:20]!r}" + ("..." if len(text) > 20 else ""))
        where = ", ".join(parts)
        super().__init__(f"{where}: {message}" if where else message)


class DemonstrationWarning(UserWarning):
    """A demonstration was repaired (gap filled, quaternion normalised)."""


@dataclass
class Demonstration:
    """One recording: ``t`` (n,) in seconds and ``values`` (n, 34) in :data:`CHANNELS` order."""

    t: np.ndarray
    values: np.ndarray
    label: str | None = None
    source: str | None = None
    channels: tuple = field(default=CHANNELS)

    @property
    def n_frames(self) -> int:
        return int(self.values.shape[0])

    @property
    def duration(self) -> float:
        return float(self.t[-1] - self.t[0])

    def channel(self, name: str) -> np.ndarray:
        return self.values[:, self.channels.index(name)]


@dataclass
class Dataset:
    """A labelled list of demonstrations."""

    demonstrations: list

    @property
    def labels(self) -> np.ndarray:
        return np.array([d.label for d in self.demonstrations], dtype=object)

    @property
    def series(self) -> list:
        """List of (n_i, 34) float arrays."""
        return [d.values for d in self.demonstrations]

    def __len__(self):
        return len(self.demonstrations)

    def subset(self, idx) -> "Dataset":
        return Dataset([self.demonstrations[i] for i in idx])
