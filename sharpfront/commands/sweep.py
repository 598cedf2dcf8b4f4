"""``sharpfront sweep SWEEP.toml``: run a parameter sweep (local processes or a Dask scheduler)."""

from __future__ import annotations

import sys

NAME = "sweep"
HELP = "run a parameter sweep described in a TOML file (resumes an interrupted one)"

EPILOG = """\
A sweep file:

  [sweep]
  task = "sharpfront.sweep:relax_single_cluster"   # or "scene" with scene = "x.toml"
  out_dir = "relax_sweep"      # relative to this file
  seeds = 3                    # per variation (or a list of seeds)
  base_seed = 1
  [params]                     # the base Params (or [base] for a dict)
  n_star = 0.2
  C = 0.3125
  eps = 0.3
  L = 100.0
  [grid]                       # Cartesian product (or [[points]] tables)
  L = [100.0, 200.0, 400.0]
  [kwargs]                     # fixed keyword arguments of the task
  spread = 0.2

Running it again into the same out_dir skips the tasks already done. A task module in the
sweep file's folder is importable (task = "mytasks:run" for mytasks.py beside it), except on
a remote Dask cluster, whose workers must be able to import it themselves.
"""


def configure(parser):
    import argparse

    parser.formatter_class = argparse.RawDescriptionHelpFormatter
    parser.epilog = EPILOG
    parser.add_argument("file", metavar="SWEEP.toml", help="the sweep file")
    parser.add_argument(
        "--workers", type=int, default=None, help="local worker processes (default: one per core)"
    )
    parser.add_argument(
        "--scheduler",
        metavar="ADDRESS",
        default=None,
        help="Dask scheduler address (tcp://host:8786), or 'local' for a Dask LocalCluster "
        "of --workers processes; needs the [distributed] extra",
    )
    parser.add_argument("--out", default=None, help="sweep folder (overrides [sweep] out_dir)")
    parser.add_argument("--serial", action="store_true", help="run tasks in this process")
    parser.add_argument("--dry-run", action="store_true", help="list the tasks and exit")
    bar = parser.add_mutually_exclusive_group()
    bar.add_argument("--progress", dest="progress", action="store_true", default=None,
                     help="always show the progress bar")  # fmt: skip
    bar.add_argument("--no-progress", dest="progress", action="store_false",
                     help="never show the progress bar")  # fmt: skip


def main(args) -> int:
    import os
    from pathlib import Path

    from ..sweep import _plan, expand_grid, read_sweep_file, sweep

    spec = read_sweep_file(args.file)
    # a task module next to the sweep file is importable (here, by forked workers and by the
    # processes of --scheduler local, which inherit PYTHONPATH)
    here = str(Path(args.file).resolve().parent)
    if here not in sys.path:
        sys.path.insert(0, here)
    if args.scheduler == "local":
        old = os.environ.get("PYTHONPATH")
        os.environ["PYTHONPATH"] = here + (os.pathsep + old if old else "")
    if args.out is not None:
        spec["out_dir"] = Path(args.out)
    if args.workers is not None and args.workers < 1:
        raise ValueError(f"--workers = {args.workers}; allowed range: --workers >= 1")
    if args.serial and (args.scheduler or args.workers):
        raise ValueError("--serial cannot be combined with --workers or --scheduler")
    if args.dry_run:
        tasks = _plan(expand_grid(spec["grid"]), spec["seeds"], spec["base_seed"],
                      spec["common_seeds"])  # fmt: skip
        print(f"{len(tasks)} tasks of {spec['func']} into {spec['out_dir']}")
        for t in tasks:
            print(f"  {t.key}  seed={t.seed}")
        return 0

    cluster = client = None
    executor, workers = None, args.workers
    if args.serial:
        executor = "serial"
    elif args.scheduler:
        try:
            from distributed import Client, LocalCluster
        except ImportError as exc:  # pragma: no cover - dask is in the test extra
            raise ValueError(
                "--scheduler needs Dask: pip install 'sharpfront[distributed]'"
            ) from exc
        if args.scheduler == "local":
            cluster = LocalCluster(
                n_workers=args.workers, threads_per_worker=1, processes=True,
                dashboard_address=":0",
            )  # fmt: skip
            client = Client(cluster)
        else:
            client = Client(args.scheduler)
        executor, workers = client, None
    try:
        res = sweep(**spec, executor=executor, workers=workers, progress=args.progress)
    finally:
        if client is not None:
            client.close()
        if cluster is not None:
            cluster.close()
    print(
        f"{res.n_tasks} tasks: {res.n_ok} ok, {res.n_failed} failed; "
        f"{res.n_run} run, {res.n_skipped} skipped in {res.wall_time:.1f} s"
    )
    print(f"table: {res.out_dir / 'results.csv'}")
    for row in res.failed[:10]:
        print(f"  {row['status']}: {row['key']}: {row['error']}", file=sys.stderr)
    return 0 if res.complete else 1
