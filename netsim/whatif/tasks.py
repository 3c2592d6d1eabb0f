"""What one scenario does, in whichever process runs it (a Dask worker or the sweep's own).

Each function takes a :class:`~netsim.whatif.store.Scenario` and its run directory, writes the
run's files there and returns the scenario's row (the swept parameters, then the key figures).
They are plain module-level functions, so Dask can send them to any worker.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

from netsim.whatif.store import Scenario


def _run_config(inputs: dict[str, Any], timetable: str):
    from netsim.runner import RunConfig
    kw = {k: v for k, v in inputs["run"].items()}
    kw["services"] = tuple(kw["services"])
    return RunConfig(timetable=timetable, **kw)


def run_scenario(sc: Scenario, run_dir: str) -> dict[str, Any]:
    """Simulate the scenario's timetable (written to ``run_dir/timetable.csv``) as
    ``netsim run`` does, write the run's outputs, return params + key figures."""
    from netsim.foundation.io import prepare_out_dir
    from netsim.runner import run_timetable, write_run_outputs
    from netsim.whatif.kpis import run_kpis

    out = prepare_out_dir(run_dir)
    tt_path = out / "timetable.csv"
    tmp = out / ".tmp-timetable.csv"
    tmp.write_text(sc.inputs["timetable_csv"], encoding="utf-8")
    tmp.replace(tt_path)
    res = run_timetable(_run_config(sc.inputs, str(tt_path)))
    write_run_outputs(res, out)
    tariff = None
    if sc.inputs.get("kpi_tariff"):
        from optimise.tariffs import load_tariff
        tariff = load_tariff(sc.inputs["kpi_tariff"])
    row = dict(sc.params)
    row.update(sc.inputs.get("derived", {}))
    row.update(run_kpis(res, tariff))
    return row


def paper_scenario(sc: Scenario, run_dir: str) -> dict[str, Any]:
    """Paper mode of ``netsim optimise wess`` with the scenario's scales, rate and budget."""
    from netsim.workflows.wess import PaperConfig, paper_study

    study = paper_study(PaperConfig(**sc.inputs["paper"]), run_dir)
    b = study.best
    row = dict(sc.params)
    row.update({"sites": ";".join(str(s) for s in b.sites), "n_units": b.n_units,
                "net_benefit_usd_per_year": b.net_benefit_usd_per_year,
                "total_benefit_usd_per_year": b.total_benefit_usd_per_year,
                "wess_cost_usd_per_year": b.wess_cost_usd_per_year,
                "energy_without_wess_mwh_per_year": b.energy_without_wess_mwh_per_year,
                "energy_with_wess_mwh_per_year": b.energy_with_wess_mwh_per_year,
                "energy_saved_kwh_per_year": b.energy_saved_kwh_per_year,
                "co2_avoided_kg_per_year": b.co2_avoided_kg_per_year})
    return row


def baseline_run(baseline: dict[str, Any]):
    """The shared simulation without WESS of network-mode economics scenarios (a RunResult)."""
    from netsim.runner import RunConfig, run_timetable
    kw = dict(baseline)
    kw["services"] = tuple(kw["services"])
    return run_timetable(RunConfig(**kw))


def network_scenario(sc: Scenario, run_dir: str, base=None) -> dict[str, Any]:
    """Network mode of ``netsim optimise wess``: MILP on the simulated days (``base`` reused
    when given), design written, re-simulated; params + predicted and simulated benefit."""
    from netsim.workflows.wess import NetworkConfig, network_study

    inputs = dict(sc.inputs["network"])
    out = Path(run_dir)
    # the scenario's derived input files go beside the run folders (DIR/inputs/<scenario>/):
    # the run folder holds only what netsim optimise wess writes (it refuses foreign files)
    in_dir = out.parent.parent / "inputs" / out.name
    if sc.inputs.get("timetable_csv") is not None:       # a derived timetable (frequency)
        in_dir.mkdir(parents=True, exist_ok=True)
        (in_dir / "timetable.csv").write_text(sc.inputs["timetable_csv"], encoding="utf-8")
        inputs["timetable"] = str(in_dir / "timetable.csv")
    if sc.inputs.get("tariff_yaml") is not None:          # a scaled tariff (tariff sweep)
        in_dir.mkdir(parents=True, exist_ok=True)
        (in_dir / "tariff.yaml").write_text(sc.inputs["tariff_yaml"], encoding="utf-8")
        inputs["tariffs"] = [str(in_dir / "tariff.yaml")]
    study = network_study(NetworkConfig(**inputs), out, baseline_run=base)
    s = study.summary
    pred, sim = s["predicted"], s.get("simulated") or {}
    row = dict(sc.params)
    row.update({"sites": ";".join(s["sites"]), "n_units": len(s["sites"]),
                "energy_kwh_per_year_without_wess": s["baseline"].get("energy_kwh_per_year"),
                "energy_cost_usd_per_year_without_wess": s["baseline"].get("total_cost_usd_per_year"),
                "predicted_energy_saved_kwh_per_year": pred.get("energy_saved_kwh_per_year"),
                "predicted_net_benefit_usd_per_year": pred.get("net_benefit_usd_per_year"),
                "wess_cost_usd_per_year": pred.get("wess_cost_usd_per_year"),
                "simulated_energy_saved_kwh_per_year": sim.get("energy_saved_kwh_per_year"),
                "simulated_net_benefit_usd_per_year": sim.get("net_benefit_usd_per_year")})
    return row


TASKS = {"run": run_scenario, "paper": paper_scenario, "network": network_scenario}


def execute(sc: Scenario, run_dir: str, base=None) -> dict[str, Any]:
    """Run one scenario of any task kind."""
    if sc.task == "network":
        return network_scenario(sc, run_dir, base)
    return TASKS[sc.task](sc, run_dir)


def timed_execute(sc: Scenario, run_dir: str, base=None) -> tuple[dict[str, Any], float]:
    """(row, seconds the scenario took where it ran); the time is kept out of the row so that
    the table does not depend on where or how fast it ran.

    A scenario the model cannot run (the simulation or the MILP rejects it: ``InputError``,
    ``ConvergenceError``, ``EnergyBalanceError``) gives a row with ``status = failed`` and the
    reason in ``error``, so that one impossible scenario (say a headway the trains cannot keep)
    does not sink the sweep; its run directory is left as far as it got. Any other exception
    stops the sweep.
    """
    import time

    from netsim.foundation.errors import ConvergenceError, EnergyBalanceError, InputError
    t0 = time.perf_counter()
    try:
        row = {**sc.params, "status": "ok", "error": None, **execute(sc, run_dir, base)}
    except (InputError, ConvergenceError, EnergyBalanceError) as e:
        row = {**sc.params, "status": "failed", "error": str(e)}
    return row, time.perf_counter() - t0
