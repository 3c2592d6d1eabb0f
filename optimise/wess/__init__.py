"""WESS siting and sizing MILPs (Pyomo + HiGHS).

- :mod:`optimise.wess.pipeline`: validate -> build (``define_*`` steps) -> solve -> check
  termination -> read back, shared by every WESS model.
- :mod:`optimise.wess.paper`: paper mode, the dissertation's siting model from a table of
  per-segment energies (`001_...` Sec. 5.3.2, Tables 5.8-5.12).
- :mod:`optimise.wess.network`: network mode, sites and sizes from coupled simulations of a
  timetable (burnt regeneration, substation demand), energy and demand charges (issue #6).
"""
