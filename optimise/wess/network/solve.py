"""The fixed pipeline of network mode: validate -> build -> solve -> check -> read back."""

from __future__ import annotations

from dataclasses import dataclass

from optimise.wess.network.aggregation import NetworkInputs
from optimise.wess.network.inputs import validate
from optimise.wess.network.model import STEPS
from optimise.wess.network.readback import NetworkResult, read_back
from optimise.wess.pipeline import PipelineRun, SolveOutcome, run_pipeline


@dataclass(frozen=True)
class NetworkRun:
    outcome: SolveOutcome
    result: NetworkResult | None
    build_s: float

    @property
    def status(self) -> str:
        return self.outcome.status


def solve_network(inp: NetworkInputs, *, solver: str | None = None,
                  time_limit_s: float | None = None) -> NetworkRun:
    """validate -> build -> solve -> check termination -> read back (None without a solution)."""
    run: PipelineRun[NetworkResult] = run_pipeline(
        inp, validate=validate, steps=STEPS, read_back=read_back,
        solver=solver, time_limit_s=time_limit_s, name="wess_network")
    return NetworkRun(run.outcome, run.result, run.build_s)


def infeasibility_hint(inp: NetworkInputs) -> str:
    if inp.n_units is not None and inp.budget_usd_per_year is not None:
        cE, cP, cS = inp.costs.annual_coefficients()
        mins = sorted(cE * c.min_energy_kwh + cP * c.min_power_kw + cS for c in inp.candidates)
        need = sum(mins[:inp.n_units])
        if need > inp.budget_usd_per_year:
            return (f"the {inp.n_units} cheapest forced unit(s) cost at least {need:,.0f} USD/yr, more "
                    f"than the budget of {inp.budget_usd_per_year:,.0f} USD/yr")
    return "check --units, --budget-usd and the candidates' minimum sizes"
