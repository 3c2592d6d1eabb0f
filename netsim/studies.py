"""The seeds' speed-profile analyses, reproduced with our kernel and optimiser.

Each study is a pure function returning a :class:`pandas.DataFrame` (one row per case, SI and
kWh columns, published values beside ours where the seed prints them); ``plot_study`` draws it.
``netsim study NAME --out DIR`` writes ``NAME.csv`` and ``NAME.png``.

Energies: ``traction_energy_kwh`` at the shoe, ``regenerated_energy_kwh`` returned at the shoe
(kernel, ideal supply), ``net_energy_kwh`` = traction - receptivity x regenerated (no
auxiliaries, as the seeds' "energy consumed").

001 (Allen 2022): case study Jamaica - East New York (``jamaica_eny``), M7 10-car (``m7_10car``).
000 (Kim & Chien 2010): the 3,600 m level / convex / concave alignments, 6-car train.
"""

from __future__ import annotations

import dataclasses
from pathlib import Path as FsPath
from typing import Callable

import numpy as np
import pandas as pd

from netsim.driving import earliest_on_time, kim_chien_plan, run_profile, scenario_plan
from netsim.line import load_line
from netsim.foundation.paths import resolve_data_file
from netsim.tps import DrivingPlan, StallError
from netsim.foundation.units import J_PER_KWH, KMH_M_PER_S
from netsim.vehicle import VehicleFile, load_vehicle, train_params

from optimise.profiles import Resolution, optimise_dp, optimise_ga

SCHEDULED_S = 400.0     # 001 Table 5.3: "400 (sched.)", the scheduled Jamaica - ENY running time

# 001 Table 5.2 (energy kWh, travel time s) by scenario and load
TABLE_5_2 = {("I", "peak"): (214.4, 294.8), ("II", "peak"): (97.2, 349.5),
             ("III", "peak"): (144.1, 294.8), ("IV", "peak"): (95.1, 334.2),
             ("I", "offpeak"): (207.7, 290.8), ("II", "offpeak"): (99.5, 349.1),
             ("III", "offpeak"): (143.1, 290.8), ("IV", "offpeak"): (91.1, 349.8)}
# 001 Table 5.3: expected time -> (E with WESS, E no WESS, regenerated with WESS, actual t with, without)
TABLE_5_3 = {280: (144.1, 214.4, 70.3, 294.8, 294.8), 340: (92.8, 106.1, 15.8, 337.2, 339.3),
             400: (84.2, 83.7, 7.7, 346.8, 375.6), 460: (84.2, 83.7, 3.8, 373.8, 426.9),
             520: (84.2, 83.7, 3.8, 374.0, 427.8)}


def _jam_eny(load: str = "peak", vehicle: VehicleFile | None = None):
    line = load_line(resolve_data_file("jamaica_eny", "lines"))
    veh = vehicle or load_vehicle(resolve_data_file("m7_10car", "vehicles"))
    return line, line.path("JAM", "ENY"), train_params(veh, load)


def _row(res, receptivity: float) -> dict:
    t = res.run.totals
    return {"running_time_s": t.time_s, "traction_energy_kwh": t.traction_elec_j / J_PER_KWH,
            "regenerated_energy_kwh": t.regen_elec_j / J_PER_KWH,
            "net_energy_kwh": (t.traction_elec_j - receptivity * t.regen_elec_j) / J_PER_KWH,
            "max_speed_kmh": max([r.v for r in res.run.records or []] + [0.0]) * 3.6
            if res.run.records else float("nan")}


