"""Benchmark: WESS network mode on the Babylon timetable (issue #6 part 4).

Run: python bench/bench_wess_network.py [OUT_DIR]
Target: 11 candidate sites (at the default 30 s step) (the stations) over a weekday and a weekend day in at most 60 s of
solver time. Reports the simulation times separately, the model size, the effect of the time
step, and the re-simulated savings of the chosen design beside the MILP's prediction.
"""

from __future__ import annotations

import json
import sys
import time
from dataclasses import replace
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from netsim.commands.optimise__wess import print_network  # noqa: E402
from netsim.foundation.paths import bundled_file  # noqa: E402
from netsim.runner import RunConfig, run_timetable  # noqa: E402
from netsim.workflows.wess import NetworkConfig, network_study  # noqa: E402
from optimise.costs import load_wess_costs  # noqa: E402
from optimise.tariffs import load_tariff  # noqa: E402
from optimise.wess import network as nw  # noqa: E402

TIMETABLE = "timetables/babylon_2022.csv"


def milp(base, step_s, tariffs, cost_scale=1.0, credit=True):
    days = [nw.DaySeries.from_supply_series("weekday", base.days["weekday"].supply_series),
            nw.DaySeries.from_supply_series("saturday", base.days["saturday"].supply_series,
                                            represents=("saturday", "sunday"))]
    s = load_wess_costs().sizing()
    s = replace(s, capital_usd_per_kwh=s.capital_usd_per_kwh * cost_scale,
                capital_usd_per_kw=s.capital_usd_per_kw * cost_scale)
    tr = nw.TransferModel(loop_ohm_per_m=(0.014 + 0.0075) / 1e3)
    t0 = time.perf_counter()
    alpha = {d: nw.loss_credit_from_ledger(base.days[d].summary) for d in ("weekday", "saturday")} \
        if credit else 0.0
    inp = nw.network_inputs(days, nw.station_candidates(base.line.stations),
                            [load_tariff(t) for t in tariffs], s, tr, step_s=step_s, avoided_loss=alpha)
    prep = time.perf_counter() - t0
    run = nw.solve_network(inp)
    return inp, run, prep


def main() -> None:
    out = Path(sys.argv[1] if len(sys.argv) > 1 else "out/bench_wess_network")
    out.mkdir(parents=True, exist_ok=True)
    t0 = time.perf_counter()
    base = run_timetable(RunConfig(timetable=TIMETABLE, services=("weekday", "saturday"),
                                   supply="network", network=str(bundled_file("networks", "babylon.yaml"))))
    t_sim = time.perf_counter() - t0
    print(f"coupled simulation without WESS, weekday + Saturday: {t_sim:6.1f} s")
    for d, day in base.days.items():
        s = day.summary
        print(f"  {d:<9} substation {s['substation_energy_kwh']:9,.0f} kWh, burnt {s['regen_burnt_kwh']:8,.0f} kWh"
              f" of {s['regen_offered_kwh']:8,.0f} kWh regenerated")

    print("\nMILP, 11 stations, weekday + weekend day (Saturday stands for Sunday):")
    print(f"{'case':<34} {'vars':>7} {'cons':>7} {'bin':>4} {'inputs s':>8} {'build s':>8} {'solve s':>8} "
          f"{'status':>8} {'sites':>5} {'saved MWh/yr':>12} {'net USD/yr':>12}")
    rows = []
    coned, both = ["coned_tou_allen2022"], ["coned_tou_allen2022", "lipa_285_2022"]
    cases = [("Con Ed, default costs, 30 s", 30.0, coned, 1.0, True),
             ("Con Ed, costs x0.1, 30 s", 30.0, coned, 0.1, True),
             ("Con Ed, costs x0.1, 30 s, no credit", 30.0, coned, 0.1, False),
             ("Con Ed, costs x0.1, 15 s", 15.0, coned, 0.1, True),
             ("Con Ed, costs x0.1, 60 s", 60.0, coned, 0.1, True),
             ("Con Ed, costs x0.1, 120 s", 120.0, coned, 0.1, True),
             ("Con Ed, costs x0.1, 300 s", 300.0, coned, 0.1, True),
             ("Con Ed + LIPA demand, x0.1, 60 s", 60.0, both, 0.1, True)]
    for name, step, tars, cs, credit in cases:
        inp, run, prep = milp(base, step, tars, cs, credit)
        o, r = run.outcome, run.result
        ms = o.size
        print(f"{name:<34} {ms.variables:>7,} {ms.constraints:>7,} {ms.binary_variables:>4} {prep:>8.2f} "
              f"{run.build_s:>8.2f} {o.solve_time_s:>8.2f} {o.status:>8} {len(r.sites):>5} "
              f"{r.energy_saved_kwh_per_year / 1e3:>12,.0f} {r.net_benefit_usd_per_year:>12,.0f}")
        rows.append({"case": name, "step_s": step, "tariffs": tars, "cost_scale": cs, **o.as_dict(),
                     "build_s": run.build_s, "inputs_s": prep, "sites": r.site_names,
                     "sizes": [(s.name, s.energy_kwh, s.power_kw) for s in r.sites],
                     "energy_saved_kwh_per_year": r.energy_saved_kwh_per_year,
                     "net_benefit_usd_per_year": r.net_benefit_usd_per_year,
                     "total_savings_usd_per_year": r.energy_savings_usd_per_year + r.demand_savings_usd_per_year})

    e2e = {}
    for tag, tars, step in (("coned_30s", coned, 30.0), ("coned_60s", coned, 60.0),
                            ("coned_lipa_60s", both, 60.0)):
        print(f"\nEnd to end (CLI path), {' + '.join(tars)}, costs x0.1, {step:g} s steps: "
              "MILP -> design_wess.yaml -> re-simulation")
        cfg = NetworkConfig(TIMETABLE, tariffs=tars, cost_scale=0.1, step_s=step)
        s = network_study(cfg, out / tag, baseline_run=base).summary
        print_network(s)
        print(f"times: {json.dumps({k: (round(v, 2) if v else v) for k, v in s['times_s'].items()})}"
              f" (simulation without WESS: {t_sim:.1f} s, above)")
        if s["simulated"] and "gap_analysis" in s["simulated"]:
            print("gap analysis [kWh/day]:")
            for d, g in s["simulated"]["gap_analysis"].items():
                print(f"  {d}: " + ", ".join(f"{k} {v:,.0f}" for k, v in g.items()))
        e2e[tag] = {k: s[k] for k in ("sites", "design", "predicted", "simulated", "times_s", "solver")}
    (out / "bench.json").write_text(json.dumps({"simulation_without_wess_s": t_sim, "milp_cases": rows,
                                                "end_to_end": e2e}, indent=2, default=str))


if __name__ == "__main__":
    main()
