"""``netsim optimise profile``: outputs and input errors."""

from __future__ import annotations

import json

from netsim.cli import run


def test_optimise_profile_dp_outputs(tmp_path):
    rc = run(["optimise", "profile", "--line", "babylon", "--vehicle", "m7_10car", "--from", "RVC",
              "--to", "BWN", "--running-time-s", "160", "--regen-receptivity", "1", "--out", str(tmp_path)])
    assert rc == 0
    for f in ("profile.csv", "summary.json", "profile.png"):
        assert (tmp_path / f).exists()
    s = json.loads((tmp_path / "summary.json").read_text())
    assert s["method"] == "dp"
    assert s["resolution"]["step_m"] == 20.0 and s["resolution"]["dv_m_per_s"] == 0.1
    o = s["optimiser"]
    assert o["lambda_j_per_s"] > 0 and o["lambda_iterations"] >= 1
    assert "dp_energy_kwh" in o and "resimulated_energy_kwh" in o
    assert 159.5 <= s["running_time_s"] <= 160.0
    assert s["optimised_net_traction_energy_kwh"] < s["traction_energy_kwh"]


def test_optimise_profile_ga_outputs(tmp_path):
    rc = run(["optimise", "profile", "--line", "babylon", "--vehicle", "m7_10car", "--from", "RVC",
              "--to", "BWN", "--running-time-s", "160", "--method", "ga", "--out", str(tmp_path)])
    assert rc == 0
    s = json.loads((tmp_path / "summary.json").read_text())
    assert s["method"] == "ga"
    assert len(s["optimiser"]["best_per_generation"]) >= 1
    assert s["running_time_s"] <= 160.0


def test_optimise_profile_bad_input(tmp_path, capsys):
    base = ["optimise", "profile", "--line", "babylon", "--vehicle", "m7_10car", "--out", str(tmp_path)]
    assert run(base + ["--running-time-s", "0"]) == 2
    assert run(base + ["--running-time-s", "300", "--regen-receptivity", "1.5"]) == 2
    assert run(base + ["--running-time-s", "300", "--from", "XXX"]) == 2
    err = capsys.readouterr().err
    assert "receptivity" in err and "XXX" in err
