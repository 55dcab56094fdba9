"""Speed of ``compressor-vib export`` on the 18 s paper scenario (rows/s, messages/s).

Simulates the paper scenario into a temporary bag, then exports it to Parquet and to CSV,
best of ``--repeat`` each (a fresh output directory per run), and prints a Markdown table.
Read (MCAP + rclpy deserialisation + flattening) and write (pyarrow) are timed together, as a
user waits for them::

    ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST PYTHONPATH=. python benchmarks/bench_export.py
"""

from __future__ import annotations

import argparse
import tempfile
import time
from pathlib import Path

from compressor_vib_ros.tools import cli
from compressor_vib_ros.tools.export import export


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--repeat', type=int, default=3)
    args = parser.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        bag = Path(tmp, 'paper')
        assert cli.main(['simulate', '--scenario', 'paper', '--out', str(bag), '--quiet']) == 0
        rows = []
        for fmt in ('parquet', 'csv'):
            best, report = float('inf'), None
            for i in range(args.repeat):
                start = time.perf_counter()
                report = export(bag, Path(tmp, f'{fmt}{i}'), fmt)
                best = min(best, time.perf_counter() - start)
            n_rows = sum(t['rows'] for t in report.values())
            size = sum(Path(t['file']).stat().st_size for t in report.values())
            rows.append((fmt, best, n_rows, size))
        messages = sum(1 for _ in _messages(bag))
    print(f'paper scenario, 18 s: {messages} messages; best of {args.repeat}')
    print('| format | s | rows | krows/s | kmsg/s | output MB |\n|---|---:|---:|---:|---:|---:|')
    for fmt, dt, n_rows, size in rows:
        print(
            f'| {fmt} | {dt:.2f} | {n_rows} | {n_rows / dt / 1e3:.0f} | {messages / dt / 1e3:.1f} '
            f'| {size / 1e6:.2f} |'
        )


def _messages(bag: Path):
    from mcap.reader import make_reader

    for file in sorted(bag.glob('*.mcap')):
        with file.open('rb') as f:
            yield from make_reader(f).iter_messages(log_time_order=False)


if __name__ == '__main__':
    main()
