"""Run one experiment's runs as Ray tasks and write the summary that ``weave reproduce`` writes.

    python -m weave.sweep experiments/FILE.toml [--address auto] [--out DIR] [--quick]
                                                [--predictor evolve|cv] [--num-cpus N]

Each run of the experiment (benchmark x penetration x seed x overrides) is one Ray task that
makes its run folder under ``OUT/runs/`` exactly as ``weave reproduce`` would (finished runs are
kept, so an interrupted sweep resumes); then the experiment's tables, figures, ``runs.csv`` and
the report are written from those folders. ``--address auto`` joins a running cluster (the
workers need this package installed and read the experiment file and the output folder from a
shared path); without it Ray starts locally.
"""

from __future__ import annotations

import argparse
import os
import sys
from typing import Optional, Sequence

from . import _core


def _make_run(file: str, key: str, out: str, quick: bool, predictor: str) -> bool:
    """One run (a Ray task); true when it was made, false when it was already there."""
    from . import _core as core

    return bool(core.make_run(file, key, out, quick, predictor))


def run_keys(file: str, quick: bool) -> list[str]:
    return list(_core.experiment_runs(file, quick))


def sweep(
    file: str,
    out: str,
    quick: bool = False,
    predictor: str = "evolve",
    address: Optional[str] = None,
    num_cpus: Optional[int] = None,
) -> str:
    """Make the runs of ``file`` as Ray tasks, then summarise; the path of ``runs.csv``."""
    import ray

    file, out = os.path.abspath(file), os.path.abspath(out)
    # One thread per run, as `weave reproduce` does: local workers inherit this variable.
    os.environ.setdefault("RAYON_NUM_THREADS", "1")
    started = False
    if not ray.is_initialized():
        ray.init(address=address, num_cpus=num_cpus, include_dashboard=False, log_to_driver=False)
        started = True
    try:
        task = ray.remote(num_cpus=1)(_make_run)
        keys = run_keys(file, quick)
        refs = [task.remote(file, k, out, quick, predictor) for k in keys]
        made = sum(bool(x) for x in ray.get(refs))
        print(f"{len(keys)} runs: {made} made, {len(keys) - made} found", file=sys.stderr)
    finally:
        if started:
            ray.shutdown()
    return _core.summarise(file, out, quick, predictor)


def main(argv: Optional[Sequence[str]] = None) -> int:
    ap = argparse.ArgumentParser(prog="python -m weave.sweep", description=__doc__.split("\n\n")[0])
    ap.add_argument("experiment", help="experiment file (experiments/*.toml)")
    ap.add_argument("--address", default=None, help="Ray cluster address (auto: a running cluster)")
    ap.add_argument("--out", default=None, help="output folder (default runs/sweep or runs/sweep-quick)")
    ap.add_argument("--quick", action="store_true", help="the file's [quick] table: short runs, few seeds")
    ap.add_argument("--predictor", default="evolve", help="HV predictor of the MPC runs: evolve or cv")
    ap.add_argument("--num-cpus", type=int, default=None, help="CPUs of a local Ray (default: all)")
    a = ap.parse_args(argv)
    out = a.out or ("runs/sweep-quick" if a.quick else "runs/sweep")
    csv = sweep(a.experiment, out, a.quick, a.predictor, a.address, a.num_cpus)
    print(f"summary in {csv}; report in {os.path.join(out, 'README.md')}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
