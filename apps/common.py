"""Shared command-line plumbing for the apps."""

from __future__ import annotations

import json
import os
import sys
from pathlib import Path


class UsageError(Exception):
    """Bad input from the user: reported plainly, exit status 2."""


def write_json(path, data) -> None:
    """Write JSON atomically (nothing half-written on failure)."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_suffix(path.suffix + ".tmp")
    tmp.write_text(json.dumps(data, indent=2, default=float) + "\n")
    os.replace(tmp, path)


def start_meshcat(host: str = "localhost"):
    from pydrake.geometry import Meshcat, MeshcatParams
    params = MeshcatParams()
    params.host = host
    meshcat = Meshcat(params)
    print(f"Meshcat: {meshcat.web_url()}", flush=True)
    return meshcat


def serve_until_interrupted(meshcat) -> None:
    """With a terminal, keep serving until Ctrl-C; without one, return."""
    if not sys.stdin.isatty():
        return
    print("Serving Meshcat; press Ctrl-C to exit.", flush=True)
    try:
        import time
        while True:
            time.sleep(1.0)
    except KeyboardInterrupt:
        pass


def run_main(fn, argv=None) -> int:
    try:
        return fn(argv) or 0
    except UsageError as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    except ValueError as e:          # invalid configuration values
        print(f"error: {e}", file=sys.stderr)
        return 2


def save_figure(fig, path) -> None:
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    print(f"plot written to {path}")


def save_replay(visualizer, meshcat, path) -> None:
    """Stop the Meshcat recording and write it as a static HTML replay."""
    visualizer.StopRecording()
    visualizer.PublishRecording()
    Path(path).write_text(meshcat.StaticHtml())
    print(f"replay written to {path}")
