"""Whole workflows of the orchestration layer: a config dataclass in, a result object out.

Each workflow also has a writer for its output folder, and one call that does both (what the
CLI calls). :mod:`netsim.workflows.wess`: WESS siting in paper and network mode.
"""
