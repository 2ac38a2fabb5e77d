"""Apply one hand-written mutant, run the given tests, restore the file.

    python tools/try_mutant.py FILE OLD NEW TESTS...

OLD must occur exactly once in FILE. Prints KILLED (some test failed) or SURVIVED, with
pytest's last line; the file is restored whatever happens (docs/testing.md)."""

import subprocess
import sys
from pathlib import Path


def main(argv=None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    if len(argv) < 4:
        print(__doc__.strip(), file=sys.stderr)
        return 2
    path, old, new, *tests = argv
    p = Path(path)
    original = p.read_text(encoding="utf-8")
    if original.count(old) != 1:
        print(f"error: {path}: the text to replace occurs {original.count(old)} times, not once",
              file=sys.stderr)
        return 2
    p.write_text(original.replace(old, new), encoding="utf-8")
    try:
        r = subprocess.run([sys.executable, "-m", "pytest", "-x", "-q", "-p", "no:cacheprovider", *tests],
                           capture_output=True, text=True)
    finally:
        p.write_text(original, encoding="utf-8")
    last = (r.stdout.strip().splitlines() or [r.stderr.strip()[-200:]])[-1]
    print(f"{'KILLED' if r.returncode else 'SURVIVED'} {path}: {new[:70]!r}: {last}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
