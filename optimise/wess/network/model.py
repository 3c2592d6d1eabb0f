"""The MILP, built by ``define_*`` steps (PyPSA style): for each family its variables, then its
constraints; :data:`STEPS` is the order :func:`optimise.wess.pipeline.build` applies them in
(the equations are in the docstring of :mod:`optimise.wess.network`)."""

from __future__ import annotations

import numpy as np
import pyomo.environ as pyo

from optimise.wess.network.aggregation import DayData, NetworkInputs

# ----------------------------------------------------------------------------- sizing


def define_sizing_variables(m: pyo.ConcreteModel, inp: NetworkInputs) -> None:
    """y_i binary (a store at site i), E_i [kWh] and P_i [kW] within the site's maxima."""
    n = len(inp.candidates)
    m.SITES = pyo.RangeSet(0, n - 1)
    m.y = pyo.Var(m.SITES, domain=pyo.Binary)
    m.E = pyo.Var(m.SITES, bounds=lambda m, i: (0, inp.candidates[i].max_energy_kwh))
    m.P = pyo.Var(m.SITES, bounds=lambda m, i: (0, inp.candidates[i].max_power_kw))


def define_sizing_constraints(m: pyo.ConcreteModel, inp: NetworkInputs) -> None:
    """E_min y <= E <= E_max y, and the same for P."""
    c = inp.candidates
    m.e_hi = pyo.Constraint(m.SITES, rule=lambda m, i: m.E[i] <= c[i].max_energy_kwh * m.y[i])
    m.p_hi = pyo.Constraint(m.SITES, rule=lambda m, i: m.P[i] <= c[i].max_power_kw * m.y[i])
    m.e_lo = pyo.Constraint(m.SITES, rule=lambda m, i: m.E[i] >= c[i].min_energy_kwh * m.y[i])
    m.p_lo = pyo.Constraint(m.SITES, rule=lambda m, i: m.P[i] >= c[i].min_power_kw * m.y[i])


# ----------------------------------------------------------------------------- dispatch

def define_dispatch_variables(m: pyo.ConcreteModel, inp: NetworkInputs) -> None:
    """Charge rows c [kWh] (bounded by their cap C) and discharge rows q [kWh] of every day."""
    ch_idx = [(j, r) for j, d in enumerate(inp.days) for r in range(d.ch_step.size)]
    dis_idx = [(j, r) for j, d in enumerate(inp.days) for r in range(d.dis_step.size)]
    m.CH = pyo.Set(initialize=ch_idx, dimen=2)
    m.DIS = pyo.Set(initialize=dis_idx, dimen=2)
    m.c = pyo.Var(m.CH, bounds=lambda m, j, r: (0, float(inp.days[j].ch_cap_kwh[r])))
    m.q = pyo.Var(m.DIS, domain=pyo.NonNegativeReals)


def define_dispatch_constraints(m: pyo.ConcreteModel, inp: NetworkInputs) -> None:
    """No double counting: the sites share each (step, zone) group of burnt regeneration,
    ``sum_i c <= B``; demand: ``(1 + alpha) sum_i q <= D`` per (step, substation)."""
    m.burnt_share = pyo.ConstraintList()
    m.demand_share = pyo.ConstraintList()
    for j, d in enumerate(inp.days):
        by_group: dict[int, list[int]] = {}
        for r, g in enumerate(d.ch_group.tolist()):
            by_group.setdefault(g, []).append(r)
        for g, rs in by_group.items():
            if len(rs) > 1 or d.ch_cap_kwh[rs[0]] > d.grp_burnt_kwh[g]:
                m.burnt_share.add(sum(m.c[j, r] for r in rs) <= float(d.grp_burnt_kwh[g]))
        by_ks: dict[tuple[int, int], list[int]] = {}
        for r, (k, s) in enumerate(zip(d.dis_step.tolist(), d.dis_sub.tolist())):
            by_ks.setdefault((k, s), []).append(r)
        f = 1.0 + d.avoided_loss
        for (k, s), rs in by_ks.items():
            m.demand_share.add(f * sum(m.q[j, r] for r in rs) <= float(d.demand_kwh[k, s]))


# ----------------------------------------------------------------------------- storage

def _site_steps(d: DayData, i: int) -> tuple[list[int], dict[int, list[int]], dict[int, list[int]]]:
    """Steps where site i can act, and its charge / discharge rows per step."""
    ch: dict[int, list[int]] = {}
    for r in np.flatnonzero(d.ch_site == i).tolist():
        ch.setdefault(int(d.ch_step[r]), []).append(r)
    dis: dict[int, list[int]] = {}
    for r in np.flatnonzero(d.dis_site == i).tolist():
        dis.setdefault(int(d.dis_step[r]), []).append(r)
    return sorted(set(ch) | set(dis)), ch, dis


def define_storage_variables(m: pyo.ConcreteModel, inp: NetworkInputs) -> None:
    """``s[d, i, n]`` [kWh]: usable energy ``SoC - soc_min E`` at the start of the n-th step
    where site i can act on day d (``s >= 0`` is the window's floor). ``m._plan[d, i]`` keeps
    those steps and the site's charge / discharge rows per step for the constraints and the
    read-back."""
    soc_idx, plan = [], {}
    for j, d in enumerate(inp.days):
        for i in range(len(inp.candidates)):
            steps, ch, dis = _site_steps(d, i)
            plan[j, i] = (steps, ch, dis)
            soc_idx += [(j, i, n) for n in range(len(steps))]
    m.SOC = pyo.Set(initialize=soc_idx, dimen=3)
    m.s = pyo.Var(m.SOC, domain=pyo.NonNegativeReals)
    m._plan = plan


