"""Result folders: replaced in one step (SIGINT while writing leaves the complete old or the
complete new results), stale files removed, foreign folders refused, modes follow the umask; a
run that fails its own checks exits 1 and writes nothing."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

from netsim.cli import run
from netsim.foundation.io import MANIFEST, OutputFolder, write_json

ROOT = Path(__file__).resolve().parents[2]
TWO_TRAIN = str(ROOT / "timetables" / "two_train_sync.csv")
WESS = str(ROOT / "data" / "networks" / "babylon_wess_example.yaml")
RUN = ["run", TWO_TRAIN, "--plans", "coasting", "--service", "weekday"]


def _files(folder: Path) -> set[str]:
    return {p.name for p in folder.iterdir()}


def test_rerun_removes_stale_files(tmp_path, capsys):
    out = tmp_path / "out"
    assert run(RUN + ["--wess", WESS, "--out", str(out)]) == 0
    assert "wess_soc.png" in _files(out)
    assert run(RUN + ["--supply", "ideal", "--out", str(out)]) == 0
    s = json.loads((out / "summary.json").read_text())
    assert _files(out) == set(s["files"]) | {"summary.json", MANIFEST}
    assert "wess_soc.png" not in _files(out) and "substation_power.png" not in _files(out)
    assert not [p for p in tmp_path.iterdir() if p.name.startswith(".")]


def test_folder_with_foreign_files_is_refused(tmp_path, capsys):
    out = tmp_path / "mine"
    out.mkdir()
    (out / "notes.txt").write_text("my notes")
    assert run(RUN + ["--supply", "ideal", "--out", str(out)]) == 2
    assert "notes.txt" in capsys.readouterr().err
    assert _files(out) == {"notes.txt"}
    empty = tmp_path / "empty"
    empty.mkdir()
    assert run(RUN + ["--supply", "ideal", "--out", str(empty)]) == 0
    assert "summary.json" in _files(empty)


def test_modes_follow_the_umask(tmp_path):
    old = os.umask(0o027)
    try:
        f = OutputFolder.check(tmp_path / "out")
        with f.writing() as tmp:
            write_json(tmp / "summary.json", {"a": 1})
    finally:
        os.umask(old)
    assert (tmp_path / "out").stat().st_mode & 0o777 == 0o750
    assert (tmp_path / "out" / "summary.json").stat().st_mode & 0o777 == 0o640


def test_error_inside_writing_leaves_the_old_folder(tmp_path):
    f = OutputFolder.check(tmp_path / "out")
    with f.writing() as tmp:
        write_json(tmp / "summary.json", {"run": "old"})
    with pytest.raises(RuntimeError):
        with OutputFolder.check(tmp_path / "out").writing() as tmp:
            write_json(tmp / "summary.json", {"run": "new"})
            raise RuntimeError("boom")
    assert json.loads((tmp_path / "out" / "summary.json").read_text()) == {"run": "old"}
    assert sorted(p.name for p in tmp_path.iterdir()) == ["out"]


# The interrupted run: a subprocess whose writer sends itself SIGINT after the first result file
# (during writing), or from inside the commit (signals are held back there: the new results win).
INTERRUPT = r"""
import os, signal, sys
# as at a terminal: a shell that starts the tests in the background hands its children SIGINT
# ignored, and Python then installs no KeyboardInterrupt handler
signal.signal(signal.SIGINT, signal.default_int_handler)
import netsim.foundation.io as io
when = sys.argv[1]
if when == "writing":
    orig = io.write_csv
    def write_csv(path, frame):
        orig(path, frame)
        os.kill(os.getpid(), signal.SIGINT)
    io.write_csv = write_csv
    import netsim.runner  # noqa: F401  (its lazy import reads io.write_csv at call time)
else:
    orig = io.OutputFolder._commit
    def _commit(self, tmp):
        real = os.replace
        def replace(a, b):
            real(a, b)
            os.kill(os.getpid(), signal.SIGINT)   # held back until the commit is done
        os.replace = replace
        try:
            orig(self, tmp)
        finally:
            os.replace = real
    io.OutputFolder._commit = _commit
from netsim.cli import run
sys.exit(run(sys.argv[2:]))
"""


@pytest.mark.parametrize("when, expect", [("writing", "old"), ("commit", "new")])
def test_sigint_leaves_complete_old_or_new_results(tmp_path, when, expect):
    out = tmp_path / "out"
    assert run(RUN + ["--wess", WESS, "--out", str(out)]) == 0
    old = {p.name: p.read_bytes() for p in out.iterdir()}
    assert "wess_soc.png" in old
    # the new run differs: ideal supply (no network plots) and a finer tick
    proc = subprocess.run([sys.executable, "-c", INTERRUPT, when, *RUN, "--supply", "ideal",
                           "--dt-s", "0.5", "--out", str(out)], cwd=ROOT, capture_output=True,
                          text=True, timeout=300, env={**os.environ, "PYTHONPATH": str(ROOT)})
    assert "Traceback" not in proc.stderr, proc.stderr
    now = {p.name: p.read_bytes() for p in out.iterdir()}
    if expect == "old":
        assert proc.returncode == 130, proc.stderr
        assert now == old
    else:
        assert proc.returncode in (0, 130), proc.stderr
        s = json.loads(now["summary.json"])
        assert s["supply"] == "ideal" and s["tick_s"] == 0.5
        assert set(now) == set(s["files"]) | {"summary.json", MANIFEST}
    assert not [p for p in tmp_path.iterdir() if p.name.startswith(".")]


def test_unbalanced_ledger_exits_1_and_writes_nothing(tmp_path, capsys, monkeypatch):
    import netsim.single_train as st
    monkeypatch.setattr(st, "BALANCE_TOLERANCE", -1.0)      # no ledger closes to below zero
    out = tmp_path / "out"
    assert run(["profile", "--line", "babylon", "--vehicle", "m7_10car", "--from", "JAM",
                "--to", "SAB", "--out", str(out)]) == 1
    err = capsys.readouterr().err
    assert "ledger does not close" in err and "Traceback" not in err
    assert not out.exists()


def test_unbalanced_day_exits_1_and_writes_nothing(tmp_path, capsys, monkeypatch):
    import netsim.runner as runner
    monkeypatch.setattr(runner, "BALANCE_TOLERANCE", -1.0)
    out = tmp_path / "out"
    assert run(RUN + ["--supply", "ideal", "--out", str(out)]) == 1
    assert "does not close" in capsys.readouterr().err
    assert not out.exists()


def test_non_converging_snapshot_exits_1(tmp_path, capsys, monkeypatch):
    import power
    from netsim.foundation.errors import ConvergenceError

    def fail(*a, **k):
        raise ConvergenceError("no fixed point after 50 iterations")
    net_cls = type(power.build_network(power.load_network(ROOT / "data/networks/babylon.yaml")))
    monkeypatch.setattr(net_cls, "solve", fail)
    trains = tmp_path / "t.csv"
    trains.write_text("train_id,track,chainage_m,power_w\nE1,0,3000,4000000\n")
    out = tmp_path / "out"
    assert run(["powerflow", "babylon", "--trains", str(trains), "--out", str(out)]) == 1
    assert "no fixed point" in capsys.readouterr().err
    assert not out.exists()
