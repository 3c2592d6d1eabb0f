"""Studies of the seeds (001 Tables 5.2-5.3, Figs. 5.6-5.9; 000 Figs. 8-10): shapes and physics."""

from __future__ import annotations

import pytest

from netsim.cli import run
from netsim.foundation.paths import bundled_file
from netsim.vehicle import load_vehicle, train_params
from optimise.profiles import Resolution
from netsim import studies as st

COARSE = Resolution(40.0, 0.2)


def test_table5_2_scenarios():
    df = st.table5_2(published_times=False, loads=("peak",), resolution=COARSE)
    assert len(df) == 6
    peak = df[(df.load == "peak") & (df.method != "scenario_plan") & (df.method != "GA (001)")].set_index("scenario")
    ga = df[(df.load == "peak") & (df.method == "GA (001)")].iloc[0]
    assert peak.loc["IV", "net_energy_kwh"] <= ga.net_energy_kwh
    # I and III: the same flat-out run, III with regeneration (our 294 s / 253 kWh / 54.9 kWh)
    assert peak.loc["I", "running_time_s"] == pytest.approx(peak.loc["III", "running_time_s"])
    assert peak.loc["I", "running_time_s"] == pytest.approx(294.0, abs=0.5)
    assert peak.loc["I", "traction_energy_kwh"] == pytest.approx(253.4, abs=0.5)
    assert peak.loc["III", "regenerated_energy_kwh"] == pytest.approx(54.9, abs=0.3)
    # the optimiser (IV) beats coasting alone (II) and flat-out with regeneration (III)
    assert peak.loc["IV", "net_energy_kwh"] < peak.loc["II", "net_energy_kwh"]
    assert peak.loc["IV", "net_energy_kwh"] < peak.loc["III", "net_energy_kwh"]
    assert peak.loc["IV", "running_time_s"] <= 400.0


def test_table5_3_energy_falls_with_time_and_wess_helps():
    df = st.table5_3(times_s=(280, 400), resolution=COARSE)
    w = df[df.case == "with WESS"].set_index("expected_time_s")
    n = df[df.case == "no WESS"].set_index("expected_time_s")
    assert bool(w.loc[280, "flat_out"]) and bool(n.loc[280, "flat_out"])     # 280 s < flat-out 294 s
    assert w.loc[400, "net_energy_kwh"] < w.loc[280, "net_energy_kwh"]
    assert w.loc[400, "net_energy_kwh"] < n.loc[400, "net_energy_kwh"]


def test_scaled_vehicle_per_car():
    veh = load_vehicle(bundled_file("vehicles", "m7_10car.yaml"))
    v5 = st.scaled_vehicle(veh, 5)
    tp5, tp10 = train_params(v5, "peak"), train_params(st.scaled_vehicle(veh, 10), "peak")
    assert tp5.max_power_w == pytest.approx(tp10.max_power_w / 2)
    assert tp5.mass_kg == pytest.approx(tp10.mass_kg / 2)
    assert tp10.mass_kg == pytest.approx(veh.empty_mass_kg + 10 * 150 * 82)
    assert tp5.davis_c == pytest.approx(tp10.davis_c / 2)
    assert tp5.davis_a_n == pytest.approx(tp10.davis_a_n / 2)


def test_fig8_controls_and_golden_run():
    df = st.fig8(golden_time_s=None)
    assert len(df) == 9
    for al, g in df.groupby("alignment"):
        g = g.set_index("control")
        tc1 = g.loc["TC1"]
        # coasting saves energy and costs time (000 Fig. 8)
        assert g.loc["TC2", "net_energy_kwh"] <= tc1["net_energy_kwh"] + 1e-9
        assert g.loc["TC3", "running_time_s"] >= tc1["running_time_s"] - 1e-9
    # 000 Fig. 8: the least energy on the convex (dip) alignment with coasting, the most for TC1
    # on the concave (hump)
    lo, hi = df.loc[df.net_energy_kwh.idxmin()], df.loc[df.net_energy_kwh.idxmax()]
    assert lo.alignment == "convex" and lo.control in ("TC2", "TC3")
    assert (hi.alignment, hi.control) == ("concave", "TC1")
    # the golden run (DP, 170 s) needs less than every control of its alignment
    g = st.fig8(170.0, alignments=("convex",), resolution=COARSE)
    gold = g[g.control.str.startswith("golden")].iloc[0]
    assert gold.running_time_s <= 170.0
    assert gold.net_energy_kwh <= g.net_energy_kwh.min() + 1e-9


def test_fig9_earlier_coasting_less_energy_more_time():
    df = st.fig9(positions_m=(1000, 1800, 2600))
    for _, g in df.groupby("alignment"):
        g = g.sort_values("coast2_start_m")
        assert g.net_energy_kwh.is_monotonic_increasing
        assert g.running_time_s.is_monotonic_decreasing


def test_fig10_golden_run_not_worse_than_best_tc2():
    """On the level alignment the best TC2 (full power, then coast from the latest point that
    is on time) has the golden run's own structure, so the two agree to the time window
    (0.01 s of ~0.6 kWh/s); on the convex one the golden run is strictly better."""
    df = st.fig10(times_s=(165,), alignments=("level", "convex"), resolution=Resolution())
    for r in df.itertuples():
        assert r.golden_running_time_s <= 165.0 and r.tc2_running_time_s <= 165.0
    lv, cx = df.iloc[0], df.iloc[1]
    assert lv.golden_energy_kwh == pytest.approx(lv.tc2_energy_kwh, rel=5e-4)
    assert cx.golden_energy_kwh < cx.tc2_energy_kwh


def test_fig5_9_energy_rises_with_coasting_end_speed():
    df = st.fig5_9(coast_end_kmh=(50, 80, 110))
    assert df.net_energy_kwh.is_monotonic_increasing
    assert df.running_time_s.is_monotonic_decreasing


def test_study_cli_writes_csv_and_png(tmp_path):
    assert run(["study", "fig9", "--out", str(tmp_path)]) == 0
    assert (tmp_path / "fig9.csv").stat().st_size > 100
    assert (tmp_path / "fig9.png").stat().st_size > 1000
    assert run(["study", "fig9", "--out", str(tmp_path), "--running-time-s", "100"]) == 2


def test_study_plots_have_titles_and_labels_in_words(monkeypatch, tmp_path):
    """Every study's plot says what it shows (source figure or table) and labels its axes in
    words with units, never with a raw column name."""
    import pandas as pd

    import netsim.report
    shown = {}
    monkeypatch.setattr(netsim.report, "save_figure", lambda fig, path: shown.update(fig=fig))
    df = pd.DataFrame({"cars": [2, 4], "net_energy_per_car_kwh": [9.5, 9.5],
                       "net_energy_kwh": [19.0, 38.0], "running_time_s": [400.0, 400.0]})
    st.plot_study("fig5_8", df, tmp_path / "x.png")
    fig = shown["fig"]
    assert fig._suptitle.get_text().startswith("Allen (2022) Fig. 5.8")
    for ax in fig.axes:
        for label in (ax.get_xlabel(), ax.get_ylabel()):
            assert "[" in label and "_" not in label, label
    lo, hi = fig.axes[0].get_ylim()              # a constant per-car energy is shown, with room
    assert lo <= 9.5 <= hi and hi - lo > 1.0
    assert set(st.STUDY_TITLES) == set(st.STUDIES)
