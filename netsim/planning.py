"""Driving plans for the simulation: the :class:`Planner` protocol through which the simulation
asks for a leg's plan, and the kernel's own coasting planner.

Energy-optimal planners (:class:`optimise.profiles.plans.OptimalPlanner`) implement the same
protocol; the orchestrator (:mod:`netsim.runner`) chooses one and hands it to the simulation,
which never imports :mod:`optimise`.
"""

from __future__ import annotations

from typing import Protocol

from netsim.driving import coast_for_running_time, first_reach_position, run_profile
from netsim.line import Path
from netsim.physics import SERVICE, check_braking_law
from netsim.tps import DrivingPlan, PathCurves
from netsim.vehicle import TrainParams


class Planner(Protocol):
    def plan(self, tp: TrainParams, path: Path, available_s: float) -> tuple[DrivingPlan, str]: ...


class CoastingPlanner:
    """Plans by the kernel itself: the most coasting (with regeneration) that meets the
    running time available, flat-out when that is not more than the flat-out time.

    Cached by (train, path, available time rounded to ``resolution_s``): by the path itself, not
    its two stations (on a railway two routes may join the same stations by different tracks)."""

    def __init__(self, dt_s: float, resolution_s: float = 1.0) -> None:
        self.dt_s = dt_s
        self.resolution_s = resolution_s
        self._flat: dict[tuple, tuple[float, float]] = {}
        self._cache: dict[tuple, tuple[DrivingPlan, str]] = {}
        self.curves: dict[tuple, PathCurves] = {}

    def curves_for(self, tp: TrainParams, path: Path, v_cap: float,
                   plan: DrivingPlan | None = None) -> PathCurves:
        """The braking curves of ``path`` for ``tp`` at the speed cap ``v_cap`` [m/s], for the
        braking law and regeneration of ``plan`` (None: the service law, regenerating), built
        once: a run given curves of another law would build its own each time (and runs of
        the same leg would not share the simulation's recorded ticks)."""
        law, regen = (SERVICE, True) if plan is None else (check_braking_law(plan.braking), plan.regen)
        key = (id(tp), path, v_cap, law, regen)
        c = self.curves.get(key)
        if c is None:
            c = PathCurves(tp, path, v_cap=v_cap, braking=law, regen=regen)
            self.curves[key] = c
        return c

    def flat_out(self, tp: TrainParams, path: Path) -> tuple[float, float]:
        key = (id(tp), path)
        if key not in self._flat:
            r = run_profile(tp, path, DrivingPlan(regen=True), self.dt_s,
                            curves=self.curves_for(tp, path, tp.max_speed_m_per_s))
            v_top = r.summary()["max_speed_m_per_s"]
            self._flat[key] = (r.running_time_s, first_reach_position(r, v_top - 1e-3) or 0.0)
        return self._flat[key]

    def plan(self, tp: TrainParams, path: Path, available_s: float) -> tuple[DrivingPlan, str]:
        t_flat, _ = self.flat_out(tp, path)
        if available_s <= t_flat + 0.5:
            return DrivingPlan(regen=True, label="flat-out"), "flat-out"
        t_key = round(available_s / self.resolution_s) * self.resolution_s
        key = (id(tp), path, t_key)
        hit = self._cache.get(key)
        if hit is None:
            res = coast_for_running_time(tp, path, t_key - 0.5 * self.resolution_s, regen=True,
                                         dt_s=self.dt_s, tolerance_m=1.0, lower_speed=True,
                                         curves=self.curves_for(tp, path, tp.max_speed_m_per_s))
            hit = (res.plan, "coasting")
            self._cache[key] = hit
        return hit
