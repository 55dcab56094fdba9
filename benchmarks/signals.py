"""SIGINT / SIGTERM mid-write, N times each: whether the bag is always finished and valid.

Each run starts ``compressor_vib_node`` (config/node.yaml, bag in a temp dir), waits for its bag
file, sleeps a random 1.5-3 s, sends the signal and checks: exit code 0, no traceback, one MCAP
file with a summary, every Imu stamp on the 0.5 ms grid (no gap, no duplicate).

    PYTHONPATH=. python benchmarks/signals.py --runs 20 --out benchmarks/RESULTS_signals.md
"""

from __future__ import annotations

import argparse
import random
import signal
import tempfile
import time
from pathlib import Path

from _procnode import IMU_NS, node_process

from compressor_vib_ros.bag.inspect import bag_stamps, finished, gaps, mcap_files
from compressor_vib_ros.ros import process


def one_run(sig: int, after_s: float) -> dict:
    with tempfile.TemporaryDirectory() as tmp:
        root = Path(tmp)
        proc = node_process('-p', f'bag.path:={root}', '-p', 'status_period:=0.0')
        try:
            code, err = process.signal_after_first_bag(
                proc, root, sig, after_s, start_timeout=120.0
            )
        except (RuntimeError, TimeoutError) as exc:
            return {'ok': False, 'why': str(exc)[-300:]}
        files = mcap_files(root)
        res = {
            'code': code,
            'traceback': 'Traceback' in err,
            'files': len(files),
            'finished': bool(files) and all(finished(f) for f in files),
        }
        if res['finished']:
            stamps, _ = bag_stamps(files)
            res |= {'imu': len(stamps)} | gaps(stamps, IMU_NS)
        res['ok'] = (
            res['code'] == 0
            and not res['traceback']
            and res['files'] == 1
            and res['finished']
            and res.get('imu', 0) > 0
            and res['gaps'] == res['duplicates'] == res['irregular'] == 0
        )
        if not res['ok']:
            res['why'] = err[-500:]
        return res


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument('--runs', type=int, default=20, help='runs per signal')
    ap.add_argument('--out', type=Path, help='write a Markdown result here')
    args = ap.parse_args()
    rows = []
    for i in range(args.runs):
        for sig in (signal.SIGINT, signal.SIGTERM):
            after = random.uniform(1.5, 3.0)
            r = one_run(sig, after)
            rows.append((signal.Signals(sig).name, after, r))
            print(
                f'{i + 1:2d} {signal.Signals(sig).name:7s} after {after:.2f} s: '
                f'{"ok" if r["ok"] else "FAILED"} {r}',
                flush=True,
            )
    lines = [
        '| signal | runs | exit 0, no traceback | finished (summary) | Imu gap-free '
        '| samples per run |',
        '|---|---|---|---|---|---|',
    ]
    for name in ('SIGINT', 'SIGTERM'):
        rs = [r for n, _, r in rows if n == name]
        imu = [r.get('imu', 0) for r in rs]
        lines.append(
            f'| {name} | {len(rs)} | '
            f'{sum(r.get("code") == 0 and not r.get("traceback") for r in rs)} | '
            f'{sum(r.get("finished", False) for r in rs)} '
            f'| {sum(r.get("finished", False) and r.get("gaps") == 0 == r.get("irregular") for r in rs)} '  # noqa: E501
            f'| {min(imu)}-{max(imu)} |'
        )
    text = '\n'.join(lines)
    print(text)
    if args.out:
        args.out.write_text(
            f'# Signals mid-write (benchmarks/signals.py, '
            f'{time.strftime("%Y-%m-%d %H:%M UTC", time.gmtime())})\n\n'
            f'Random 1.5-3 s after the bag file appears; config/node.yaml.\n\n{text}\n'
            + ''.join(f'\nFAILED {n} after {a:.2f} s: {r}\n' for n, a, r in rows if not r['ok'])
        )
    raise SystemExit(0 if all(r['ok'] for _, _, r in rows) else 1)


if __name__ == '__main__':
    main()
