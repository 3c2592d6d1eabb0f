"""Bad data files end with exit code 2 and one clear message naming file and field."""

from pathlib import Path

import yaml

from netsim.cli import run

M7 = Path("data/vehicles/m7_10car.yaml")
LINE = Path("data/lines/jamaica_eny.yaml")


def _write(tmp_path, name, data):
    p = tmp_path / name
    p.write_text(yaml.safe_dump(data), encoding="utf-8")
    return p


def _profile(tmp_path, vehicle=M7, line=LINE, *extra):
    return run(["profile", "--line", str(line), "--vehicle", str(vehicle), "--out",
                str(tmp_path / "out"), *extra])


def _one_line_error(capsys):
    err = capsys.readouterr().err.strip()
    assert "Traceback" not in err
    assert len(err.splitlines()) == 1
    return err


def test_unknown_key_in_vehicle(tmp_path, capsys):
    data = yaml.safe_load(M7.read_text())
    data["traction"]["max_powr_w"] = 1.0
    assert _profile(tmp_path, _write(tmp_path, "v.yaml", data)) == 2
    err = _one_line_error(capsys)
    assert "v.yaml" in err and "traction.max_powr_w" in err and "unknown key" in err


def test_negative_mass(tmp_path, capsys):
    data = yaml.safe_load(M7.read_text())
    data["empty_mass_kg"] = -5.0
    assert _profile(tmp_path, _write(tmp_path, "v.yaml", data)) == 2
    err = _one_line_error(capsys)
    assert "empty_mass_kg" in err and "greater than 0" in err


def test_non_increasing_chainage(tmp_path, capsys):
    data = yaml.safe_load(LINE.read_text())
    data["stations"][1]["chainage_m"] = -10.0
    assert _profile(tmp_path, M7, _write(tmp_path, "l.yaml", data)) == 2
    err = _one_line_error(capsys)
    assert "l.yaml" in err and "stations[1].chainage_m" in err and "increase" in err


def test_station_code_not_on_the_line(tmp_path, capsys):
    assert _profile(tmp_path, M7, LINE, "--from", "XYZ") == 2
    err = _one_line_error(capsys)
    assert "XYZ" in err and "--from" in err and "JAM" in err


def test_missing_file(tmp_path, capsys):
    assert _profile(tmp_path, tmp_path / "nope.yaml") == 2
    assert "nope.yaml: file not found" in _one_line_error(capsys)


def test_invalid_yaml(tmp_path, capsys):
    p = tmp_path / "bad.yaml"
    p.write_text("a: [1, 2\n", encoding="utf-8")
    assert _profile(tmp_path, p) == 2
    assert "not valid YAML" in _one_line_error(capsys)


def test_wrong_schema_version(tmp_path, capsys):
    data = yaml.safe_load(M7.read_text())
    data["schema_version"] = 2
    assert _profile(tmp_path, _write(tmp_path, "v.yaml", data)) == 2
    assert "schema_version" in _one_line_error(capsys)


def test_unknown_load_level(tmp_path, capsys):
    assert _profile(tmp_path, M7, LINE, "--load", "crush") == 2
    assert "crush" in _one_line_error(capsys)


def test_scenario_ii_needs_running_time(tmp_path, capsys):
    assert _profile(tmp_path, M7, LINE, "--scenario", "II") == 2
    assert "--running-time-s" in _one_line_error(capsys)


def test_coasting_that_stalls_is_reported(tmp_path, capsys):
    assert _profile(tmp_path, M7, LINE, "--coast-start-m", "300") == 2
    assert "stops at" in _one_line_error(capsys)


def test_all_bundled_data_files_validate():
    from netsim.line import load_line
    from netsim.vehicle import load_vehicle
    for p in Path("data/lines").glob("*.yaml"):
        load_line(p)
    for p in Path("data/vehicles").glob("*.yaml"):
        load_vehicle(p)
