"""The Dask options that ``taichi-dem sweep`` and ``taichi-dem reproduce`` share."""
from __future__ import annotations

from .. import arguments
from ..errors import UserError


def add_dask_arguments(p) -> None:
    p.add_argument("--jobs", type=arguments.positive_int, metavar="N",
                   help="workers of the LocalCluster: N single-threaded worker processes, one run each at a "
                        "time (default: one per core)")
    p.add_argument("--scheduler", metavar="ADDRESS", type=arguments.name,
                   help="use the running Dask scheduler at ADDRESS (e.g. tcp://head:8786) and its workers "
                        "instead of a LocalCluster; the output folder must be on a file system they all see")
    p.add_argument("--dashboard", default=":8787", metavar="ADDRESS", type=arguments.name,
                   help="LocalCluster dashboard address (default :8787; 'none' for none; needs bokeh)")
    p.add_argument("--overwrite", action="store_true",
                   help="replace run folders that hold complete runs of other settings (otherwise the call "
                        "stops before running anything)")


def cluster_options(args):
    from ..batch.executor import ClusterOptions

    if args.jobs is not None and args.scheduler:
        raise UserError("--jobs sizes a LocalCluster; with --scheduler the cluster's own workers run the runs")
    dashboard = None if str(args.dashboard).lower() == "none" else args.dashboard
    return ClusterOptions(jobs=args.jobs, scheduler=args.scheduler, dashboard=dashboard)