def _site_storage_constraints(m: pyo.ConcreteModel, inp: NetworkInputs, j: int, i: int) -> None:
    """Cyclic SoC dynamics, ceiling and power limits of site i on day j."""
    st, d = inp.store, inp.days[j]
    steps, ch, dis = m._plan[j, i]
    width = st.soc_max - st.soc_min
    dt_h = d.step_s / 3600.0
    if steps and not ch:
        m.soc_hi.add(m.s[j, i, 0] <= width * m.E[i])
    for n, k in enumerate(steps):
        nxt = (n + 1) % len(steps)      # cyclic over the day
        charge = sum((1.0 - float(d.ch_loss[r])) * m.c[j, r] for r in ch.get(k, []))
        out = sum(m.q[j, r] / (1.0 - float(d.dis_loss[r])) for r in dis.get(k, []))
        m.balance.add(m.s[j, i, nxt] == m.s[j, i, n] + st.charge_efficiency * charge
                      - out / st.discharge_efficiency)
        if k in ch:
            m.charge_power.add(charge <= m.P[i] * float(d.active_s[i, k]) / 3600.0)
            # a step's charge must fit above its starting level: no cycling of more than
            # the store's capacity inside one step (charge and discharge in the same step)
            m.charge_room.add(m.s[j, i, n] + st.charge_efficiency * charge <= width * m.E[i])
        if k in dis:
            m.discharge_power.add(out <= m.P[i] * dt_h)


def define_storage_constraints(m: pyo.ConcreteModel, inp: NetworkInputs) -> None:
    """Cyclic dynamics ``s[next] = s + eta_c charge - discharge / eta_d``; window; power.

    The ceiling ``s <= (soc_max - soc_min) E`` is needed only where energy enters:
    ``s + eta_c charge <= (soc_max - soc_min) E`` at every step with a charge row bounds every
    later point too (without charge, s only falls), and one ceiling per (day, site) covers a
    store that never charges.
    """
    m.soc_hi = pyo.ConstraintList()
    m.balance = pyo.ConstraintList()
    m.charge_power = pyo.ConstraintList()
    m.discharge_power = pyo.ConstraintList()
    m.charge_room = pyo.ConstraintList()
    for j, i in m._plan:
        _site_storage_constraints(m, inp, j, i)


# ----------------------------------------------------------------------------- budget, demand

def define_budget_constraints(m: pyo.ConcreteModel, inp: NetworkInputs) -> None:
    """The annual WESS cost [USD/yr] (an expression) within the budget; optional n_units."""
    cE, cP, cS = inp.costs.annual_coefficients()
    m.annual_cost = pyo.Expression(expr=sum(cE * m.E[i] + cP * m.P[i] + cS * m.y[i] for i in m.SITES))
    if inp.budget_usd_per_year is not None:
        m.budget = pyo.Constraint(expr=m.annual_cost <= inp.budget_usd_per_year)
    if inp.n_units is not None:
        m.units = pyo.Constraint(expr=sum(m.y[i] for i in m.SITES) == inp.n_units)


def _delivered(m, inp, j: int, steps: np.ndarray):
    d = inp.days[j]
    rows = np.flatnonzero(np.isin(d.dis_step, steps))
    return sum(m.q[j, int(r)] for r in rows)


def define_demand_charge_variables(m: pyo.ConcreteModel, inp: NetworkInputs) -> None:
    """A peak ``D_g`` [kW] per demand group."""
    m.DG = pyo.Set(initialize=list(range(len(inp.demand))))
    m.peak = pyo.Var(m.DG, domain=pyo.NonNegativeReals)


def define_demand_charge_constraints(m: pyo.ConcreteModel, inp: NetworkInputs) -> None:
    """Each peak >= the line's net import averaged over each clock interval of its group."""
    m.peak_def = pyo.ConstraintList()
    for g, grp in enumerate(inp.demand):
        for j, steps in grp.intervals:
            base = float(inp.days[j].demand_kwh[steps].sum())
            f = 1.0 + inp.days[j].avoided_loss
            m.peak_def.add(m.peak[g] * grp.interval_h >= base - f * _delivered(m, inp, j, steps))


# ----------------------------------------------------------------------------- objective

def define_objective(m: pyo.ConcreteModel, inp: NetworkInputs) -> None:
    """Max annual energy + demand savings - annualised WESS cost [USD/yr]."""
    energy = sum(float(inp.days[j].energy_weight[inp.days[j].dis_step[r]] * (1.0 + inp.days[j].avoided_loss))
                 * m.q[j, r] for j, r in m.DIS)
    demand = sum(g.rate_usd_per_kw * len(g.months) * (inp.baseline_peak_kw(g) - m.peak[k])
                 for k, g in enumerate(inp.demand))
    pen = inp.charge_penalty_usd_per_kwh * sum(inp.days[j].n_days * m.c[j, r] for j, r in m.CH)
    m.energy_savings = pyo.Expression(expr=energy)   # energy_weight already sums the dates
    m.demand_savings = pyo.Expression(expr=demand if inp.demand else 0.0)
    # 1e-3 USD/yr per site: an empty site (y = 1, E = P = 0) is never reported as chosen
    idle = 1e-3 * sum(m.y[i] for i in m.SITES)
    m.net_benefit = pyo.Objective(expr=m.energy_savings + m.demand_savings - m.annual_cost - pen - idle,
                                  sense=pyo.maximize)


#: the build order; each family's components are declared in the same order as before the split
STEPS = (define_sizing_variables, define_sizing_constraints,
         define_dispatch_variables, define_dispatch_constraints,
         define_storage_variables, define_storage_constraints,
         define_budget_constraints,
         define_demand_charge_variables, define_demand_charge_constraints,
         define_objective)
