"""``netsim powerflow``: writes its files; bad input exits 2 with one line naming the place."""

from __future__ import annotations

import csv
import json

import pytest
import yaml

from netsim.cli import run

HEADER = "train_id,track,chainage_m,power_w\n"


def _trains(tmp_path, body, header=HEADER):
    p = tmp_path / "trains.csv"
    p.write_text(header + body, encoding="utf-8")
    return p


def test_powerflow_writes_nodes_and_summary(tmp_path, capsys):
    t = _trains(tmp_path, "E1,0,3000,4000000\nW1,1,3500,-2000000\nE2,0,20000,6000000\n")
    out = tmp_path / "out"
    assert run(["powerflow", "babylon", "--trains", str(t), "--out", str(out),
                "--wess", "data/networks/babylon_wess_example.yaml"]) == 0
    rows = list(csv.DictReader((out / "nodes.csv").open()))
    assert list(rows[0]) == ["node", "kind", "track", "chainage_m", "voltage_v", "current_a",
                             "power_w"]
    kinds = [r["kind"] for r in rows]
    assert kinds.count("substation") == 13 and kinds.count("train") == 3
    assert kinds.count("wess") == 3
    s = json.loads((out / "summary.json").read_text())
    for key in ("converged", "iterations", "substations", "line_loss_w", "regen_burnt_w",
                "regen_reused_w", "min_train_voltage_v", "max_train_voltage_v"):
        assert key in s
    assert s["converged"] is True and s["trains"] == 3
    assert abs(s["balance_error_w"]) < 1e-6 and s["kcl_max_a"] < 1e-6
    # the summary's substation powers are those of nodes.csv
    p_csv = sum(float(r["power_w"]) for r in rows if r["kind"] == "substation")
    assert p_csv == pytest.approx(s["substation_w"], rel=1e-8)
    assert "Meadowbrook" in capsys.readouterr().out


def test_powerflow_with_no_trains(tmp_path):
    t = _trains(tmp_path, "")
    assert run(["powerflow", "babylon", "--trains", str(t), "--out", str(tmp_path / "o")]) == 0
    s = json.loads((tmp_path / "o" / "summary.json").read_text())
    assert s["trains"] == 0 and abs(s["substation_w"]) < 1e-3


@pytest.mark.parametrize("body, header, where", [
    ("E1,0,3000,abc\n", HEADER, "row 1 (line 2), column power_w"),
    ("E1,0,3000,1e6\nE2,2,100,1e6\n", HEADER, "row 2 (line 3), column track"),
    ("E1,0,3000,1e6\nE2,1,-4,1e6\n", HEADER, "row 2 (line 3), column chainage_m"),
    ("E1,0,3000,1e6\nE1,1,400,1e6\n", HEADER, "row 2 (line 3), column train_id"),
    ("E1,0,3000,1e6\nE2,0,3000,-1e6\n", HEADER, "row 2 (line 3), column chainage_m"),
    ("E1,0,3000,nan\n", HEADER, "column power_w"),
    ("E1,0,3000\n", HEADER, "row 1 (line 2)"),
    ("E1,0,3000,1e6\n", "train_id,track,power_w\n", "header"),
    ("E1,0,3000,1e6,x\n", "train_id,track,chainage_m,power_w,colour\n", "header"),
])
def test_bad_trains_csv_exits_2_with_one_message(tmp_path, capsys, body, header, where):
    t = _trains(tmp_path, body, header)
    code = run(["powerflow", "babylon", "--trains", str(t), "--out", str(tmp_path / "o")])
    err = capsys.readouterr().err
    assert code == 2
    assert err.count("\n") == 1 and str(t) in err and where in err
    assert "Traceback" not in err


@pytest.mark.parametrize("mutate, where", [
    (lambda d: d["conductors"].update(return_ohm_per_km=-1), "conductors.return_ohm_per_km"),
    (lambda d: d.update(colour="red"), "colour: unknown key"),
    (lambda d: d["substations"].reverse(), "substations[1].chainage_m"),
    (lambda d: d["substations"][0].update(chainage_m=-100), "outside the line"),
])
def test_bad_network_exits_2(tmp_path, capsys, mutate, where):
    d = yaml.safe_load(open("data/networks/babylon.yaml"))
    mutate(d)
    n = tmp_path / "bad.yaml"
    n.write_text(yaml.safe_dump(d))
    t = _trains(tmp_path, "E1,0,3000,1e6\n")
    assert run(["powerflow", str(n), "--trains", str(t), "--out", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err
    assert where in err and str(n) in err and err.count("\n") == 1
    assert not (tmp_path / "o").exists()


def test_missing_files_exit_2(tmp_path, capsys):
    assert run(["powerflow", "babylon", "--trains", str(tmp_path / "none.csv"),
                "--out", str(tmp_path / "o")]) == 2
    assert "file not found" in capsys.readouterr().err
    t = _trains(tmp_path, "E1,0,3000,1e6\n")
    assert run(["powerflow", "no_such_network", "--trains", str(t),
                "--out", str(tmp_path / "o")]) == 2
