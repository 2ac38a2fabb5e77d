"""The shared CLI layer (apps/common.py) and the one atomic writer (d2a_io)."""

import json
import math
import os
import stat
from pathlib import Path

import numpy as np
import pytest

from apps import common
from d2a_io import atomic_open, dumps_json, save_npz, write_json, write_text


@pytest.fixture
def umask():
    old = os.umask(0o022)
    yield lambda m: os.umask(m)
    os.umask(old)


def _mode(p):
    return stat.S_IMODE(Path(p).stat().st_mode)


@pytest.mark.parametrize("mask", [0o022, 0o077, 0o002])
def test_files_and_folders_get_the_users_umask(tmp_path, umask, mask):
    umask(mask)
    write_text(tmp_path / "a.txt", "x")
    save_npz(tmp_path / "a.npz", {"x": np.arange(3)})
    write_json(tmp_path / "a.json", {"x": 1})
    for name in ("a.txt", "a.npz", "a.json"):
        assert _mode(tmp_path / name) == 0o666 & ~mask
    from d2a_io import atomic_folder
    with atomic_folder(tmp_path / "f") as tmp:
        (tmp / "sub").mkdir()
        write_text(tmp / "sub" / "b.txt", "y")
    assert _mode(tmp_path / "f") == 0o777 & ~mask and _mode(tmp_path / "f" / "sub") == 0o777 & ~mask


def test_classify_writes_with_the_umask(tmp_path, umask):
    """Before: 0600 files and 0700 folders whatever the umask."""
    from apps import classify
    umask(0o022)
    assert classify.main(["synthesize", "--out", str(tmp_path / "s"), "--n-per-class", "1",
                          "--json", str(tmp_path / "s.json")]) == 0
    assert _mode(tmp_path / "s.json") == 0o644 and _mode(tmp_path / "s") == 0o755
    csv = next((tmp_path / "s").rglob("*.csv"))
    assert _mode(csv) == 0o644 and _mode(csv.parent) == 0o755


def test_a_failed_write_leaves_the_old_file_and_no_tmp(tmp_path):
    p = tmp_path / "r.json"
    p.write_text("old")
    with pytest.raises(RuntimeError):
        with atomic_open(p, "w") as f:
            f.write("half")
            raise RuntimeError("disk full")
    assert p.read_text() == "old" and sorted(x.name for x in tmp_path.iterdir()) == ["r.json"]
    with pytest.raises(IsADirectoryError):
        write_text(tmp_path, "x")
    assert sorted(x.name for x in tmp_path.iterdir()) == ["r.json"]


def test_json_is_strict_nan_and_infinity_become_null_with_a_reason():
    text = dumps_json({"a": [1.0, float("nan")], "b": {"c": np.float64("inf")}, "d": np.arange(2), "e": Path("x")})
    data = json.loads(text, parse_constant=lambda c: pytest.fail(f"bare {c} in JSON"))
    assert data["a"] == [1.0, None] and data["b"]["c"] is None and data["d"] == [0, 1] and data["e"] == "x"
    assert {(r["path"], r["value"]) for r in data["null_reasons"]} == {("a[1]", "nan"), ("b.c", "inf")}
    assert "NaN" not in text and "Infinity" not in text
    with pytest.raises(TypeError):
        dumps_json({"x": object()})


def test_argument_types():
    import argparse
    assert common.positive_int("3") == 3 and common.probability("0.5") == 0.5 and common.seed("0") == 0
    assert common.length_m(0, 0.05)("0.01") == 0.01 and common.float_in(1, 2, "s")("2") == 2.0
    for fn, text in ((common.positive_int, "0"), (common.positive_int, "1.5"), (common.nonnegative_int, "-1"),
                     (common.probability, "1.01"), (common.probability, "nan"), (common.finite_float, "inf"),
                     (common.positive_float, "0"), (common.seed, "-5"), (common.seed, str(2**32)),
                     (common.length_m(0, 0.05), "10"), (common.int_in(1, 3), "4")):
        with pytest.raises(argparse.ArgumentTypeError):
            fn(text)


