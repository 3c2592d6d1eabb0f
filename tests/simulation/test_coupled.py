"""The simulation coupled with the DC network: regeneration shared between trains, burnt,
or stored; every ledger closes; an impossible demand ends as curtailed traction."""

import numpy as np
import pytest
import yaml

from netsim.runner import RunConfig, run_timetable

WESS_RVC = {"schema_version": 1, "replace": True, "wess": [{
    "name": "WESS Rockville Centre", "chainage_m": 16576.2, "energy_kwh": 40, "power_kw": 2400,
    "charge_efficiency": 0.95, "discharge_efficiency": 0.9, "soc_min": 0.1, "soc_max": 0.9,
    "soc_initial": 0.1, "charge_threshold_v": 860, "discharge_threshold_v": 780}]}


def day(timetable, **kw):
    res = run_timetable(RunConfig(timetable=timetable, services=("weekday",), supply="network", **kw))
    return res.days["weekday"]


@pytest.fixture(scope="module")
def sync():
    return day("timetables/two_train_sync.csv")


@pytest.fixture(scope="module")
def shifted():
    return day("timetables/two_train_sync_shifted.csv")


@pytest.fixture(scope="module")
def shifted_wess(tmp_path_factory):
    p = tmp_path_factory.mktemp("w") / "wess_rvc.yaml"
    p.write_text(yaml.safe_dump(WESS_RVC), encoding="utf-8")
    return day("timetables/two_train_sync_shifted.csv", wess=str(p))


def test_ledgers_close(sync, shifted, shifted_wess):
    for d in (sync, shifted, shifted_wess):
        s = d.summary
        assert abs(s["energy_balance_error"]) < 1e-3
        assert abs(s["network_balance_error"]) < 1e-9
        assert s["max_train_voltage_v"] <= 900.0 + 0.01      # the train limit (EN 50163 Umax1)
        assert s["min_train_voltage_v"] >= 500.0 - 1e-6


def test_synchronised_braking_feeds_the_accelerating_train(sync, shifted):
    a, b = sync.summary, shifted.summary
    # in sync the westbound train departs while the eastbound one brakes into the same
    # station: most of the accepted regeneration is reused; apart, nobody takes it (diode
    # substations) and it is burnt
    assert a["regen_reused_by_trains_kwh"] > 20.0
    assert b["regen_reused_by_trains_kwh"] < 0.1 * a["regen_reused_by_trains_kwh"]
    assert b["regen_burnt_kwh"] == pytest.approx(b["regen_offered_kwh"], rel=0.05)
    assert a["regen_burnt_kwh"] < b["regen_burnt_kwh"] - 20.0
    # substation energy falls by the regeneration reused minus the extra losses (and the
    # small difference in traction delivered when the voltages differ): the ledger identity
    d_sub = b["substation_energy_kwh"] - a["substation_energy_kwh"]
    d_reg = a["regen_offered_kwh"] - a["regen_burnt_kwh"] - (b["regen_offered_kwh"] - b["regen_burnt_kwh"])
    d_loss = (a["line_loss_kwh"] + a["substation_loss_kwh"] + a["feeder_loss_kwh"]) \
        - (b["line_loss_kwh"] + b["substation_loss_kwh"] + b["feeder_loss_kwh"])
    d_trac = b["delivered_to_trains_kwh"] - a["delivered_to_trains_kwh"]
    assert d_sub == pytest.approx(d_reg - d_loss + d_trac, rel=1e-6)
    assert d_sub > 0.5 * d_reg
    # reuse can never exceed what was offered while the other train drew power
    assert a["regen_reused_by_trains_kwh"] <= a["regen_offered_kwh"] + 1e-9


