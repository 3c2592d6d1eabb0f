"""DC traction power network: build -> solve -> results (knows nothing of SimPy).

Public API::

    cfg = load_network(path)                    # NetworkConfig (validated YAML)
    cfg = with_wess(cfg, load_wess(wess_path))  # optional: add/replace WESS
    net = build_network(cfg)                    # arrays, once per network
    soc = net.initial_state()                   # WESS state of charge
    res = net.solve(track, chainage_m, power_w, soc, dt_s)   # every tick -> Snapshot
    soc = res.soc
    check_invariants(res)                       # KCL at every node, power balance
    led = EnergyLedger(); led.add(res, dt_s); led.summary()   # energies over many ticks
"""

from power.config import (NetworkConfig, SubstationConfig, WessConfig, WessFile, load_network,
                          load_network_with_wess, load_wess, with_wess)
from power.invariants import InvariantReport, check_invariants
from power.ledger import EnergyLedger
from power.network import Network, build_network
from power.results import Snapshot

__all__ = [
    "NetworkConfig", "SubstationConfig", "WessConfig", "WessFile", "load_network",
    "load_network_with_wess", "load_wess", "with_wess", "Network", "build_network", "Snapshot",
    "check_invariants", "InvariantReport", "EnergyLedger",
]