def table5_2(running_time_s: float = SCHEDULED_S, *, published_times: bool = True,
             loads=("peak", "offpeak"), resolution: Resolution = Resolution()) -> pd.DataFrame:
    """001 Table 5.2: scenarios I-IV, peak and off-peak, for ``running_time_s`` (the scheduled
    400 s): I / III flat-out (without / with regeneration); II as the kernel's scenario II (cruise
    at the top speed, then coast as early as the time allows) and as the optimum without
    regeneration (DP, receptivity 0); IV by the DP (receptivity 1) and by the seed's GA. With
    ``published_times`` also II and IV (DP) for Table 5.2's own travel times."""
    rows = []
    for load in loads:
        _, path, tp = _jam_eny(load)
        cases = [("I", "kernel", None), ("III", "kernel", None), ("II", "kernel", running_time_s),
                 ("II", "dp", running_time_s), ("IV", "dp", running_time_s), ("IV", "ga", running_time_s)]
        if published_times:
            cases += [("II", "dp", TABLE_5_2[("II", load)][1]), ("IV", "dp", TABLE_5_2[("IV", load)][1])]
        for sc, how, T in cases:
            rec = 1.0 if sc in ("III", "IV") else 0.0
            if how == "dp":
                res = optimise_dp(tp, path, T, rec, resolution=resolution).result
            elif how == "ga":
                res = optimise_ga(tp, path, T, rec).result
            else:
                res = scenario_plan(sc, tp, path, running_time_s=T)
                res = run_profile(tp, path, res.plan)        # recorded
            pe, pt = TABLE_5_2[(sc, load)]
            method = {"kernel": "scenario_plan" if sc == "II" else "flat-out", "dp": "DP", "ga": "GA (001)"}[how]
            rows.append({"scenario": sc, "method": method, "load": load, "running_time_target_s": T,
                         **_row(res, rec), "traction_work_kwh": res.run.totals.traction_work_j / J_PER_KWH,
                         "published_energy_kwh": pe, "published_time_s": pt})
    return pd.DataFrame(rows)


def table5_3(times_s=(280, 340, 400, 460, 520), load: str = "peak", *,
             resolution: Resolution = Resolution()) -> pd.DataFrame:
    """001 Table 5.3: minimum energy for expected travel times, with WESS (receptivity 1) and
    without (0)."""
    _, path, tp = _jam_eny(load)
    rows = []
    for T in times_s:
        pub = TABLE_5_3.get(int(T))
        for wess, rec in (("with WESS", 1.0), ("no WESS", 0.0)):
            o = optimise_dp(tp, path, float(T), rec, resolution=resolution)
            r = {"expected_time_s": T, "case": wess, **_row(o.result, rec), "flat_out": o.info.get("flat_out")}
            if pub:
                r["published_energy_kwh"] = pub[0] if rec else pub[1]
                r["published_regenerated_kwh"] = pub[2] if rec else 0.0
                r["published_time_s"] = pub[3] if rec else pub[4]
            rows.append(r)
    return pd.DataFrame(rows)


def fig5_6(speeds_kmh=(70, 80, 90, 100, 105, 110, 115, 120), running_time_s: float = SCHEDULED_S,
           load: str = "peak", *, resolution: Resolution = Resolution()) -> pd.DataFrame:
    """001 Fig. 5.6: minimum energy (scenario IV) and travel time vs the maximum operating speed."""
    _, path, tp0 = _jam_eny(load)
    rows = []
    for vk in speeds_kmh:
        tp = dataclasses.replace(tp0, max_speed_m_per_s=vk * KMH_M_PER_S)
        o = optimise_dp(tp, path, running_time_s, 1.0, resolution=resolution)
        rows.append({**_row(o.result, 1.0), "speed_cap_kmh": vk, "flat_out": o.info.get("flat_out")})
    return pd.DataFrame(rows)


def scaled_vehicle(veh: VehicleFile, cars: int, passengers_per_car: float = 150.0,
                   passenger_kg: float = 82.0) -> VehicleFile:
    """The formation scaled to ``cars``: empty mass, power, regenerative limits per car;
    payload 150 passengers x 82 kg per car (001 §5.2.3.4); resistance from the modified Davis
    formula with the new car count and mass (per car by construction)."""
    f = cars / veh.cars
    tr = veh.traction.model_copy(update={"max_power_w": veh.traction.max_power_w * f,
                                         "max_force_n": veh.traction.max_force_n * f if veh.traction.max_force_n else None})
    rb = veh.regenerative_braking
    if rb is not None:
        rb = rb.model_copy(update={"max_power_w": rb.max_power_w * f, "max_force_n": rb.max_force_n * f})
    pay = {k: cars * passengers_per_car * passenger_kg if k == "peak" else v * f
           for k, v in veh.payload_kg.items()}
    return veh.model_copy(update={"cars": cars, "empty_mass_kg": veh.empty_mass_kg * f, "payload_kg": pay,
                                  "traction": tr, "regenerative_braking": rb,
                                  "auxiliary_power_w": veh.auxiliary_power_w * f,
                                  "name": f"{veh.name} scaled to {cars} cars"})


