"""Many runs at once on Dask: a run as one task, the executor that plans and submits
them (skipping complete runs), and parameter sweeps over a case (docs/cluster.md).

* :mod:`.runs`: :class:`~.runs.BatchRun`, one run folder to fill, and whether it is
  complete;
* :mod:`.task`: one run as a Dask task, in a fresh ``python`` subprocess that dies with
  its worker, written into a staging folder and moved into place when it ends;
* :mod:`.executor`: the Dask client (a ``LocalCluster`` or a running scheduler), the
  plan, the submission, the progress lines and ``timings.json``;
* :mod:`.sweep`: the Cartesian product of grids and seeds, run-folder names, the
  summary tables and the comparison plots.
"""
