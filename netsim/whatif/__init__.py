"""What-if studies (``netsim whatif ...``): scenarios derived from a base case, run in
parallel on Dask, compared in ``scenarios.csv``, plots and a self-contained ``report.html``.

- :mod:`netsim.whatif.derive`: scenario timetables (peak headway, service scale) and the
  headway check hook;
- :mod:`netsim.whatif.store`: scenarios, their input keys and the result store (resume);
- :mod:`netsim.whatif.engine`: the Dask (or in-process) sweep runner with a progress bar;
- :mod:`netsim.whatif.tasks`: what one scenario does on a worker;
- :mod:`netsim.whatif.kpis`: the key figures of a simulated run;
- :mod:`netsim.whatif.studies`: the studies and the study folder;
- :mod:`netsim.whatif.plots`: the comparison plots.

docs/whatif.md describes the commands and their outputs.
"""
