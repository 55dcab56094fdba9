"""``compressor-vib sweep SPEC.yaml --out DIR [--workers N] [--scheduler ADDRESS]``: labelled
fleet datasets.

Runs every grid point x seed of a sweep specification (:mod:`..runtime.sweep_spec`) and writes
``DIR/index.parquet`` (one row per run: labels, status, bag, features; columns in
:mod:`.sweep_index`) and, with ``bags: true``, ``DIR/bags/<run_id>.mcap``.

Where runs run: locally in a process pool (``--workers N``, default all cores), or on an
existing Dask cluster (``--scheduler tcp://HOST:PORT``). Start one with::

    dask scheduler --host 127.0.0.1 --port 8786            # on the scheduler machine
    dask worker tcp://127.0.0.1:8786 --nworkers 2 --nthreads 1   # on each worker machine
    compressor-vib sweep study.yaml --out /shared/study --scheduler tcp://127.0.0.1:8786

(bind a cluster to the addresses your network needs; 127.0.0.1 keeps it on one machine). Workers
need this package installed (``pip install 'compressor_vib_ros[ros,sweep]'``), one thread each
(the model holds the GIL), and, with ``bags: true``, ``DIR`` on a file system they share with
the client: workers write the bags, the client writes the index. A run is a pure function of its
spec entry and seed, so the rows do not depend on where or with how many workers it ran.

Resumable and safe: one sweep per directory at a time (``DIR/.lock``); the index is rewritten
atomically after every finished run, so a killed
sweep loses only the runs in flight; the same command again skips every run in the index (it
prints how many are done and left; ``--retry-errors`` recomputes failed ones). A run that raises
is recorded as ``error`` with its message and the others go on; a run lost with its worker (a
killed process) is not recorded and runs again next time. Exit status: 0 if every run of the
spec is ``ok``, 1 otherwise, 2 for a bad spec.

Progress on a terminal (tqdm: runs done, failed, ETA) and a summary table per grid point at the
end.
"""

from __future__ import annotations

import argparse
import contextlib
import fcntl
import multiprocessing
import os
import sys
import time
from concurrent.futures import ProcessPoolExecutor, as_completed
from pathlib import Path
from typing import Iterator

from tqdm import tqdm

from ..runtime.sweep_spec import Run, SweepSpec, load_sweep
from . import sweep_index
from .sweep_run import execute

Outcome = tuple[Run, dict | None, str]  # the run, its row (None: lost) and why it was lost
#: One thread per BLAS / OpenMP pool in each local worker, as Dask's nanny starts its workers
#: (``distributed.nanny.pre-spawn-environ``): a run is one thread, and a library pool per worker
#: only contends for the cores the other workers use (benchmarks/RESULTS_sweep.md).
WORKER_ENV = {'OMP_NUM_THREADS': '1', 'OPENBLAS_NUM_THREADS': '1', 'MKL_NUM_THREADS': '1'}


@contextlib.contextmanager
def _environment(values: dict[str, str]):
    """``os.environ`` with ``values`` set while the block runs, restored afterwards."""
    saved = {key: os.environ.get(key) for key in values}
    os.environ.update(values)
    try:
        yield
    finally:
        for key, value in saved.items():
            if value is None:
                os.environ.pop(key, None)
            else:
                os.environ[key] = value


def local_outcomes(spec: SweepSpec, runs: list[Run], out: Path, workers: int) -> Iterator[Outcome]:
    """Run ``runs`` in a pool of ``workers`` fresh processes (forkserver), as they finish.

    The pool's processes start (at the first submits) with :data:`WORKER_ENV`, if this is the
    process's first forkserver (a running one keeps the environment it was started with).
    """
    pool = ProcessPoolExecutor(workers, mp_context=multiprocessing.get_context('forkserver'))
    try:
        with _environment(WORKER_ENV):
            futures = {pool.submit(execute, spec, run, str(out)): run for run in runs}
        for fut in as_completed(futures):
            exc = fut.exception()
            yield (
                futures[fut],
                None if exc else fut.result(),
                f'{type(exc).__name__}: {exc}' if exc else '',
            )
    finally:
        pool.shutdown(wait=True, cancel_futures=True)


def dask_outcomes(client, spec: SweepSpec, runs: list[Run], out: Path) -> Iterator[Outcome]:
    """Run ``runs`` on a ``distributed.Client``'s cluster, as they finish."""
    from distributed import as_completed as dask_completed

    shared = client.scatter(spec, broadcast=True)
    futures = {
        client.submit(
            execute, shared, run, str(out), key=f'sweep-{spec.digest[:8]}-{run.run_id}', pure=False
        ): run
        for run in runs
    }
    try:
        for fut in dask_completed(list(futures)):
            ok = fut.status == 'finished'
            yield (
                futures[fut],
                fut.result() if ok else None,
                '' if ok else f'{fut.status}: {fut.exception()!r}',
            )
    finally:
        client.cancel(list(futures))


