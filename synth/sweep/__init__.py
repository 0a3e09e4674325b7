"""Hardware co-design sweeps on Dask: candidates, the task, the result store, Pareto fronts.

The layer between synthesis/sim/report and cli (docs/develop.md): ``plan`` expands a spec's
``sweep:`` section into candidates (``catalogue`` reads the motor CSV), ``task`` runs one
candidate through :func:`synth.synthesis.synthesize.synthesize` into plain rows, ``store``
keeps finished candidates on disk and assembles the Parquet file, ``run`` drives a
``distributed.Client``, ``pareto`` draws the fronts (docs/sweep.md).
"""
