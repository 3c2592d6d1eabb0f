"""The seed's baseline: a genetic algorithm over two numbers (Allen 2022, ``001_…`` §4.3.1).

Decision variables: the maximum (cruising) speed V and the coasting-termination speed V_c: the
train accelerates to V, cruises, coasts from where the cruise meets the coasting curve that
reaches the braking curve at V_c, and brakes (``DrivingPlan(target_speed_m_per_s=V,
coast_end_speed_m_per_s=V_c)``, the kernel's 001 switching point, Fig. 5.3).

GA as configured in 001 §4.3.1.1-4.3.1.4: population 10, at most 20 generations, stop after 8
generations without improvement ("maximum stall generations"), fitness-proportional (roulette)
selection, single-point crossover with probability 0.8, mutation with probability 0.1 (one
randomly chosen bit inverted, §4.3.1.4) plus a per-bit mutation rate 0.01. Each variable is a
10-bit string over its range (the dissertation shows binary strings). One elite (the best so
far) is kept, as MATLAB's ``ga`` does by default for a population of 10 (EliteCount =
ceil(0.05 x 10)); the dissertation names MATLAB's options, not the elitism, so this is an
ASSUMPTION. Hand-written (small, dependency-free, deterministic with a seeded numpy RNG) so
it can be configured exactly like the seed; no library GA exposes the same operator set
without re-implementing it.

Fitness (minimised): net energy [kWh] (traction minus receptivity x regenerated, from the
kernel) plus a lateness penalty ``late_penalty_kwh_per_s`` per second over T; roulette weights
are 1 / cost (costs are positive: a run between stops always draws net energy).
"""

from __future__ import annotations

import math
import time as _time
from dataclasses import dataclass

import numpy as np

from netsim.driving import DEFAULT_DT_S, run_profile
from netsim.line import Path
from netsim.tps import DrivingPlan, StallError
from netsim.foundation.units import J_PER_KWH
from netsim.vehicle import TrainParams

from optimise.profiles.dp import OptimisedProfile, net_energy_j


@dataclass(frozen=True)
class GAConfig:
    population: int = 10
    generations: int = 20
    stall_generations: int = 8
    crossover_probability: float = 0.8
    mutation_probability: float = 0.1
    mutation_rate: float = 0.01
    bits: int = 10
    elite: int = 1
    late_penalty_kwh_per_s: float = 10.0
    v_min_fraction: float = 0.4          # V searched over [0.4, 1] x top speed
    seed: int = 2022


def _decode(bits: np.ndarray, lo: float, hi: float) -> float:
    n = len(bits)
    k = int("".join("1" if b else "0" for b in bits), 2)
    return lo + (hi - lo) * k / (2 ** n - 1)


def optimise_ga(tp: TrainParams, path: Path, running_time_s: float, receptivity: float = 0.0, *,
                config: GAConfig = GAConfig(), dt_s: float = DEFAULT_DT_S) -> OptimisedProfile:
    """Best (V, V_c) plan found by the seed's GA; energy and time are the kernel's."""
    t_start = _time.perf_counter()
    rng = np.random.default_rng(config.seed)
    regen = receptivity > 0 and tp.regen_max_power_w > 0
    v_top = min(tp.max_speed_m_per_s, max(path.limit_m_per_s))
    v_lo = config.v_min_fraction * v_top
    nb = config.bits
    cache: dict[bytes, tuple[float, float, float, DrivingPlan]] = {}

    def plan_of(ch: np.ndarray) -> DrivingPlan:
        v = _decode(ch[:nb], v_lo, v_top)
        vc = _decode(ch[nb:], 0.5, v_top)
        return DrivingPlan(target_speed_m_per_s=v, coast_end_speed_m_per_s=min(vc, v), regen=regen,
                           label="GA (V, V_c)")

    def evaluate(ch: np.ndarray) -> tuple[float, float, float, DrivingPlan]:
        key = ch.tobytes()
        hit = cache.get(key)
        if hit is None:
            plan = plan_of(ch)
            try:
                r = run_profile(tp, path, plan, dt_s, record=False)
                e = net_energy_j(r, receptivity) / J_PER_KWH
                t = r.running_time_s
                cost = max(e, 1e-3) + config.late_penalty_kwh_per_s * max(0.0, t - running_time_s)
            except StallError:
                e, t, cost = math.inf, math.inf, 1e9
            hit = (cost, e, t, plan)
            cache[key] = hit
        return hit

    pop = rng.integers(0, 2, size=(config.population, 2 * nb)).astype(bool)
    history = []
    best = None
    stall = 0
    for gen in range(config.generations):
        scores = [evaluate(ch) for ch in pop]
        costs = np.array([s[0] for s in scores])
        ib = int(np.argmin(costs))
        if best is None or costs[ib] < best[0] - 1e-9:
            best = (costs[ib], pop[ib].copy(), scores[ib])
            stall = 0
        else:
            stall += 1
        history.append({"generation": gen, "best_cost": float(best[0]), "best_energy_kwh": best[2][1],
                        "best_time_s": best[2][2], "generation_best_cost": float(costs[ib]),
                        "mean_cost": float(np.mean(np.minimum(costs, 1e9)))})
        if stall >= config.stall_generations or gen == config.generations - 1:
            break
        # roulette (fitness-proportional) selection, fitness = 1 / cost
        fit = 1.0 / costs
        prob = fit / fit.sum()
        children = [best[1].copy() for _ in range(config.elite)]
        while len(children) < config.population:
            pa, pb = pop[rng.choice(len(pop), p=prob)].copy(), pop[rng.choice(len(pop), p=prob)].copy()
            if rng.random() < config.crossover_probability:
                cut = int(rng.integers(1, 2 * nb))
                pa[cut:], pb[cut:] = pb[cut:].copy(), pa[cut:].copy()
            for c in (pa, pb):
                if rng.random() < config.mutation_probability:
                    j = int(rng.integers(0, 2 * nb))
                    c[j] = ~c[j]
                flips = rng.random(2 * nb) < config.mutation_rate
                c[flips] = ~c[flips]
                if len(children) < config.population:
                    children.append(c)
        pop = np.array(children)
    # the answer: the best evaluated plan that is on time, else the least penalised one
    on_time = [v for v in cache.values() if v[2] <= running_time_s + 1e-9]
    cost, e, t, plan = min(on_time, key=lambda v: v[1]) if on_time else best[2]
    res = run_profile(tp, path, plan, dt_s, record=True)
    late = res.running_time_s > running_time_s + 1e-9
    res.note = (f"GA best: V {plan.target_speed_m_per_s * 3.6:.1f} km/h, V_c "
                f"{plan.coast_end_speed_m_per_s * 3.6:.1f} km/h" + (" (late)" if late else ""))
    info = {"generations_run": len(history), "evaluations": len(cache), "config": config.__dict__,
            "best_per_generation": history, "V_m_per_s": plan.target_speed_m_per_s,
            "V_c_m_per_s": plan.coast_end_speed_m_per_s, "late": late,
            "solve_time_s": _time.perf_counter() - t_start}
    opt = OptimisedProfile(res, plan, "ga", receptivity, running_time_s, net_energy_j(res, receptivity), info)
    if late:        # (an early GA answer is its best on-time plan: the seed's method, not an error)
        opt.status = "late"
        opt.problem = (f"the GA's best run takes {res.running_time_s:.2f} s, "
                       f"{res.running_time_s - running_time_s:.2f} s more than the {running_time_s:.1f} s allowed")
    return opt
