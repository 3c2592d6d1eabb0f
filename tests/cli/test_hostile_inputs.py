"""The hostile-input corpus of issue #10: each case exits with its code (2 bad input, 1 a run that
fails its own checks), one message that names the place, no traceback, and no result files."""

from __future__ import annotations

import pytest

from netsim.cli import run

from pathlib import Path

TWO_TRAIN = str(Path(__file__).resolve().parents[2] / "timetables" / "two_train_sync.csv")

RUN = ["run", TWO_TRAIN, "--supply", "ideal", "--plans", "coasting", "--service", "weekday"]
NET_RUN = ["run", TWO_TRAIN, "--plans", "coasting", "--service", "weekday"]
PROFILE = ["profile", "--line", "babylon", "--vehicle", "m7_10car", "--from", "JAM", "--to", "SAB"]
OPT = ["optimise", "profile", "--line", "babylon", "--vehicle", "m7_10car", "--from", "JAM",
       "--to", "SAB"]


def _pop_rate(d):
    d["periods"][0].pop("energy_usd_per_kwh")


def _inf_rate(d):
    d["periods"][0]["energy_usd_per_kwh"] = float("inf")


def _nan_station(d):
    d["stations"][3]["chainage_m"] = float("nan")


def _inf_rail(d):
    d["conductors"]["third_rail_ohm_per_km"] = float("inf")


def _high_substation(d):
    d["substations"][4]["no_load_voltage_v"] = 1000


# (id, argv from (hostile files, an output folder), exit code, words the message must hold)
CASES = [
    # --out that cannot be created, or is a file: before any simulation
    ("run-out-proc", lambda h, o: RUN + ["--out", "/proc/netsim-x"], 2, ["--out", "/proc"]),
    ("run-out-under-file", lambda h, o: RUN + ["--out", h.file() + "/sub"], 2, ["--out", "is a file"]),
    ("run-out-is-file", lambda h, o: RUN + ["--out", h.file()], 2, ["--out", "not a folder"]),
    ("profile-out-proc", lambda h, o: PROFILE + ["--out", "/proc/netsim-x"], 2, ["--out"]),
    ("profile-out-under-file", lambda h, o: PROFILE + ["--out", h.file() + "/sub"], 2, ["is a file"]),
    ("powerflow-out-proc", lambda h, o: ["powerflow", "babylon", "--trains", h.file("t.csv"),
                                         "--out", "/proc/netsim-x"], 2, ["--out"]),
    ("wess-out-proc", lambda h, o: ["optimise", "wess", "--paper", "allen2022_table5_8",
                                    "--out", "/proc/netsim-x"], 2, ["--out"]),
    ("wess-out-under-file", lambda h, o: ["optimise", "wess", "--paper", "allen2022_table5_8",
                                          "--out", h.file() + "/x"], 2, ["is a file"]),
    ("study-out-is-file", lambda h, o: ["study", "fig8", "--out", h.file()], 2, ["not a folder"]),
    ("gtfs-out-is-folder", lambda h, o: ["timetable", "from-gtfs", str(h.dir), "--route", "1",
                                         "--out", str(h.dir)], 2, ["--out", "is a folder"]),
    # a network inconsistent with the line's tracks; a plan cache that is a file
    ("run-network-one-track", lambda h, o: NET_RUN + ["--network", h.network(tracks=1), "--out", o],
     2, ["net.yaml", "tracks", "westbound"]),
    ("run-plan-cache-file", lambda h, o: ["run", TWO_TRAIN, "--supply", "ideal", "--service",
                                          "weekday", "--plan-cache", h.file(), "--out", o],
     2, ["--plan-cache", "not a folder"]),
    # infinite / NaN numbers and physical cross-checks in the files
    ("powerflow-inf-rail", lambda h, o: ["powerflow", h.network(edit=_inf_rail), "--trains",
                                         h.file("t.csv"), "--out", o],
     2, ["conductors.third_rail_ohm_per_km", "finite"]),
    ("run-nan-station", lambda h, o: RUN + ["--line", h.line(edit=_nan_station), "--out", o],
     2, ["line.yaml", "stations[3].chainage_m", "finite"]),
    ("run-substation-above-train-limit", lambda h, o: NET_RUN + ["--network",
                                                                 h.network(edit=_high_substation),
                                                                 "--out", o],
     2, ["substations[4].no_load_voltage_v", "max_voltage_v"]),
    ("run-wess-infinite-energy", lambda h, o: NET_RUN + ["--wess", h.wess(energy_kwh=float("inf")),
                                                         "--out", o],
     2, ["wess.yaml", "wess[0].energy_kwh", "finite"]),
    ("run-wess-thresholds-below-no-load", lambda h, o: NET_RUN + [
        "--wess", h.wess(charge_threshold_v=700, discharge_threshold_v=650), "--out", o],
     2, ["wess.yaml", "charge_threshold_v", "no-load", "thresholds_override"]),
    ("run-tariff-period-without-rate", lambda h, o: RUN[:-2] + ["--tariff", h.tariff(edit=_pop_rate),
                                                                "--out", o],
     2, ["tariff.yaml", "energy_usd_per_kwh", "energy_unpriced"]),
    ("run-tariff-infinite-rate", lambda h, o: RUN[:-2] + ["--tariff", h.tariff(edit=_inf_rate),
                                                          "--out", o],
     2, ["tariff.yaml", "periods[0].energy_usd_per_kwh", "finite"]),
    ("run-tariff-no-series", lambda h, o: RUN[:-2] + ["--tariff", "coned_tou_allen2022",
                                                      "--no-series", "--out", o], 2, ["--no-series"]),
    # ticks
    ("run-dt-inf", lambda h, o: RUN + ["--dt-s", "inf", "--out", o], 2, ["--dt-s", "tick"]),
    ("run-dt-zero", lambda h, o: RUN + ["--dt-s", "0", "--out", o], 2, ["--dt-s"]),
    ("profile-dt-huge", lambda h, o: PROFILE + ["--dt-s", "1e6", "--out", o], 2, ["--dt-s", "10 s"]),
    ("powerflow-dt-old-spelling", lambda h, o: ["powerflow", "babylon", "--trains", h.file("t.csv"),
                                                "--dt", "-1", "--out", o], 2, ["--dt-s"]),
    # timetables naming their own rows
    ("run-unknown-vehicle-in-timetable", lambda h, o: RUN + ["--timetable-placeholder"], 0, []),
    ("run-bad-load-in-timetable", lambda h, o: ["run", h.timetable(load="crush"), "--supply", "ideal",
                                                "--plans", "coasting", "--out", o],
     2, ["tt.csv", "trip SYNC-", "column load", "crush"]),
    # optimiser arguments (the checks around the optimiser)
    ("optimise-ga-seed-negative", lambda h, o: OPT + ["--running-time-s", "200", "--method", "ga",
                                                      "--seed", "-1", "--out", o], 2, ["--seed"]),
    ("optimise-running-time-infeasible", lambda h, o: OPT + ["--running-time-s", "1", "--out", o],
     2, ["--running-time-s", "flat-out"]),
    ("optimise-out-proc", lambda h, o: OPT + ["--running-time-s", "200", "--out", "/proc/netsim-x"],
     2, ["--out"]),
    # a run that fails its own checks: exit 1
    ("profile-running-time-missed", lambda h, o: PROFILE + ["--scenario", "II", "--running-time-s",
                                                            "10", "--out", o],
     1, ["running time", "cannot be met"]),
]
CASES = [c for c in CASES if c[0] != "run-unknown-vehicle-in-timetable"] + [
    ("run-unknown-vehicle-in-timetable", lambda h, o: ["run", h.timetable(vehicle="no_such_train"),
                                                       "--supply", "ideal", "--plans", "coasting",
                                                       "--out", o],
     2, ["tt.csv", "trip SYNC-", "column vehicle", "no_such_train"]),
]