def test_wess_stores_and_gives_back_with_its_efficiencies(shifted, shifted_wess):
    a, w = shifted.summary, shifted_wess.summary
    assert w["regen_to_wess_kwh"] > 5.0
    assert w["wess_discharge_kwh"] > 1.0
    assert w["regen_burnt_kwh"] < a["regen_burnt_kwh"] - 5.0
    assert w["substation_energy_kwh"] < a["substation_energy_kwh"]
    eta_c, eta_d = 0.95, 0.9
    assert w["wess_loss_kwh"] == pytest.approx(
        w["wess_charge_kwh"] * (1 - eta_c) + w["wess_discharge_kwh"] * (1 / eta_d - 1), rel=1e-6)
    soc = shifted_wess.supply_series["wess_soc"]
    assert soc.min() >= 0.1 - 1e-9 and soc.max() <= 0.9 + 1e-9
    # stored energy: charge x eta_c - discharge / eta_d = (soc_end - soc_start) x capacity
    stored = w["wess_charge_kwh"] * eta_c - w["wess_discharge_kwh"] / eta_d
    assert stored == pytest.approx((w["wess_soc_end"][0] - 0.1) * 40.0, rel=1e-6, abs=1e-6)


def test_a_network_too_weak_for_the_demand_curtails_traction(tmp_path):
    net = yaml.safe_load(open("data/networks/babylon.yaml"))
    net["substations"] = [s for s in net["substations"] if s["name"] in ("Jamaica", "Seaford")]
    p = tmp_path / "weak.yaml"
    p.write_text(yaml.safe_dump(net), encoding="utf-8")
    weak = day("timetables/two_train_sync.csv", network=str(p))
    ideal = run_timetable(RunConfig(timetable="timetables/two_train_sync.csv", services=("weekday",), supply="ideal"))
    s = weak.summary
    assert s["min_train_voltage_v"] >= 500.0 - 1e-6          # curtailed, not collapsed
    assert s["network_resteps"] > 0
    assert abs(s["energy_balance_error"]) < 1e-3
    late = [r["arrival_delay_s"] for r in weak.stop_rows if r["arrival_delay_s"] is not None]
    assert max(late) > 30.0                                   # the trains run slower
    assert s["traction_energy_kwh"] < ideal.days["weekday"].summary["traction_energy_kwh"]


def test_the_vehicles_line_current_limit_holds_in_every_tick(tmp_path):
    """A vehicle file with a 4 kA line-current limit (and a 520 V cutout): no motoring tick
    of either train draws more, the trains run later than without it, the ledger closes."""
    veh = yaml.safe_load(open("data/vehicles/m7_10car.yaml"))
    veh["max_line_current_a"] = 4000.0
    veh["low_voltage_cutout_v"] = 520.0
    vp = tmp_path / "m7_4ka.yaml"
    vp.write_text(yaml.safe_dump(veh), encoding="utf-8")
    tt = open("timetables/two_train_sync.csv").read().replace(",m7_10car,", ",,")
    tp = tmp_path / "tt.csv"
    tp.write_text(tt, encoding="utf-8")
    lim = day(str(tp), vehicle=str(vp))            # trips that name no vehicle get this one
    base = day("timetables/two_train_sync.csv")
    ser = lim.series
    p, v = np.asarray(ser["power_w"]), np.asarray(ser["voltage_v"])
    # the kernel's tick power (series) may exceed what the network granted by the re-step
    # tolerance, netsim.coupling.CURTAIL_TOL_W = 100 W (0.13 A at 750 V)
    assert (p[p > 0] / v[p > 0]).max() <= 4000.0 + 100.0 / 700.0
    assert (p[p > 0] / v[p > 0]).max() >= 4000.0 * (1 - 1e-3)      # it binds
    s = lim.summary
    assert abs(s["energy_balance_error"]) < 1e-5
    assert abs(s["network_balance_error"]) < 1e-9
    assert s["network_resteps"] > base.summary["network_resteps"]
    late = [r["arrival_delay_s"] or 0.0 for r in lim.stop_rows]
    late0 = [r["arrival_delay_s"] or 0.0 for r in base.stop_rows]
    assert max(late) > max(late0) + 1.0
