"""Compare per-episode records of two runs of tools/record_baseline.sh, episode by episode.

usage: python tools/compare_records.py BASE_DIR NEW_DIR
Every JSON file in BASE_DIR is compared with the same name in NEW_DIR. Every value is compared
exactly (floats to 1e-9 relative), except keys that are timings (wall*, *_s_wall, elapsed, rtf*,
*per_s, timestamp, date, host, version, command, argv, git*)."""
import json, math, sys
from pathlib import Path

SKIP = ("wall", "elapsed", "rtf", "per_s", "timestamp", "date", "host", "version", "command",
        "argv", "git", "time_s", "duration", "path", "file", "started", "finished_at", "python")


def skip(key):
    k = str(key).lower()
    return any(s in k for s in SKIP)


def diff(a, b, where, out):
    if isinstance(a, dict) and isinstance(b, dict):
        for k in sorted(set(a) | set(b), key=str):
            if skip(k):
                continue
            if k not in a or k not in b:
                out.append(f"{where}.{k}: only in {'new' if k in b else 'base'}")
                continue
            diff(a[k], b[k], f"{where}.{k}", out)
    elif isinstance(a, list) and isinstance(b, list):
        if len(a) != len(b):
            out.append(f"{where}: length {len(a)} vs {len(b)}")
        for i, (x, y) in enumerate(zip(a, b)):
            diff(x, y, f"{where}[{i}]", out)
    elif isinstance(a, float) or isinstance(b, float):
        try:
            if not (a == b or math.isclose(float(a), float(b), rel_tol=1e-9, abs_tol=1e-12)):
                out.append(f"{where}: {a!r} vs {b!r}")
        except (TypeError, ValueError):
            out.append(f"{where}: {a!r} vs {b!r}")
    elif a != b:
        out.append(f"{where}: {a!r} vs {b!r}")


def main(base, new):
    bad = 0
    for f in sorted(Path(base).glob("*.json")):
        g = Path(new) / f.name
        if not g.exists():
            print(f"{f.name}: MISSING in {new}"); bad += 1; continue
        out = []
        diff(json.loads(f.read_text()), json.loads(g.read_text()), f.stem, out)
        print(f"{f.name}: {'identical' if not out else f'{len(out)} differences'}")
        for line in out[:40]:
            print("   ", line)
        bad += bool(out)
    sys.exit(1 if bad else 0)


if __name__ == "__main__":
    main(*sys.argv[1:3])