def fig5_8(cars=(2, 4, 6, 8, 10, 12), running_time_s: float = SCHEDULED_S, *,
           resolution: Resolution = Resolution()) -> pd.DataFrame:
    """001 Fig. 5.8: minimum energy per car vs cars per train (peak, scenario IV)."""
    veh = load_vehicle(resolve_data_file("m7_10car", "vehicles"))
    rows = []
    for n in cars:
        _, path, tp = _jam_eny("peak", scaled_vehicle(veh, n))
        o = optimise_dp(tp, path, running_time_s, 1.0, resolution=resolution)
        r = _row(o.result, 1.0)
        rows.append({"cars": n, **r, "net_energy_per_car_kwh": r["net_energy_kwh"] / n,
                     "mass_t": tp.mass_kg / 1000})
    return pd.DataFrame(rows)


def fig5_9(coast_end_kmh=tuple(range(40, 121, 10)), max_speed_kmh: float = 120.0,
           running_time_s: float = SCHEDULED_S, load: str = "peak") -> pd.DataFrame:
    """001 Fig. 5.9: energy vs the coasting-termination speed V_c (maximum speed held at
    ``max_speed_kmh``, regeneration with receptivity 1); whether the run meets the time."""
    _, path, tp = _jam_eny(load)
    rows = []
    for vc in coast_end_kmh:
        plan = DrivingPlan(max_speed_kmh * KMH_M_PER_S, coast_end_speed_m_per_s=vc * KMH_M_PER_S,
                           regen=True, label=f"V_c {vc} km/h")
        try:
            res = run_profile(tp, path, plan)
        except StallError:
            rows.append({"coast_end_speed_kmh": vc, "stalled": True})
            continue
        r = _row(res, 1.0)
        rows.append({"coast_end_speed_kmh": vc, **r, "meets_time": r["running_time_s"] <= running_time_s,
                     "stalled": False})
    return pd.DataFrame(rows)


def _kc(alignment: str):
    line = load_line(resolve_data_file(f"kim_chien_{alignment}", "lines"))
    tp = train_params(load_vehicle(resolve_data_file("kim_chien_6car", "vehicles")))
    return line, line.path("A", "B"), tp


def fig8(golden_time_s: float | None = 170.0, *, alignments=("level", "convex", "concave"),
         resolution: Resolution = Resolution()) -> pd.DataFrame:
    """000 Fig. 8: energy and travel time for TC1-TC3 on level / convex / concave, plus the
    golden run (the DP minimum energy, no regeneration) for ``golden_time_s`` (None: none)."""
    rows = []
    for al in alignments:
        _, path, tp = _kc(al)
        for c in ("TC1", "TC2", "TC3"):
            res = run_profile(tp, path, kim_chien_plan(c, al))
            rows.append({"alignment": al, "control": c, **_row(res, 0.0)})
        if golden_time_s is None:
            continue
        o = optimise_dp(tp, path, golden_time_s, 0.0, resolution=resolution)
        rows.append({"alignment": al, "control": f"golden (DP, T={golden_time_s:g} s)", **_row(o.result, 0.0)})
    return pd.DataFrame(rows)


def fig9(positions_m=tuple(range(600, 3601, 200)), alignments=("level", "convex")) -> pd.DataFrame:
    """000 Fig. 9: energy and travel time vs the 2nd-coasting position (TC2, V_M 105 km/h)."""
    rows = []
    for al in alignments:
        _, path, tp = _kc(al)
        for x in positions_m:
            try:
                res = run_profile(tp, path, kim_chien_plan("TC2", al, coast2_start_m=float(x)))
            except StallError:
                continue
            rows.append({"alignment": al, "coast2_start_m": x, **_row(res, 0.0)})
    return pd.DataFrame(rows)


