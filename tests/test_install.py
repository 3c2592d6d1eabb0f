"""netsim installs and runs anywhere: bundled data as package data, the user cache directory.

The slow test builds a wheel from a copy of the checkout, installs it into a fresh virtual
environment and runs ``netsim profile`` and ``netsim run`` from an empty temporary directory,
so that neither the checkout's ``data/`` nor its ``timetables/`` is in reach. It takes about
45 s on two cores (30 s of it pip installing numpy, scipy, pandas, numba ... into the new venv
from pip's cache, without byte-compiling); it is marked ``slow`` but runs in the default suite
and in CI.
"""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

from netsim.foundation import paths

ROOT = Path(__file__).resolve().parents[1]
# the code packages: every folder with an __init__.py under these top-level packages
TOP = ("netsim", "power", "optimise")
# what the copy of the checkout leaves behind (environments, build output, caches)
IGNORE = shutil.ignore_patterns(".git", ".venv", ".ci-venv", "build", "dist", "out", "*.egg-info",
                                "__pycache__", ".pytest_cache", "bench")


def _source_packages() -> set[str]:
    code = {".".join(p.parent.relative_to(ROOT).parts)
            for top in TOP for p in (ROOT / top).rglob("__init__.py")}
    data = {f"netsim._data.{d.name}" for d in (ROOT / "data").iterdir() if d.is_dir()}
    return code | data | {"netsim._data", "netsim._timetables"}


def test_pyproject_lists_every_code_package():
    tomllib = pytest.importorskip("tomllib")
    listed = set(tomllib.loads((ROOT / "pyproject.toml").read_text())["tool"]["setuptools"]["packages"])
    missing = _source_packages() - listed
    assert not missing, (f"add {sorted(missing)} to [tool.setuptools] packages in pyproject.toml "
                         "(and a data folder's file patterns to package-data)")


def test_user_cache_dir_follows_xdg(monkeypatch, tmp_path):
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path))
    assert paths.user_cache_dir("plans") == tmp_path / "netsim" / "plans"
    monkeypatch.setenv("XDG_CACHE_HOME", "relative/dir")   # not absolute: ignored (XDG spec)
    assert paths.user_cache_dir("plans") == Path.home() / ".cache" / "netsim" / "plans"
    monkeypatch.delenv("XDG_CACHE_HOME")
    assert paths.user_cache_dir() == Path.home() / ".cache" / "netsim"


def test_bundled_names_resolve_from_any_directory(monkeypatch, tmp_path):
    monkeypatch.chdir(tmp_path)
    assert paths.resolve_data_file("babylon", "lines") == paths.bundled_file("lines", "babylon.yaml")
    assert paths.resolve_data_file("allen2022_table5_8", "published").name == "allen2022_table5_8.csv"
    assert paths.resolve_timetable("two_train_sync").name == "two_train_sync.csv"
    assert paths.resolve_timetable("two_train_sync").is_file()
    # a path that exists wins over a bundled name
    (tmp_path / "two_train_sync").write_text("x")
    assert paths.resolve_timetable("two_train_sync") == Path("two_train_sync")
    # an unknown name comes back unchanged, for the loader to report
    assert paths.resolve_data_file("no_such_line", "lines") == Path("no_such_line")


def _bin(venv: Path, name: str) -> Path:
    return venv / ("Scripts" if os.name == "nt" else "bin") / name


def _sh(cmd, cwd, env, timeout=600) -> str:
    r = subprocess.run([str(c) for c in cmd], cwd=cwd, env=env, capture_output=True, text=True,
                       timeout=timeout)
    assert r.returncode == 0, f"{' '.join(map(str, cmd))} failed ({r.returncode}):\n{r.stdout}\n{r.stderr}"
    return r.stdout


