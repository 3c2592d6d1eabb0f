"""netsim: energy simulation of electrified DC commuter railways.

SI units inside (m, s, kg, N, W, J, V, A, Ohm); names at the edges carry their unit.
"""

__version__ = "0.1.0"