@pytest.mark.parametrize("argv, code, words", [c[1:] for c in CASES], ids=[c[0] for c in CASES])
def test_hostile_input(argv, code, words, hostile, tmp_path, capsys):
    out = tmp_path / "out"
    rc = run(argv(hostile, str(out)))
    err = capsys.readouterr().err
    assert rc == code, err
    assert "Traceback" not in err
    lines = [ln for ln in err.splitlines() if "error" in ln or "failed" in ln]
    assert len(lines) == 1, err                  # one message
    for w in words:
        assert w in err, (w, err)
    assert not out.exists() or not any(out.iterdir())          # no result files
    assert not list(tmp_path.glob(".netsim-*")) and not list(tmp_path.glob(".tmp-*"))


def test_gtfs_out_error_leaves_no_temp_file(hostile, tmp_path, capsys):
    import sys
    sys.path.insert(0, str(__import__("pathlib").Path(__file__).parents[1] / "timetables"))
    from gtfs_fixture import FEED
    feed = tmp_path / "feed"
    feed.mkdir()
    for k, v in FEED.items():
        (feed / k).write_text(v, encoding="utf-8")
    assert run(["timetable", "from-gtfs", str(feed), "--route", "BAB", "--out", str(feed)]) == 2
    assert not list(tmp_path.rglob(".tmp-*"))
    # a bad --vehicle or --load: one message naming the option (checked before converting),
    # not one problem per converted stop; nothing written
    capsys.readouterr()
    for opt, val, words in (("--vehicle", "bad name", ["unknown vehicle 'bad name'"]),
                            ("--load", "heavy", ["unknown load level 'heavy'", "peak"])):
        assert run(["timetable", "from-gtfs", str(feed), "--route", "BAB", opt, val,
                    "--out", str(tmp_path / "t.csv")]) == 2
        err = capsys.readouterr().err
        assert len(err.strip().splitlines()) == 1 and opt in err, err
        assert all(w in err for w in words), err
        assert not (tmp_path / "t.csv").exists()


def test_option_without_effect_warns(tmp_path, capsys):
    out = tmp_path / "out"
    assert run(RUN + ["--network", "babylon", "--wess", "data/networks/babylon_wess_example.yaml",
                      "--out", str(out)]) == 0
    err = capsys.readouterr().err
    assert "warning: --network has no effect with --supply ideal" in err
    assert "warning: --wess has no effect" in err


def test_dt_alias_spellings_agree():
    from netsim.cli import build_parser
    p = build_parser()
    for cmd in (["run", "t.csv"], ["powerflow", "n", "--trains", "t"],
                ["profile", "--line", "l", "--vehicle", "v", "--out", "o"]):
        assert p.parse_args(cmd + ["--dt", "0.25"]).dt_s == p.parse_args(cmd + ["--dt-s", "0.25"]).dt_s == 0.25