def _earliest_coast(tp, path, al, T) -> tuple[float | None, object]:
    """Earliest 2nd-coasting position of TC2 that arrives within T (energy falls as the coast
    starts earlier, time rises), to 0.5 m (:func:`netsim.driving.earliest_on_time`)."""
    def run(x):
        try:
            return run_profile(tp, path, kim_chien_plan("TC2", al, coast2_start_m=x), record=True)
        except StallError:
            return None
    late = run(path.length_m)
    if late is None or late.running_time_s > T:
        return None, late
    return earliest_on_time(run, 0.0, path.length_m, T, xtol=0.5, known={path.length_m: late})


def fig10(times_s=tuple(range(150, 186, 5)), alignments=("level", "convex"), *,
          resolution: Resolution = Resolution()) -> pd.DataFrame:
    """000 Fig. 10: optimal 2nd-coasting position (TC2) and its energy vs allowable travel
    time, beside the DP golden run for the same time."""
    rows = []
    for al in alignments:
        _, path, tp = _kc(al)
        for T in times_s:
            x, res = _earliest_coast(tp, path, al, float(T))
            o = optimise_dp(tp, path, float(T), 0.0, resolution=resolution)
            r = {"alignment": al, "allowable_time_s": T, "coast2_start_m": x}
            if res is not None and x is not None:
                rr = _row(res, 0.0)
                r.update({"tc2_running_time_s": rr["running_time_s"], "tc2_energy_kwh": rr["net_energy_kwh"]})
            r.update({"golden_running_time_s": o.running_time_s, "golden_energy_kwh": o.net_energy_kwh,
                      "golden_flat_out": o.info.get("flat_out")})
            rows.append(r)
    return pd.DataFrame(rows)


STUDIES: dict[str, Callable[..., pd.DataFrame]] = {
    "table5_2": table5_2, "table5_3": table5_3, "fig5_6": fig5_6, "fig5_8": fig5_8,
    "fig5_9": fig5_9, "fig8": fig8, "fig9": fig9, "fig10": fig10}


# what each study shows, as its plot's title
STUDY_TITLES = {
    "table5_2": "Allen (2022) Table 5.2: JAM-ENY scenarios, net energy and running time against the published values",
    "table5_3": "Allen (2022) Table 5.3: net energy and running time against the expected travel time",
    "fig5_6": "Allen (2022) Fig. 5.6: net energy against the speed cap",
    "fig5_8": "Allen (2022) Fig. 5.8: net energy per car against the train length",
    "fig5_9": "Allen (2022) Fig. 5.9: net energy against the coasting-termination speed",
    "fig8": "Kim & Chien (2010) Fig. 8: energy and travel time of the train controls by alignment",
    "fig9": "Kim & Chien (2010) Fig. 9: energy and travel time against the 2nd coasting position",
    "fig10": "Kim & Chien (2010) Fig. 10: optimal 2nd coasting position and energy against the allowable time",
}

# column names as axis labels, in words with their units
AXIS_LABELS = {
    "speed_cap_kmh": "speed cap [km/h]",
    "cars": "train length [cars]",
    "coast_end_speed_kmh": "coasting-termination speed [km/h]",
    "net_energy_kwh": "net energy [kWh]",
    "net_energy_per_car_kwh": "net energy per car [kWh]",
}