@pytest.fixture(scope="module")
def installed(tmp_path_factory):
    """(venv, clean environment) with netsim installed from a freshly built wheel."""
    tmp = tmp_path_factory.mktemp("install")
    env = {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH", "PYTHONHOME", "VIRTUAL_ENV")}
    env["XDG_CACHE_HOME"] = str(tmp / "cache")
    src = tmp / "src"      # a copy, so the in-tree build leaves nothing stale in the checkout
    shutil.copytree(ROOT, src, ignore=IGNORE)
    _sh([sys.executable, "-m", "pip", "wheel", "--no-deps", "-q", "-w", tmp / "wheel", src], tmp, env)
    wheels = list((tmp / "wheel").glob("netsim-*.whl"))
    assert len(wheels) == 1, wheels
    shutil.rmtree(src)     # from here on no checkout is in reach
    venv = tmp / "venv"
    _sh([sys.executable, "-m", "venv", venv], tmp, env)
    _sh([_bin(venv, "python"), "-m", "pip", "install", "-q", "--no-compile", wheels[0]], tmp, env)
    return venv, env


@pytest.mark.slow
def test_installed_wheel_runs_from_an_empty_directory(installed, tmp_path):
    venv, env = installed
    work = tmp_path / "work"
    work.mkdir()
    py = _bin(venv, "python")
    # the netsim imported is the venv's, not a checkout's
    where = json.loads(_sh([py, "-c", "import json, netsim, sysconfig; print(json.dumps("
                                      "[netsim.__file__, sysconfig.get_paths()['purelib']]))"], work, env))
    assert Path(where[0]).resolve().is_relative_to(Path(where[1]).resolve()), where
    assert not (work / "netsim").exists() and not (work / "data").exists()

    netsim = _bin(venv, "netsim")
    _sh([netsim, "profile", "--line", "babylon", "--vehicle", "m7_10car", "--from", "JAM", "--to", "LYN",
         "--scenario", "I", "--out", "x"], work, env)
    prof = json.loads((work / "x" / "summary.json").read_text())
    assert prof["line_path"] == "JAM-LYN" and prof["vehicle"] == "M7 10-car"
    assert prof["distance_m"] == pytest.approx(14001.3)
    assert prof["stop_error_m"] == pytest.approx(0.0, abs=1.0)
    assert prof["net_energy_kwh"] > 0
    assert (work / "x" / "profile.csv").is_file()
    from netsim.cli import run      # the same command on the checkout gives the same numbers
    assert run(["profile", "--line", "babylon", "--vehicle", "m7_10car", "--from", "JAM", "--to", "LYN",
                "--scenario", "I", "--out", str(tmp_path / "ref")]) == 0
    ref = json.loads((tmp_path / "ref" / "summary.json").read_text())
    assert prof["net_energy_kwh"] == ref["net_energy_kwh"]

    # a bundled timetable by name, and the same timetable by path (a copy outside the venv)
    common = ["--service", "weekday", "--supply", "ideal"]
    _sh([netsim, "run", "two_train_sync", *common, "--out", "by_name"], work, env)
    bundled = Path(where[0]).parent / "_timetables" / "two_train_sync.csv"
    shutil.copy(bundled, work / "my_timetable.csv")
    _sh([netsim, "run", "my_timetable.csv", *common, "--out", "by_path"], work, env)
    days = []
    for out in ("by_name", "by_path"):
        s = json.loads((work / out / "summary.json").read_text())
        for f in s["files"]:
            assert (work / out / f).is_file(), f
        day = s["service_days"]["weekday"]
        assert day["trips"] == 2 and day["net_energy_kwh"] > 0
        assert day["energy_check_error"] < 1e-9
        days.append(day)
    assert days[0] == days[1]
    # the plans computed for a run go to the user cache directory ($XDG_CACHE_HOME/netsim);
    # (two_train_sync leaves LYN-RVC less than the planner's 0.5 s margin over flat-out since
    # the kernel no longer overdraws power, so both its trips run flat-out: give one slack)
    slack = (work / "my_timetable.csv").read_text().replace("08:01:59", "08:02:10")
    (work / "slack.csv").write_text(slack)
    _sh([netsim, "run", "slack.csv", *common, "--out", "slack"], work, env)
    assert list((Path(env["XDG_CACHE_HOME"]) / "netsim" / "plans").glob("*.json"))
