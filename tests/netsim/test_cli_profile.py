import json

import pandas as pd

from netsim.cli import run
from netsim.single_train import CSV_COLUMNS


def test_profile_writes_csv_json_png(tmp_path, capsys):
    out = tmp_path / "p"
    assert run(["profile", "--line", "babylon", "--vehicle", "m7_10car", "--from", "RVC", "--to", "BWN",
                "--scenario", "III", "--out", str(out)]) == 0
    df = pd.read_csv(out / "profile.csv")
    assert list(df.columns) == CSV_COLUMNS
    assert df["position_m"].is_monotonic_increasing
    assert df["time_s"].is_monotonic_increasing
    s = json.loads((out / "summary.json").read_text())
    for key in ("running_time_s", "distance_m", "traction_energy_kwh", "regenerated_energy_kwh",
                "net_energy_kwh", "max_speed_m_per_s", "stop_error_m", "time_in_regime_s"):
        assert key in s
    assert abs(s["distance_m"] - 3218.7) < 0.1
    assert df["energy_kwh"].iloc[-1] == s["net_energy_kwh"] or abs(df["energy_kwh"].iloc[-1] - s["net_energy_kwh"]) < 1e-6
    assert (out / "profile.png").stat().st_size > 10_000
    assert "net energy" in capsys.readouterr().out


def test_profile_with_kim_chien_control(tmp_path):
    out = tmp_path / "k"
    assert run(["profile", "--line", "kim_chien_concave", "--vehicle", "kim_chien_6car",
                "--control", "TC2", "--out", str(out)]) == 0
    s = json.loads((out / "summary.json").read_text())
    assert s["time_in_regime_s"]["coast1"] > 0
    assert abs(s["plan"]["coast1_speed_m_per_s"] - 97 / 3.6) < 1e-9     # 000 Table 2, concave


def test_line_parabolic_generator(tmp_path):
    from netsim.alignments import parabolic_elevation_m
    from netsim.line import load_line
    out = tmp_path / "cx.yaml"
    assert run(["line", "parabolic", "--spacing-m", "3600", "--dip-m", "27.4", "--out", str(out)]) == 0
    path = load_line(out).path("A", "B")
    for x in (0.0, 600.0, 1800.0, 3000.0, 3600.0):
        assert abs(path.elevation_m(x) - parabolic_elevation_m(x, 3600, 27.4)) < 1e-6
    assert abs(path.elevation_m(1800.0) + 27.4) < 1e-9      # the dip d at mid-spacing