def test_parser_errors_are_one_line_exit_2(capsys):
    p = common.ArgumentParser(prog="x")
    p.add_argument("--n", type=common.positive_int)
    assert common.run_main(lambda argv: p.parse_args(argv) and 0, ["--n", "0"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and err.startswith("error: argument --n: 0 must be >= 1")
    assert common.run_main(lambda argv: p.parse_args(argv) and 0, ["--help"]) == 0


def test_run_main_exit_codes(capsys):
    def raise_(e):
        def fn(argv):
            raise e
        return fn
    assert common.run_main(raise_(common.UsageError("--x: bad\nreally")), []) == 2
    assert capsys.readouterr().err == "error: --x: bad really\n"
    assert common.run_main(raise_(KeyboardInterrupt()), []) == 130
    assert common.run_main(raise_(FileNotFoundError(2, "No such file or directory", "f.csv")), []) == 2
    assert "f.csv" in capsys.readouterr().err
    with pytest.raises(ZeroDivisionError):  # a bug keeps its traceback
        common.run_main(raise_(ZeroDivisionError()), [])


def test_prepare_output(tmp_path):
    assert common.prepare_output(None) is None
    out = common.prepare_output(tmp_path / "a" / "b" / "r.json", "--json", suffixes=(".json",))
    assert out == tmp_path / "a" / "b" / "r.json" and not (tmp_path / "a").exists()  # created when written
    (tmp_path / "f").write_text("")
    for path, kw, msg in ((tmp_path, {}, "is a folder"), (tmp_path / "r.txt", {"suffixes": (".json",)}, ".json"),
                          (tmp_path / "f" / "r.json", {}, "not a folder"), (tmp_path / "f", {"kind": "dir"}, "not a folder"),
                          (tmp_path / "x" / "r.json", {"create": False}, "does not exist"),
                          ("/proc/d2a/r.json", {}, "cannot write")):
        with pytest.raises(common.UsageError, match=msg):
            common.prepare_output(path, "--json", **kw)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["f"]  # the probe left nothing


def test_results_writer_writes_what_finished_on_ctrl_c(tmp_path):
    path = tmp_path / "r.json"
    with pytest.raises(KeyboardInterrupt):
        with common.ResultsWriter(path, summarize=lambda rs: {"mean": float(np.mean([r["v"] for r in rs]))},
                                  command="test") as w:
            w.add({"v": 1.0})
            w.add({"v": float("nan")})
            raise KeyboardInterrupt
    data = json.loads(path.read_text())
    assert data["interrupted"] is True and data["n_records"] == 2 and data["command"] == "test"
    assert data["records"][1]["v"] is None and data["mean"] is None and data["null_reasons"]
    with common.ResultsWriter(path) as w:
        w.add({"v": 2})
    assert json.loads(path.read_text())["interrupted"] is False


def test_unresolvable_host_is_refused_naming_the_flag():
    # .invalid never resolves (RFC 6761); how fast the machine's resolver says so is not
    # a unit test's business: the timeout is pinned below with a lookup that never returns.
    with pytest.raises(common.UsageError, match="--host no.such.host.invalid: "):
        common.resolve_host("no.such.host.invalid")
    assert common.resolve_host("localhost") == "localhost"


def test_a_lookup_that_hangs_is_cut_at_the_timeout(monkeypatch):
    import threading
    release = threading.Event()
    monkeypatch.setattr(common.socket, "getaddrinfo", lambda *a, **kw: release.wait(30))
    try:
        with pytest.raises(common.UsageError, match=r"--host slow.example: name lookup took more than 0.2 s"):
            common.resolve_host("slow.example", timeout_s=0.2)
    finally:
        release.set()


def test_bench_dtw_interrupted_writes_rows_done(tmp_path, monkeypatch, capsys):
    """Ctrl-C (injected as the second data set starts) after the first data set: exit 130,
    JSON with its rows, "interrupted": true."""
    from apps import bench_dtw
    from classification import benchmark
    real = benchmark.speed_benchmark
    calls = []

    def second_interrupts(*a, **kw):
        calls.append(a[0])
        if len(calls) == 2:
            raise KeyboardInterrupt
        return real(*a, **kw)
    monkeypatch.setattr(benchmark, "speed_benchmark", second_interrupts)
    out = tmp_path / "b.json"
    assert bench_dtw.main(["--dataset", "BasicMotions", "GunPoint", "--library", "sktime", "--repeats", "1",
                           "--json", str(out)]) == 130
    data = json.loads(out.read_text())
    assert data["interrupted"] is True and [r["library"] for r in data["results"]] == ["ours", "sktime"]
    assert math.isfinite(data["results"][0]["predict_s"])


def test_checked_names_the_flag():
    def build(name):
        if name != "thesis":
            raise ValueError(f"preset {name!r} is unknown")
        return name
    assert common.checked("--preset", build, "thesis") == "thesis"
    with pytest.raises(common.UsageError, match="^--preset: preset 'loose' is unknown$"):
        common.checked("--preset", build, "loose")
    with pytest.raises(common.UsageError, match="^--task: unknown 'x'$"):
        common.checked("--task", {"a": 1}.__getitem__, "x")


def _interrupted_import():
    """What a Ctrl-C during a compiled module's initialisation looks like."""
    try:
        raise KeyboardInterrupt
    except KeyboardInterrupt as e:
        raise ImportError("initialization failed") from e


def test_a_ctrl_c_during_a_lazy_import_is_an_interrupt(tmp_path, capsys):
    assert common.run_main(lambda argv: _interrupted_import()) == 130
    assert "interrupted" in capsys.readouterr().err
    with pytest.raises(ImportError):
        with common.ResultsWriter(tmp_path / "r.json") as results:
            results.add({"i": 0})
            _interrupted_import()
    data = json.loads((tmp_path / "r.json").read_text())
    assert data["interrupted"] is True and data["n_records"] == 1


def test_a_genuine_import_error_is_not_an_interrupt():
    def missing(argv):
        import no_such_module_d2a  # noqa: F401
    with pytest.raises(ImportError):
        common.run_main(missing)
    assert not common.is_interrupt(ImportError("x"))


def test_a_ctrl_c_handled_inside_exec_leaves_no_unhandled_interrupt_mark():
    """A KeyboardInterrupt out of ``exec`` of a string (scipy's lazy imports do that) marks
    CPython's "unhandled KeyboardInterrupt", which turns the 130 run_main returns into a
    death by SIGINT (-2) at exit; run_main clears the mark once it has handled the interrupt."""
    import ctypes
    try:
        mark = ctypes.c_int.in_dll(ctypes.pythonapi, "_Py_UnhandledKeyboardInterrupt")
    except ValueError:
        pytest.skip("this CPython keeps the mark where ctypes cannot read it")

    def app(argv):
        exec("raise KeyboardInterrupt")

    assert common.run_main(app, []) == common.EXIT_INTERRUPTED
    assert mark.value == 0
