"""``netsim whatif wess``: storage designs on one timetable, each row equal to ``netsim run
--wess`` by hand; the run without storage comes first."""

from __future__ import annotations

import json

import pandas as pd
import pytest

from netsim.cli import run as cli
from netsim.foundation.paths import bundled_file


def test_designs_compared_and_equal_by_hand(small_tt, tmp_path):
    design = str(bundled_file("networks", "babylon_wess_example.yaml"))
    small = tmp_path / "small_wess.yaml"          # the same stores at a tenth of the energy
    small.write_text(open(design).read().replace("energy_kwh: 40", "energy_kwh: 4"))
    out = tmp_path / "study"
    assert cli(["whatif", "wess", str(small_tt), "--design", f"{design},{small}", "--plans", "coasting",
                "--workers", "0", "--no-progress", "--out", str(out)]) == 0
    tab = pd.read_csv(out / "scenarios.csv")
    assert list(tab["scenario"]) == ["design=none", "design=babylon_wess_example", "design=small_wess"]
    none, big, little = (tab.iloc[i] for i in range(3))
    assert none["regen_to_wess_kwh"] == 0 and big["regen_to_wess_kwh"] > 0
    assert big["regen_burnt_kwh"] < little["regen_burnt_kwh"] <= none["regen_burnt_kwh"]
    assert big["substation_energy_kwh"] < none["substation_energy_kwh"]
    by_hand = tmp_path / "by_hand"
    assert cli(["run", str(small_tt), "--service", "weekday", "--plans", "coasting", "--wess", design,
                "--out", str(by_hand)]) == 0
    day = json.loads((by_hand / "summary.json").read_text())["service_days"]["weekday"]
    for k in ("substation_energy_kwh", "regen_to_wess_kwh", "regen_burnt_kwh", "wess_loss_kwh",
              "min_train_voltage_v", "mean_delay_s"):
        assert big[k] == pytest.approx(day[k], rel=1e-12), k
    assert (out / "ledger.png").exists() and (out / "report.html").exists()
