"""The layers every WESS MILP goes through: validate -> build -> solve -> check -> read back.

A model is built by a list of ``define_*`` functions (PyPSA style), each taking the Pyomo
model and the validated inputs and adding one family of variables, constraints or the
objective. :func:`solve` runs HiGHS through Pyomo, never loads a solution that is not
optimal/feasible, and returns a :class:`SolveOutcome` whose ``status`` is one of
``optimal``, ``feasible`` (stopped at a limit with an incumbent), ``infeasible``,
``unbounded``, ``infeasible_or_unbounded``, ``no_solution`` (limit reached without one),
``error``. :func:`require_solution` turns a non-solution into :class:`ModelStatusError`
(an :class:`~netsim.foundation.errors.InputError`: the CLI prints one line and exits 2, since a model
without a solution is a consequence of its inputs, e.g. a budget below any forced design).
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from typing import Any, Callable, Generic, Iterable, TypeVar

import pyomo.environ as pyo
from pyomo.opt import TerminationCondition as TC

from netsim.foundation.errors import InputError

I = TypeVar("I")  # validated inputs
R = TypeVar("R")  # read-back result

#: Pyomo solver names tried in order (Pyomo 6.10: "highs" is the contrib.solver interface,
#: "appsi_highs" the older APPSI one; both drive highspy).
SOLVERS = ("highs", "appsi_highs")

_STATUS = {
    TC.optimal: "optimal", TC.globallyOptimal: "optimal", TC.locallyOptimal: "optimal",
    TC.feasible: "feasible",
    TC.infeasible: "infeasible", TC.invalidProblem: "infeasible",
    TC.unbounded: "unbounded",
    TC.infeasibleOrUnbounded: "infeasible_or_unbounded",
    TC.maxTimeLimit: "limit", TC.maxIterations: "limit", TC.maxEvaluations: "limit",
    TC.minStepLength: "limit", TC.userInterrupt: "limit",
}


class ModelStatusError(InputError):
    """The model has no solution to report (infeasible, unbounded, limit without incumbent)."""

    def __init__(self, message: str, outcome: "SolveOutcome", *, file: str | None = None,
                 where: str | None = None) -> None:
        self.outcome = outcome
        super().__init__(message, file=file, where=where)


@dataclass(frozen=True)
class ModelSize:
    variables: int
    binary_variables: int
    integer_variables: int
    continuous_variables: int
    constraints: int
    nonzeros: int

    def as_dict(self) -> dict[str, int]:
        return dict(self.__dict__)


@dataclass(frozen=True)
class SolveOutcome:
    status: str                 # see module docstring
    termination: str            # the solver's own termination condition
    solver: str
    solve_time_s: float
    objective: float | None
    size: ModelSize

    @property
    def has_solution(self) -> bool:
        return self.status in ("optimal", "feasible")

    def as_dict(self) -> dict[str, Any]:
        return {"status": self.status, "termination": self.termination, "solver": self.solver,
                "solve_time_s": self.solve_time_s, "objective": self.objective,
                "model_size": self.size.as_dict()}


def model_size(m: pyo.ConcreteModel) -> ModelSize:
    """Count the active variables, constraints and coefficient nonzeros of a model."""
    from pyomo.core.expr.visitor import identify_variables
    n = b = i = 0
    for v in m.component_data_objects(pyo.Var, active=True, descend_into=True):
        n += 1
        if v.is_binary():
            b += 1
        elif v.is_integer():
            i += 1
    cons = nnz = 0
    for c in m.component_data_objects(pyo.Constraint, active=True, descend_into=True):
        cons += 1
        nnz += sum(1 for _ in identify_variables(c.body, include_fixed=False))
    return ModelSize(n, b, i, n - b - i, cons, nnz)


def build(inputs: I, steps: Iterable[Callable[[pyo.ConcreteModel, I], None]],
          name: str = "wess") -> pyo.ConcreteModel:
    """A new model with each ``define_*`` step applied in order."""
    m = pyo.ConcreteModel(name=name)
    for step in steps:
        step(m, inputs)
    return m


def _solver(preferred: str | None):
    for name in ((preferred,) if preferred else SOLVERS):
        opt = pyo.SolverFactory(name)
        try:
            if opt.available(exception_flag=False):
                return name, opt
        except Exception:  # a plugin that cannot even report availability
            continue
    raise RuntimeError(f"no HiGHS solver available through Pyomo (tried {preferred or SOLVERS});"
                       " install highspy")


def solve(m: pyo.ConcreteModel, *, solver: str | None = None,
          time_limit_s: float | None = None, mip_rel_gap: float | None = None) -> SolveOutcome:
    """Solve with HiGHS; load the solution only if there is one; classify the termination."""
    size = model_size(m)
    name, opt = _solver(solver)
    options: dict[str, Any] = {}
    if time_limit_s is not None:
        options["time_limit"] = float(time_limit_s)
    if mip_rel_gap is not None:
        options["mip_rel_gap"] = float(mip_rel_gap)
    if options:
        if name == "highs":
            opt.config.solver_options.update(options)
        else:
            opt.highs_options.update(options)
    t0 = time.perf_counter()
    res = opt.solve(m, load_solutions=False)
    elapsed = time.perf_counter() - t0
    tc = res.solver.termination_condition
    status = _STATUS.get(tc, "error")
    n_solutions = len(getattr(res, "solution", []) or [])
    if status == "limit":
        status = "feasible" if n_solutions else "no_solution"
    objective = None
    if status in ("optimal", "feasible"):
        m.solutions.load_from(res)
        obj = next(m.component_data_objects(pyo.Objective, active=True), None)
        objective = None if obj is None else float(pyo.value(obj))
    return SolveOutcome(status, str(tc), name, elapsed, objective, size)


def require_solution(outcome: SolveOutcome, what: str, hint: str = "",
                     file: str | None = None) -> None:
    """Raise :class:`ModelStatusError` unless the outcome carries a solution."""
    if outcome.has_solution:
        return
    words = {"infeasible": "is infeasible", "unbounded": "is unbounded",
             "infeasible_or_unbounded": "is infeasible or unbounded",
             "no_solution": "hit a solver limit without a solution",
             "error": f"failed in the solver (termination: {outcome.termination})"}
    msg = f"the {what} model {words.get(outcome.status, outcome.status)}"
    raise ModelStatusError(msg + (f": {hint}" if hint else ""), outcome, file=file)


@dataclass(frozen=True)
class PipelineRun(Generic[R]):
    outcome: SolveOutcome
    result: R | None       # None when the outcome has no solution
    build_s: float = 0.0   # time to build the model (the define_* steps) [s]


def run_pipeline(inputs: I, *, validate: Callable[[I], None],
                 steps: Iterable[Callable[[pyo.ConcreteModel, I], None]],
                 read_back: Callable[[pyo.ConcreteModel, I, SolveOutcome], R],
                 solver: str | None = None, time_limit_s: float | None = None,
                 name: str = "wess") -> PipelineRun[R]:
    """validate -> build -> solve -> check termination -> read back (only with a solution)."""
    validate(inputs)
    t0 = time.perf_counter()
    m = build(inputs, steps, name=name)
    build_s = time.perf_counter() - t0
    outcome = solve(m, solver=solver, time_limit_s=time_limit_s)
    result = read_back(m, inputs, outcome) if outcome.has_solution else None
    return PipelineRun(outcome, result, build_s)
