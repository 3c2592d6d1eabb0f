"""Network and WESS files: the schema rejects bad content with one message naming the field."""

from __future__ import annotations

from pathlib import Path

import pytest
import yaml

from netsim.foundation.errors import InputError
from power import build_network, load_network, load_network_with_wess, load_wess, with_wess

BABYLON = Path("data/networks/babylon.yaml")


def _write(tmp_path, data, name="net.yaml"):
    p = tmp_path / name
    p.write_text(yaml.safe_dump(data), encoding="utf-8")
    return p


def _base():
    return yaml.safe_load(BABYLON.read_text(encoding="utf-8"))


def test_babylon_loads_with_documented_layout():
    cfg = load_network(BABYLON)
    assert cfg.tracks == 2 and cfg.nominal_voltage_v == 750
    assert cfg.line_end_m == pytest.approx((27.7 - 9.0) * 1609.344, abs=1)
    names = [s.name for s in cfg.substations]
    for named in ("Meadowbrook", "Bellmore", "Ocean Avenue"):
        assert named in names
    xs = [s.chainage_m for s in cfg.substations]
    assert 10 <= len(xs) <= 14
    gaps = [b - a for a, b in zip(xs, xs[1:])]
    assert 2000 <= sum(gaps) / len(gaps) <= 2600 and max(gaps) < 3000
    assert cfg.train_limits.max_voltage_v == 900 and cfg.train_limits.min_voltage_v == 500
    assert all(not s.reversible for s in cfg.substations)


def test_example_wess_file_replaces_and_adds():
    cfg = load_network_with_wess(BABYLON, "data/networks/babylon_wess_example.yaml")
    assert [w.name for w in cfg.wess] == ["WESS Valley Stream", "WESS Baldwin", "WESS Merrick"]
    wf = load_wess("data/networks/babylon_wess_example.yaml")
    twice = with_wess(cfg, wf.wess[:1], replace=True)
    assert len(twice.wess) == 1
    with pytest.raises(InputError, match="used twice"):
        with_wess(cfg, wf.wess[:1], replace=False)
    net = build_network(cfg)
    assert net.n_wess == 3 and net.bus_x.size == 13 + 3


@pytest.mark.parametrize("mutate, where, what", [
    (lambda d: d.update(colour="red"), "colour", "unknown key"),
    (lambda d: d["conductors"].update(third_rail_ohm_per_km=-0.01),
     "conductors.third_rail_ohm_per_km", "greater than 0"),
    (lambda d: d["substations"][3].update(source_resistance_ohm=-1),
     "substations[3].source_resistance_ohm", "greater than 0"),
    (lambda d: d["substations"][4].update(chainage_m=1000), "substations",
     "substations[4].chainage_m"),
    (lambda d: d["substations"][-1].update(chainage_m=40000), "(top level)",
     "outside the line"),
    (lambda d: d["train_limits"].update(min_voltage_v=700), "train_limits",
     "min_voltage_v < current_limit_start_v"),
    (lambda d: d.update(tracks=0), "tracks", "greater than or equal to 1"),
    (lambda d: d["substations"][0].pop("no_load_voltage_v"), "substations[0].no_load_voltage_v",
     "required"),
])
def test_bad_network_yaml_names_the_field(tmp_path, mutate, where, what):
    d = _base()
    mutate(d)
    p = _write(tmp_path, d)
    with pytest.raises(InputError) as e:
        load_network(p)
    msg = str(e.value)
    assert str(p) in msg and where in msg and what in msg
    assert "\n" not in msg


@pytest.mark.parametrize("mutate, what", [
    (lambda w: w.update(soc_initial=0.95), "soc_initial"),
    (lambda w: w.update(charge_efficiency=1.2), "less than or equal to 1"),
    (lambda w: w.update(discharge_threshold_v=900), "discharge_threshold_v < charge_threshold_v"),
    (lambda w: w.update(power_kw=0), "greater than 0"),
    (lambda w: w.update(size="big"), "unknown key"),
])
def test_bad_wess_yaml_is_rejected(tmp_path, mutate, what):
    d = yaml.safe_load(Path("data/networks/babylon_wess_example.yaml").read_text())
    mutate(d["wess"][1])
    p = _write(tmp_path, d, "wess.yaml")
    with pytest.raises(InputError) as e:
        load_network_with_wess(BABYLON, p)
    assert what in str(e.value) and "wess[1]" in str(e.value)


def test_wess_off_the_line_or_above_train_limit_is_rejected(tmp_path):
    d = yaml.safe_load(Path("data/networks/babylon_wess_example.yaml").read_text())
    d["wess"][0]["chainage_m"] = 50000
    with pytest.raises(InputError, match=r"wess\[0\].chainage_m"):
        load_network_with_wess(BABYLON, _write(tmp_path, d, "w1.yaml"))
    d = yaml.safe_load(Path("data/networks/babylon_wess_example.yaml").read_text())
    d["wess"][2]["charge_threshold_v"] = 950
    d["wess"][2]["discharge_threshold_v"] = 800
    with pytest.raises(InputError, match="below train_limits.max_voltage_v"):
        load_network_with_wess(BABYLON, _write(tmp_path, d, "w2.yaml"))
