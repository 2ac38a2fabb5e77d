"""Make ``demo_sample.csv``: a small demonstration-like hand path, made by the
project (not recorded), scaled into the Panda's workspace.

A human reach-transport-place motion is modelled as minimum-jerk segments
through five waypoints (Flash and Hogan 1985), sampled at 30 Hz like the
thesis's camera, with 0.5 mm of smoothed hand tremor. Columns: t (s), x, y, z
(m, world frame). Run: python -m models.trajectories.make_sample
"""

from pathlib import Path

import numpy as np

WAYPOINTS = np.array([[0.40, -0.08, 0.30], [0.46, -0.02, 0.36], [0.52, 0.05, 0.33],
                      [0.50, 0.09, 0.26], [0.44, 0.06, 0.24]])
SEGMENT_S = [0.9, 0.8, 0.7, 0.8]
RATE_HZ = 30.0


def min_jerk(s):
    return 10 * s**3 - 15 * s**4 + 6 * s**5


def make(seed: int = 0) -> np.ndarray:
    rng = np.random.default_rng(seed)
    rows, t0 = [], 0.0
    for (a, b), T in zip(zip(WAYPOINTS[:-1], WAYPOINTS[1:]), SEGMENT_S):
        n = int(round(T * RATE_HZ))
        for k in range(n):
            s = min_jerk(k / n)
            rows.append([t0 + k / RATE_HZ, *(a + s * (b - a))])
        t0 += n / RATE_HZ
    rows.append([t0, *WAYPOINTS[-1]])
    path = np.array(rows)
    tremor = rng.normal(0, 0.0005, (len(path), 3))
    kernel = np.ones(5) / 5
    for j in range(3):
        path[:, 1 + j] += np.convolve(tremor[:, j], kernel, mode="same")
    return path


if __name__ == "__main__":
    out = Path(__file__).with_name("demo_sample.csv")
    np.savetxt(out, make(), delimiter=",", header="t,x,y,z", comments="", fmt="%.6f")
    print(f"wrote {out}")