class Sweep:
    """The index of one sweep directory and the runs of its spec still to do."""

    def __init__(self, spec: SweepSpec, out: Path, retry_errors: bool = False):
        self.spec, self.out = spec, Path(out)
        self.runs = spec.runs()
        wanted = {r.run_id for r in self.runs}
        old = sweep_index.read_rows(self.out)
        self.dropped = len(old.keys() - wanted)
        self.rows = {
            k: v
            for k, v in old.items()
            if k in wanted and (v['status'] == 'ok' or not retry_errors)
        }
        self.order = sweep_index.columns(self.runs[0].labels)
        self.lost: list[str] = []

    @property
    def todo(self) -> list[Run]:
        return [r for r in self.runs if r.run_id not in self.rows]

    def record(self, outcomes: Iterator[Outcome], bar: tqdm) -> None:
        """Write each finished run into the index as it comes; note the lost ones."""
        for run, row, why in outcomes:
            if row is None:
                self.lost.append(f'{run.run_id}: {why}')
            else:
                self.rows[run.run_id] = row
                self.save()
            bar.update(1)
            bar.set_postfix(failed=self.failed, lost=len(self.lost), refresh=False)

    def save(self) -> Path:
        rows = [self.rows[r.run_id] for r in self.runs if r.run_id in self.rows]
        return sweep_index.write_rows(self.out, rows, self.order)

    @property
    def failed(self) -> int:
        return sum(r['status'] != 'ok' for r in self.rows.values())


def summary_table(sweep: Sweep) -> str:
    """Per grid point: runs ok / failed, mean speed and 1x amplitudes over its seeds."""
    keys = [k for k, _ in sweep.spec.grid]
    groups: dict[tuple, list[dict]] = {}
    for run in sweep.runs:
        groups.setdefault(tuple(str(run.labels[k]) for k in keys), []).append(
            sweep.rows.get(run.run_id)
        )
    head = keys + ['ok', 'failed', 'speed_hz'] + [f'order1_{a}_ms2' for a in 'xyz']
    lines = ['| ' + ' | '.join(head) + ' |', '|' + '---|' * len(head)]
    for point, rows in groups.items():
        ok = [r for r in rows if r and r['status'] == 'ok']
        means = [
            sum(r[c] for r in ok) / len(ok) if ok else float('nan')
            for c in ['speed_hz'] + [f'order1_{a}_ms2' for a in 'xyz']
        ]
        failed = sum(1 for r in rows if r and r['status'] != 'ok')
        lines.append(
            '| '
            + ' | '.join(list(point) + [str(len(ok)), str(failed)] + [f'{m:.4g}' for m in means])
            + ' |'
        )
    return '\n'.join(lines)


def run_sweep(
    spec: SweepSpec,
    out: Path,
    workers: int | None = None,
    client=None,
    retry_errors: bool = False,
    stream=sys.stderr,
) -> Sweep:
    """Run what is left of ``spec`` into ``out`` (locally, or on ``client``'s Dask cluster)."""
    with _exclusive(Path(out)):
        sweep = Sweep(spec, out, retry_errors)
        todo = sweep.todo
        print(
            f'{spec.name}: {len(sweep.runs)} runs, {len(sweep.runs) - len(todo)} done, '
            f'{len(todo)} left'
            + (
                f' ({sweep.dropped} index rows of runs no longer in the spec dropped)'
                if sweep.dropped
                else ''
            ),
            file=stream,
        )
        if sweep.dropped:
            sweep.save()
        if not todo:
            return sweep
        outcomes = (
            dask_outcomes(client, spec, todo, out)
            if client is not None
            else local_outcomes(spec, todo, out, workers or os.cpu_count() or 1)
        )
        with tqdm(
            total=len(todo), unit='run', file=stream, disable=None, dynamic_ncols=True
        ) as bar:
            sweep.record(outcomes, bar)
        return sweep


@contextlib.contextmanager
def _exclusive(out: Path):
    """Hold ``DIR/.lock`` (flock) while a sweep runs there; a second sweep on it is refused.
    Index temporaries a killed sweep left behind are removed once the lock is held.
    """
    out.mkdir(parents=True, exist_ok=True)
    with open(out / '.lock', 'w') as lock:
        try:
            fcntl.flock(lock, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            raise RuntimeError(f'another sweep is running in {out}') from None
        for stale in out.glob(f'.{sweep_index.INDEX}.*.tmp'):
            stale.unlink()
        yield


def sweep_command(args: argparse.Namespace) -> int:
    """The CLI: run the spec, print the summary; 0 if every run is ok."""
    spec = load_sweep(args.spec)
    out, start = Path(args.out), time.perf_counter()
    if args.scheduler:
        from distributed import Client

        with Client(args.scheduler, timeout='30s') as client:
            sweep = run_sweep(spec, out, client=client, retry_errors=args.retry_errors)
    else:
        sweep = run_sweep(spec, out, args.workers, retry_errors=args.retry_errors)
    print(summary_table(sweep))
    wall = time.perf_counter() - start
    print(
        f'\n{len(sweep.rows)} of {len(sweep.runs)} runs in {out / sweep_index.INDEX}, '
        f'{sweep.failed} failed, '
        f'{len(sweep.lost)} lost; {wall:.1f} s',
        file=sys.stderr,
    )
    for line in sweep.lost:
        print(f'lost: {line}', file=sys.stderr)
    return 0 if len(sweep.rows) == len(sweep.runs) and not sweep.failed else 1
