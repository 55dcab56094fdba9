"""``DIR/index.parquet`` of a sweep: one row per finished run, rewritten atomically.

Columns, in order (every one with its unit and definition in ``docs/sweep.md``, from
:func:`describe`):

* ``run_id`` (text): 16 hex digits hashing everything the run depends on (shared spec inputs,
  grid point, seed); ``seed`` (1): sensor noise, bearing knocking and the scatter draws;
* ``line_frequency`` [Hz]: ``simulation.line_frequency``; ``faults`` (JSON text): the run's
  fault list, ``[]`` when healthy;
* every other grid key by its key (non-scalar values as JSON text), then every concrete scatter
  key (``springs[2].axial_stiffness``) with its drawn value, in the key's unit;
* ``status`` (``ok`` / ``error``), ``error`` (``Type: message``, empty when ok), ``bag`` (the
  run's MCAP relative to ``DIR``, ``bags/<run_id>.mcap``; empty without bags or on error);
* the features of :data:`~..runtime.features.FEATURES` (NaN for a failed run): ``speed_hz``
  [Hz], ``rms_{x,y,z}_ms2``, ``order{1..5}_{x,y,z}_ms2``, ``band_3_50hz_rms_{x,y,z}_ms2``,
  ``band_150_900hz_rms_{x,y,z}_ms2`` [m/s^2], ``crest_{x,y,z}``, ``kurtosis_{x,y,z}`` [1].

Rows follow the spec's run order. The file is written to a temporary file in ``DIR``, fsync'ed
and moved over the old one (``os.replace``), then the directory is fsync'ed: a reader or a kill
sees the old index or the new one, never half of one.
"""

from __future__ import annotations

import os
from pathlib import Path

import pyarrow as pa
import pyarrow.parquet as pq

from ..runtime.features import FEATURES, NAMES

FIXED = (
    (
        'run_id',
        'text',
        '16 hex digits hashing everything the run depends on (spec inputs, grid point, seed)',
    ),
    ('seed', '1', 'seed of the sensor noise, the bearing knocking and the scatter draws'),
    ('line_frequency', 'Hz', 'supply frequency (simulation.line_frequency)'),
    ('faults', 'JSON', "the run's fault list as canonical JSON text, [] when healthy"),
)
OUTCOME = (
    ('status', 'text', 'ok or error'),
    ('error', 'text', "'Type: message' of a failed run, empty when ok"),
    (
        'bag',
        'text',
        "the run's MCAP relative to the sweep directory, empty without bags or on error",
    ),
)
INDEX = 'index.parquet'


def columns(label_keys) -> list[str]:
    """Column order: fixed labels, the other labels (grid, then scatter keys), outcome,
    features.
    """
    fixed = [name for name, _, _ in FIXED]
    return (
        fixed
        + [k for k in label_keys if k not in fixed]
        + [n for n, _, _ in OUTCOME]
        + list(NAMES)
    )


def read_rows(directory: Path) -> dict[str, dict]:
    """The rows of an existing index by ``run_id`` (empty if there is none).

    Read through one open file: ``pq.read_table(path)`` opens the path twice (footer, then
    pages), so an index replaced between the two opens (a sweep running) mixed two files
    ("Page was smaller than expected": 349 of 2816 reads while a thread rewrote the index).
    """
    path = Path(directory) / INDEX
    try:
        fh = open(path, 'rb')
    except FileNotFoundError:
        return {}
    with fh:
        return {row['run_id']: row for row in pq.read_table(fh).to_pylist()}


def write_rows(directory: Path, rows: list[dict], order: list[str]) -> Path:
    """Write ``rows`` (columns in ``order``) as the index, atomically; its path."""
    directory = Path(directory)
    table = pa.Table.from_pylist([{k: row.get(k) for k in order} for row in rows])
    final, tmp = directory / INDEX, directory / f'.{INDEX}.{os.getpid()}.tmp'
    try:
        with open(tmp, 'wb') as fh:
            pq.write_table(table, fh)
            fh.flush()
            os.fsync(fh.fileno())
        os.replace(tmp, final)
    finally:
        tmp.unlink(missing_ok=True)
    fd = os.open(directory, os.O_RDONLY)
    try:
        os.fsync(fd)
    finally:
        os.close(fd)
    return final


def describe() -> list[tuple[str, str, str]]:
    """(column, unit, definition) of the fixed, outcome and feature columns (for docs and
    tests).
    """
    return list(FIXED) + list(OUTCOME) + list(FEATURES)
