"""Energy-optimal speed profiles (issue #3).

* :func:`optimise_profile` -- minimum net-energy profile for a running time and a
  regeneration receptivity, by dynamic programming (:mod:`.dp`) or the seed's two-parameter
  genetic algorithm (:mod:`.ga`, the baseline);
* :mod:`.plans` -- optimised profiles as JSON-serialisable driving plans, cached by
  (segment, vehicle, load, running time, receptivity) for the multi-train simulation;
* :mod:`.studies` -- the seeds' analyses (001 Tables 5.2-5.3, Figs. 5.6-5.9; 000 Figs. 8-10).
"""

from __future__ import annotations

from netsim.line import Path
from netsim.vehicle import TrainParams

from optimise.profiles.dp import (DEFAULT_DV_M_PER_S, DEFAULT_STEP_M, OptimisedProfile, Resolution,
                                  optimise_dp)
from optimise.profiles.ga import GAConfig, optimise_ga

METHODS = ("dp", "ga")


def optimise_profile(tp: TrainParams, path: Path, running_time_s: float, receptivity: float = 0.0,
                     *, method: str = "dp", resolution: Resolution = Resolution(),
                     ga_config: GAConfig = GAConfig(), dt_s: float = 0.5) -> OptimisedProfile:
    """Minimum net-energy run of ``tp`` over ``path`` within ``running_time_s`` [s];
    net energy = traction at the shoe - ``receptivity`` x regenerated (no auxiliaries)."""
    if method == "dp":
        return optimise_dp(tp, path, running_time_s, receptivity, resolution=resolution, dt_s=dt_s)
    if method == "ga":
        return optimise_ga(tp, path, running_time_s, receptivity, config=ga_config, dt_s=dt_s)
    raise ValueError(f"unknown method {method!r} (expected one of {METHODS})")


__all__ = ["optimise_profile", "optimise_dp", "optimise_ga", "OptimisedProfile", "Resolution",
           "GAConfig", "METHODS", "DEFAULT_STEP_M", "DEFAULT_DV_M_PER_S"]
