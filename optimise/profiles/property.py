"""The optimiser's property check on one generated case (issue #14), shared by the test suite
(a few fast cases) and ``bench/bench_profiles_property.py`` (the long sweep).

For a case (:func:`optimise.profiles.cases.random_case`), a running time T = factor x the
flat-out time and a receptivity, the DP at the default resolution must

* meet T: its status is ``ok`` (on time within [T - 0.5 s, T], or early only where more time
  would not lower the energy);
* be no worse than the best coasting-only plan (the kernel's scenario II: the top speed, then
  the latest coasting point that meets T, lowering the speed if even coasting from the top is
  early) and than the seed's GA, its answer held to the DP's time window (:func:`ga_meets_time`;
  an answer too early has its coasting-termination speed lowered until it is in the window,
  :func:`ga_in_window`; not compared if no such speed lands there), both on the same kernel;
* be within 1 % of the same DP on a grid twice as fine: not dearer than that DP's on-time
  plan by more than 1 %. A default-grid plan cheaper than the fine grid's is not a failure
  of the default DP (both are on time and driven by the same kernel: the cheaper one is a
  better plan, and the fine grid's DP is the one that fell short); such cases are reported
  (:attr:`PropertyResult.fine_shortfall`), not failed. Before this rule generated seed 1127
  failed at -8.1 % (default 0.304 kWh, the fine grid's plan 0.432, both on time).

Energies are compared relative to the larger of the two and of a tenth of the flat-out run's
traction energy: with regeneration a net energy can be near 0 (a 0.1 kWh difference on 0.2 kWh
is not a 50 % error of the optimiser).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

from netsim.driving import coast_for_running_time, flat_out_run
from netsim.foundation.units import J_PER_KWH
from optimise.profiles.cases import random_case
from optimise.profiles.dp import MISS_TOL_S, OptimisedProfile, Resolution, net_energy_j, optimise_dp
from optimise.profiles.ga import optimise_ga

NOT_WORSE_TOL = 1e-3        # relative: "no worse" up to the kernel tick's noise (0.1 %)
FINE_GRID_TOL = 0.01        # relative gap to the DP on a grid twice as fine


@dataclass
class PropertyResult:
    seed: int
    describe: str
    factor: float
    receptivity: float
    running_time_s: float
    flat_out_s: float
    dp_kwh: float
    dp_time_s: float
    dp_status: str
    coast_kwh: float
    ga_kwh: float                      # nan: the GA's answer does not meet T (ga_meets_time)
    fine_kwh: float
    solve_s: float
    failures: list[str] = field(default_factory=list)

    scale_kwh: float = 0.0             # a tenth of the flat-out traction energy
    ga_time_s: float = math.nan        # the GA's answer's running time, compared or not
    ga_any_kwh: float = math.nan       # the GA's answer if not late, compared or not (reported)
    fine_status: str = ""              # the fine grid's DP status (compared only if "ok")

    @property
    def fine_shortfall(self) -> bool:    # the fine grid's plan dearer by more than the tolerance
        return self.gap_fine < -FINE_GRID_TOL

    @property
    def gap_coast(self) -> float:        # > 0: the DP is dearer
        return self._rel(self.dp_kwh, self.coast_kwh)

    @property
    def gap_ga(self) -> float:           # nan: the GA's answer does not meet T
        return self._rel(self.dp_kwh, self.ga_kwh)

    @property
    def gap_ga_any(self) -> float:       # against the GA's answer however early (not a check)
        return self._rel(self.dp_kwh, self.ga_any_kwh)

    @property
    def gap_fine(self) -> float:
        return self._rel(self.dp_kwh, self.fine_kwh)

    def _rel(self, a: float, b: float) -> float:
        if math.isnan(b):
            return math.nan
        if not (math.isfinite(a) and math.isfinite(b)):
            return math.inf
        return (a - b) / max(abs(a), abs(b), self.scale_kwh, 1e-9)


def fine_grid_failure(res: PropertyResult) -> str:
    """The grid check's failure message ("" if it holds): the fine grid's DP must be on time to
    be a reference, and the default grid's plan may be dearer than its plan by at most
    :data:`FINE_GRID_TOL` (relative); cheaper is no failure (:attr:`PropertyResult.fine_shortfall`)."""
    if res.fine_status != "ok":
        return f"the grid twice as fine: {res.fine_status or 'not run'} (not compared)"
    if res.gap_fine > FINE_GRID_TOL:
        return f"{res.gap_fine:+.2%} from the grid twice as fine"
    return ""


def ga_meets_time(ga: OptimisedProfile, dp: OptimisedProfile) -> bool:
    """Whether the GA's answer meets T by the rule the DP's is held to
    (:func:`optimise.profiles.dp.check_running_time`): not late, and early by at most
    :data:`MISS_TOL_S` unless the DP's least-energy path takes less than T (more time would
    not lower the energy). The GA's own status only says it is not late: it returns its best
    plan that is not late however early (001's method). Compared with that, the DP is held to
    a narrower window: on generated seed 1092 (rec 0, a start down a steep grade, T 171.70 s)
    the kernel's 0.5 s tick quantises the start, a roll with no power arrives late and one
    tick of power early; the GA's answer (0.045 kWh) arrives 1.56 s early, which would be
    "not converged" for the DP, whose in-window answer costs 0.45 kWh. Comparing the two asks
    the DP to beat a plan it may not return."""
    if not ga.ok:
        return False
    T, t = ga.running_time_target_s, ga.running_time_s
    if t >= T - MISS_TOL_S:
        return True
    floor = dp.info.get("energy_floor_time_s")
    return floor is not None and floor <= T


def ga_in_window(tp, path, ga: OptimisedProfile, receptivity: float, iterations: int = 40) -> float:
    """The GA's answer, too early for the DP's window, held to it: its coasting-termination
    speed V_c lowered (the coast starts earlier, the run is slower) by bisection until the
    kernel's time is within [T - MISS_TOL_S, T], V kept; its net energy [kWh], nan if no V_c
    lands there (the kernel's tick makes the time jump across the window)."""
    from dataclasses import replace
    from netsim.driving import run_profile
    from netsim.tps import StallError
    T = ga.running_time_target_s
    plan = ga.plan
    lo, hi = 0.5, plan.coast_end_speed_m_per_s       # lo: the slow end, hi: the answer (early)
    for _ in range(iterations):
        vc = 0.5 * (lo + hi)
        try:
            r = run_profile(tp, path, replace(plan, coast_end_speed_m_per_s=vc), record=False)
        except StallError:
            lo = vc
            continue
        if T - MISS_TOL_S <= r.running_time_s <= T:
            return net_energy_j(r, receptivity) / J_PER_KWH
        if r.running_time_s > T:
            lo = vc
        else:
            hi = vc
    return math.nan


def check_case(seed: int, factor: float, receptivity: float, *,
               length_m: tuple[float, float] = (800.0, 5000.0), ga: bool = True,
               fine: bool = True) -> PropertyResult:
    c = random_case(seed, length_m)
    tp, path = c.tp, c.path
    regen = receptivity > 0 and tp.regen_max_power_w > 0
    fast = flat_out_run(tp, path, regen=regen)
    T = factor * fast.running_time_s
    dp = optimise_dp(tp, path, T, receptivity)
    co = coast_for_running_time(tp, path, T, regen=regen, lower_speed=True)
    e_co = net_energy_j(co, receptivity) / J_PER_KWH
    e_ga = t_ga = e_ga_any = math.nan
    if ga:
        g = optimise_ga(tp, path, T, receptivity)
        t_ga = g.running_time_s
        e_ga_any = g.net_energy_kwh if g.ok else math.nan
        if ga_meets_time(g, dp):
            e_ga = g.net_energy_kwh
        elif g.ok:
            e_ga = ga_in_window(tp, path, g, receptivity)
    e_fine, fine_status = math.nan, ""
    if fine:
        r = Resolution()
        fo = optimise_dp(tp, path, T, receptivity, resolution=Resolution(r.step_m / 2, r.dv_m_per_s / 2))
        e_fine, fine_status = fo.net_energy_kwh, fo.status
    res = PropertyResult(seed, c.describe(), factor, receptivity, T, fast.running_time_s,
                         dp.net_energy_kwh, dp.running_time_s, dp.status, e_co, e_ga, e_fine,
                         dp.info.get("solve_time_s", math.nan),
                         scale_kwh=0.1 * fast.run.totals.traction_elec_j / J_PER_KWH, ga_time_s=t_ga, ga_any_kwh=e_ga_any,
                         fine_status=fine_status)
    if not dp.ok:
        res.failures.append(f"time: {dp.status} ({dp.problem})")
    if co.running_time_s <= T + 1e-9 and res.gap_coast > NOT_WORSE_TOL:
        res.failures.append(f"coasting plan cheaper by {res.gap_coast:.2%}")
    if ga and res.gap_ga > NOT_WORSE_TOL:           # (False for nan: the GA's answer misses T)
        res.failures.append(f"GA cheaper by {res.gap_ga:.2%}")
    if fine and (msg := fine_grid_failure(res)):
        res.failures.append(msg)
    return res
