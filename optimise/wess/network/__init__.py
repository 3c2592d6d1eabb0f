"""Network mode: WESS siting and sizing from coupled simulations (issue #6 part 4).

Inputs come from coupled simulations *without* WESS, one per represented service day type:
the substations' power per tick and the regeneration burnt on board (sparse events: time,
chainage, power). The MILP chooses, over candidate sites ``i``:

- ``y_i`` binary (a store at site i), energy ``E_i`` [kWh] and power ``P_i`` [kW] capacities,
  ``E_min y_i <= E_i <= E_max y_i``, ``P_min y_i <= P_i <= P_max y_i``;
- per represented day ``d`` and time step ``k`` (the 1 s ticks summed into steps of
  ``step_s``): charge ``c[r] >= 0`` [kWh] drawn from burnt regeneration row ``r`` = (step,
  zone, site) and discharge ``q[r] >= 0`` [kWh] delivered into a substation's demand, row
  ``r`` = (step, substation, site);
- state of charge ``s[d, i, k]`` [kWh] at the start of each step where site ``i`` can act.

Constraints (energies per step [kWh]; ``dt_h = step_s / 3600``):

- no double counting: ``sum_i c[k, z, i] <= B[k, z]``, the regeneration burnt in zone ``z``
  (``zone_m`` bins of chainage) during step ``k``; each site's share is also bounded by what
  the voltage margin lets it pull from that distance, ``c[k, z, i] <= C[k, z, i]``, with
  ``C = sum_events min(p_e, V_max (V_max - V_charge) / (r L)) * tick`` (a train can lift its
  shoe to ``V_max`` at most; the store clamps its busbar at ``V_charge``; ``r`` [Ohm/m] the
  loop resistance of one track, third rail + return; ``L`` the distance, up to ``reach_m``);
- transfer loss: a site receives ``(1 - lambda) c`` with ``lambda = p r L / V_max^2`` (the
  ``I^2 R`` of the current ``p / V_max`` over ``L``), energy-weighted per row; discharge
  ``q`` into a substation at distance ``L`` costs ``q / (1 - mu)`` at the store's terminals,
  ``mu = P_ref r L / V_nom^2`` with ``P_ref = transfer_power_kw``, up to ``discharge_reach_m``;
- demand: ``(1 + alpha) sum_i q[k, s, i] <= D[k, s]`` (the substation's own output in that
  step); ``alpha`` is the loss credit: a kWh supplied next to the trains also spares the
  conductor and source-resistance (I^2 R) losses of bringing it from the substations. To first
  order the marginal I^2 R loss is twice the average, so the default in the CLI is
  ``alpha = 2 (line loss + substation loss) / substation energy`` of the simulated day without
  WESS (0.44-0.46 for Babylon); the API default is 0 (no credit);
- power: ``sum (1 - lambda) c <= P_i * active_s / 3600`` where ``active_s`` counts the ticks
  of the step in which some burnt event lies within reach of site ``i`` (capture happens only
  then, so a store cannot absorb a 20 s burst at its 60 s-average power), and
  ``sum q / (1 - mu) <= P_i * dt_h``;
- SoC dynamics ``s[next] = s + eta_c * charge - discharge / eta_d``, cyclic over each day
  (the last step feeds the first), window ``soc_min E_i <= s <= soc_max E_i``, and
  ``s + eta_c * charge <= soc_max E_i`` (a step's charge fits above its starting level, so a
  store cannot cycle more than its capacity inside one step). Implemented on the usable
  energy ``s - soc_min E`` so that the floor is a bound and the ceiling is needed only at
  steps with charge (see :func:`~optimise.wess.network.model.define_storage_constraints`): a third fewer rows, same optimum;
- demand charges (tariffs that have them): a peak ``D_g`` [kW] per demand group ``g`` =
  (tariff period, set of months with the same day-type/clock structure), ``D_g >=`` the
  average net import of the whole line (all substations, one account: an assumption) over
  every clock demand interval of every represented day that falls in the group;
- budget on the ANNUAL WESS cost (as paper mode): ``sum_i cE E_i + cP P_i + cS y_i <= B``;
- optional: exactly ``n_units`` sites.

Objective (max, [USD/yr]): energy savings ``sum_d sum_k w[d, k] (1 + alpha) sum_r q[r]`` where
``w[d, k]`` is the sum of the energy rate over every 2022 date that day ``d`` represents,
at step ``k`` (a tick after 24:00 is priced on the next date); plus demand savings
``sum_g rate_g n_months_g (D0_g - D_g)`` (the net import falls by ``(1 + alpha) q``); minus the annualised capital + maintenance
(:class:`optimise.costs.SizingCostModel`); minus a tiny 1e-6 USD/kWh on charge so that no
unused regeneration is booked.

Representative days: a simulated day type stands for others with the same timetable (for
Babylon, Saturday stands for Sunday too: the timetables are identical); its weight is the
number of 2022 dates of the types it represents. Monthly demand charges use, for each month
and day type, the first date of that month with that day type (which is enough: the tariff
structure depends only on month, day type and clock time).

Parts (PyPSA style): :mod:`.inputs` (candidates and their schema, device and transfer
parameters, the simulated days passed in by the orchestration layer, validation),
:mod:`.aggregation` (ticks and burnt events -> steps and MILP rows, tariff weights and demand
groups), :mod:`.model` (the ``define_*_variables`` / ``define_*_constraints`` steps),
:mod:`.readback` (sizes, dispatch, SoC), :mod:`.solve` (the fixed pipeline of
:mod:`optimise.wess.pipeline`) and :mod:`.evaluation` (pricing re-simulated demand, the design
file). This package imports no simulation module: the simulated series come in as arrays.
"""

from optimise.wess.network.aggregation import (DayData, DemandGroup, NetworkInputs, aggregate_day,
                                               demand_groups, energy_weights, network_inputs)
from optimise.wess.network.evaluation import (annual_cost_of_demand, design_wess_yaml,
                                              loss_credit_from_ledger, step_demand)
from optimise.wess.network.inputs import (J_PER_KWH, Candidate, CandidatesFile, DaySeries, StoreSpec,
                                          TransferModel, days_represented, load_candidates,
                                          station_candidates, validate)
from optimise.wess.network.model import STEPS
from optimise.wess.network.readback import NetworkResult, SiteResult, read_back
from optimise.wess.network.solve import NetworkRun, infeasibility_hint, solve_network

__all__ = [
    "J_PER_KWH", "STEPS", "Candidate", "CandidatesFile", "DayData", "DaySeries", "DemandGroup",
    "NetworkInputs", "NetworkResult", "NetworkRun", "SiteResult", "StoreSpec", "TransferModel",
    "aggregate_day", "annual_cost_of_demand", "days_represented", "demand_groups",
    "design_wess_yaml", "energy_weights", "infeasibility_hint", "load_candidates",
    "loss_credit_from_ledger", "network_inputs", "read_back", "solve_network", "station_candidates",
    "step_demand", "validate",
]