def plot_study(name: str, df: pd.DataFrame, out: FsPath) -> None:
    """One PNG per study (matplotlib, Agg): a title naming the source figure or table, and axes
    labelled in words with units. Net energy is traction + auxiliaries - regeneration at the
    shoe (docs/inputs-and-outputs.md)."""
    from netsim.report import plt, save_figure
    fig, axes = plt.subplots(1, 2, figsize=(11, 4.2))
    a1, a2 = axes
    if name in ("table5_2",):
        lab = [f"{r.scenario} {r.method} {r.load}"
               + ("" if pd.isna(r.running_time_target_s) else f" T={r.running_time_target_s:g}")
               for r in df.itertuples()]
        fig.set_size_inches(14, 5.5)
        x = np.arange(len(df))
        a1.bar(x - 0.2, df.net_energy_kwh, 0.4, label="netsim")
        a1.bar(x + 0.2, df.published_energy_kwh, 0.4, label="001 Table 5.2")
        a2.bar(x - 0.2, df.running_time_s, 0.4, label="netsim")
        a2.bar(x + 0.2, df.published_time_s, 0.4, label="001 Table 5.2")
        for a in axes:
            a.set_xticks(x, lab, fontsize=7, rotation=90)
        a1.set_ylabel("net energy [kWh]")
        a2.set_ylabel("running time [s]")
    elif name == "table5_3":
        for case, g in df.groupby("case"):
            a1.plot(g.expected_time_s, g.net_energy_kwh, "o-", label=f"netsim {case}")
            if "published_energy_kwh" in g:
                a1.plot(g.expected_time_s, g.published_energy_kwh, "x--", label=f"001 {case}")
            a2.plot(g.expected_time_s, g.running_time_s, "o-", label=f"netsim {case}")
            if "published_time_s" in g:
                a2.plot(g.expected_time_s, g.published_time_s, "x--", label=f"001 {case}")
        a1.set_xlabel("expected travel time [s]")
        a2.set_xlabel("expected travel time [s]")
        a1.set_ylabel("net energy [kWh]")
        a2.set_ylabel("actual running time [s]")
    elif name in ("fig5_6", "fig5_8", "fig5_9"):
        xcol = {"fig5_6": "speed_cap_kmh", "fig5_8": "cars", "fig5_9": "coast_end_speed_kmh"}[name]
        ycol = "net_energy_per_car_kwh" if name == "fig5_8" else "net_energy_kwh"
        d = df.dropna(subset=[ycol]) if ycol in df else df
        a1.plot(d[xcol], d[ycol], "o-", label="netsim")
        a2.plot(d[xcol], d["running_time_s"] if name != "fig5_8" else d["net_energy_kwh"], "o-", label="netsim")
        a1.set_xlabel(AXIS_LABELS[xcol])
        a2.set_xlabel(AXIS_LABELS[xcol])
        a1.set_ylabel(AXIS_LABELS[ycol])
        a2.set_ylabel("running time [s]" if name != "fig5_8" else "net energy per train [kWh]")
    elif name == "fig8":
        for al, g in df.groupby("alignment"):
            a1.scatter(g.running_time_s, g.net_energy_kwh, label=al)
            for r in g.itertuples():
                a1.annotate(r.control.split(" ")[0], (r.running_time_s, r.net_energy_kwh), fontsize=7)
        a1.set_xlabel("travel time [s]")
        a1.set_ylabel("traction energy [kWh]")
        a2.axis("off")
    elif name == "fig9":
        for al, g in df.groupby("alignment"):
            a1.plot(g.coast2_start_m, g.net_energy_kwh, "o-", label=al)
            a2.plot(g.coast2_start_m, g.running_time_s, "o-", label=al)
        a1.set_xlabel("2nd coasting position [m]")
        a2.set_xlabel("2nd coasting position [m]")
        a1.set_ylabel("energy [kWh]")
        a2.set_ylabel("travel time [s]")
    elif name == "fig10":
        for al, g in df.groupby("alignment"):
            a1.plot(g.allowable_time_s, g.coast2_start_m, "o-", label=al)
            if "tc2_energy_kwh" in g:
                a2.plot(g.allowable_time_s, g.tc2_energy_kwh, "o-", label=f"TC2 {al}")
            a2.plot(g.allowable_time_s, g.golden_energy_kwh, "s--", label=f"golden DP {al}")
        a1.set_xlabel("allowable travel time [s]")
        a2.set_xlabel("allowable travel time [s]")
        a1.set_ylabel("optimal 2nd coasting position [m]")
        a2.set_ylabel("energy [kWh]")
    for a in axes:
        if a.get_legend_handles_labels()[0]:
            a.legend(fontsize=7)
        a.grid(alpha=0.3)
        if a.axison:
            a.ticklabel_format(axis="y", useOffset=False)   # values, not an offset and 1e-11 steps
            lo, hi = a.get_ylim()
            if hi - lo < 1e-6 * max(abs(hi), 1.0):           # a constant: show it with some room
                a.set_ylim(0.0 if lo > 0 else 2 * lo, 2 * hi if hi > 0 else 0.0)
    fig.suptitle(STUDY_TITLES[name], fontsize=10)
    save_figure(fig, out)


__all__ = ["STUDIES", "plot_study", "table5_2", "table5_3", "fig5_6", "fig5_8", "fig5_9", "fig8",
           "fig9", "fig10", "scaled_vehicle", "TABLE_5_2", "TABLE_5_3", "SCHEDULED_S"]
