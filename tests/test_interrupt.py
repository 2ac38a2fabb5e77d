"""Ctrl-C (a real SIGINT to a real process): exit 130, what finished written, marked."""

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

from interruptible import take_ctrl_c

ROOT = Path(__file__).resolve().parents[1]


def test_step_response_ctrl_c_exits_130_and_writes_the_records_done(tmp_path):
    out = tmp_path / "r.json"
    kps = [str(1000 + 50 * i) for i in range(40)]          # about 15 s of work: Ctrl-C comes first
    p = subprocess.Popen([sys.executable, "-m", "apps.step_response", "--kp", *kps, "--substeps", "10",
                          "--json", str(out)], cwd=ROOT, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                         env={**os.environ, "PYTHONPATH": str(ROOT), "MPLBACKEND": "Agg"},
                         preexec_fn=take_ctrl_c)
    # the progress bar appears once the measurements (inside the results writer) start
    t0, seen = time.monotonic(), ""
    while "gains" not in seen and time.monotonic() - t0 < 120:
        seen += os.read(p.stderr.fileno(), 4096).decode(errors="replace")
    assert "gains" in seen, seen
    time.sleep(0.5)
    p.send_signal(signal.SIGINT)
    _, err = p.communicate(timeout=120)
    assert p.returncode == 130, err[-2000:]
    assert "Traceback" not in err
    data = json.loads(out.read_text(), parse_constant=lambda c: (_ for _ in ()).throw(ValueError(c)))
    assert data["interrupted"] is True and data["n_records"] == len(data["records"]) < len(kps)
    assert not [q for q in tmp_path.iterdir() if q.name != "r.json"]   # no temporary file left
