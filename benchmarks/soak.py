"""Soak: one console node in real time for a long run; RSS, CPU, lag and gaps every 10 s.

The node (config/node.yaml: 2 kHz Imu, bag rotated every ``--rotate`` s) runs as a subprocess;
this process subscribes to its housing/imu (best effort, as a user would) and /diagnostics. Every
``--every`` s a CSV row: node RSS [MB], node CPU [% of one core], Imu received and its rate,
samples missing at the subscriber (DDS drops: best effort), latency receive - stamp (p50/p99, the
real-time lag plus transport), the node's overruns / skipped steps. At the end the node gets
SIGINT and the whole bag is read back: every Imu stamp across all rotated files, on the grid, no
gap, no duplicate. Summary: RSS growth [MB/h] (least squares after the warm-up).

    PYTHONPATH=. python benchmarks/soak.py                      # 30 min
    PYTHONPATH=. python benchmarks/soak.py --duration 120 --out benchmarks/soak_2min # CI's version
"""

from __future__ import annotations

import argparse
import csv
import os
import signal
import tempfile
import threading
import time
from pathlib import Path

import numpy as np
from _procnode import DOMAIN, IMU_NS, node_process

from compressor_vib_ros.bag.inspect import bag_stamps, finished, gaps, mcap_files
from compressor_vib_ros.ros.process import cpu_s, rss_mb


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument(
        '--duration', type=float, default=1800.0, help='seconds of streaming (default 30 min)'
    )
    ap.add_argument('--every', type=float, default=10.0, help='sampling period of the figures [s]')
    ap.add_argument(
        '--rotate', type=float, default=None, help='bag.max_duration [s] (default: duration / 4)'
    )
    ap.add_argument('--warmup', type=float, default=20.0, help='seconds left out of the RSS fit')
    ap.add_argument(
        '--out', type=Path, default=Path('benchmarks/soak'), help='writes OUT.csv and OUT.md'
    )
    args = ap.parse_args()
    rotate = args.rotate or max(10.0, args.duration / 4)

    import rclpy
    from diagnostic_msgs.msg import DiagnosticArray
    from rclpy.context import Context
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.node import Node
    from rclpy.qos import QoSProfile, ReliabilityPolicy
    from sensor_msgs.msg import Imu

    from compressor_vib_ros.bag.writer import QOS_PROFILES
    from compressor_vib_ros.model import params

    h_s = 1.0 / params.load_compressor().simulation.internal_rate  # one skipped step [s]

    tmp = tempfile.TemporaryDirectory()
    root = Path(tmp.name)
    proc = node_process(
        '-p', f'bag.path:={root}', '-p', 'status_period:=0.0', '-p', f'bag.max_duration:={rotate}'
    )
    ctx = Context()
    rclpy.init(context=ctx, domain_id=DOMAIN)
    node = Node('soak_listener', context=ctx)
    lock = threading.Lock()
    buf: list[tuple[int, int]] = []  # (receive ns, stamp ns) since the last row
    diag: dict[str, str] = {}

    def on_imu(m):
        with lock:
            buf.append(
                (time.time_ns(), m.header.stamp.sec * 1_000_000_000 + m.header.stamp.nanosec)
            )

    def on_diag(m):
        diag.clear()
        diag.update({kv.key: kv.value for kv in m.status[0].values})

    node.create_subscription(
        Imu,
        'housing/imu',
        on_imu,
        QoSProfile(depth=1000, reliability=ReliabilityPolicy.BEST_EFFORT),
    )
    node.create_subscription(DiagnosticArray, '/diagnostics', on_diag, QOS_PROFILES['reliable'])
    ex = SingleThreadedExecutor(context=ctx)
    ex.add_node(node)
    threading.Thread(target=ex.spin, daemon=True).start()

    rows = []
    try:
        t_wait = time.monotonic()
        while not buf and proc.poll() is None and time.monotonic() - t_wait < 120:
            time.sleep(0.1)
        if proc.poll() is not None or not buf:
            raise SystemExit(
                f'node did not start: {proc.poll()} '
                f'{proc.stderr.read()[-500:] if proc.poll() is not None else ""}'
            )
        start = time.monotonic()
        last_t, last_cpu, last_stamp = start, cpu_s(proc.pid), None
        with lock:
            buf.clear()
        while time.monotonic() - start < args.duration and proc.poll() is None:
            time.sleep(max(0.0, start + (len(rows) + 1) * args.every - time.monotonic()))
            now, cpu = time.monotonic(), cpu_s(proc.pid)
            with lock:
                got, buf[:] = list(buf), []
            stamps = np.array([s for _, s in got], dtype=np.int64)
            lat = np.array([r - s for r, s in got], dtype=np.int64) * 1e-6
            # samples the subscriber missed: the stamps span minus what arrived
            first = (
                last_stamp + IMU_NS
                if last_stamp is not None
                else (stamps[0] if len(stamps) else 0)
            )
            expected = int((stamps.max() - first) // IMU_NS + 1) if len(stamps) else 0
            missing = max(0, expected - len(np.unique(stamps)))
            if len(stamps):
                last_stamp = int(stamps.max())
            row = {
                't_s': round(now - start, 1),
                'rss_mb': round(rss_mb(proc.pid), 2),
                'cpu_pct': round(100 * (cpu - last_cpu) / (now - last_t), 1),
                'imu_received': len(got),
                'imu_rate_hz': round(len(got) / (now - last_t), 1),
                'imu_missing_at_subscriber': missing,
                'latency_p50_ms': round(float(np.percentile(lat, 50)), 2) if len(lat) else '',
                'latency_p99_ms': round(float(np.percentile(lat, 99)), 2) if len(lat) else '',
                # stamps fall behind the clock by the model time overruns skipped: without it
                'latency_minus_skipped_p99_ms': round(
                    float(np.percentile(lat, 99))
                    - int(diag.get('skipped_steps', 0) or 0) * h_s * 1e3,
                    2,
                )
                if len(lat)
                else '',
                'node_lag_s': diag.get('real_time_lag_s', ''),
                'overruns': diag.get('overruns', ''),
                'skipped_steps': diag.get('skipped_steps', ''),
                'bag_bytes': diag.get('bag_bytes', ''),
            }
            rows.append(row)
            last_t, last_cpu = now, cpu
            print(row, flush=True)
        died = proc.poll()
        proc.send_signal(signal.SIGINT)
        _, err = proc.communicate(timeout=120)
    finally:
        if proc.poll() is None:
            proc.kill()
        ex.shutdown(timeout_sec=2.0)
        node.destroy_node()
        ctx.try_shutdown()

    files = mcap_files(root)
    stamps, per_file = bag_stamps(files)
    g = gaps(stamps, IMU_NS)
    t = np.array([r['t_s'] for r in rows])
    rss = np.array([r['rss_mb'] for r in rows])
    fit = t >= args.warmup
    slope = float(np.polyfit(t[fit], rss[fit], 1)[0]) * 3600 if fit.sum() >= 2 else float('nan')
    cpu = np.array([r['cpu_pct'] for r in rows])
    p99 = [r['latency_p99_ms'] for r in rows if r['latency_p99_ms'] != '']
    summary = {
        'duration_s': round(float(t[-1]) if len(t) else 0.0, 1),
        'node_died': died is not None,
        'exit_code': proc.returncode,
        'traceback': 'Traceback' in err,
        'rss_start_mb': float(rss[0]),
        'rss_end_mb': float(rss[-1]),
        'rss_max_mb': float(rss.max()),
        'rss_growth_mb_per_h': round(slope, 2),
        'cpu_mean_pct': round(float(cpu.mean()), 1),
        'cpu_max_pct': round(float(cpu.max()), 1),
        'imu_rate_mean_hz': round(float(np.mean([r['imu_rate_hz'] for r in rows])), 1),
        'latency_p99_ms_worst_interval': max(p99) if p99 else None,
        'latency_minus_skipped_p99_ms_worst_interval': max(
            (
                r['latency_minus_skipped_p99_ms']
                for r in rows
                if r['latency_minus_skipped_p99_ms'] != ''
            ),
            default=None,
        ),
        'imu_missing_at_subscriber': int(sum(r['imu_missing_at_subscriber'] for r in rows)),
        'overruns': rows[-1]['overruns'],
        'skipped_steps': rows[-1]['skipped_steps'],
        'bag_files': len(files),
        'bag_files_finished': sum(finished(f) for f in files),
        'bag_imu_per_file': per_file,
        'bag_imu_total': len(stamps),
        'bag_imu_span_s': round((stamps[-1] - stamps[0]) * 1e-9, 3) if stamps else 0,
    } | {f'bag_imu_{k}': v for k, v in g.items()}
    args.out.parent.mkdir(parents=True, exist_ok=True)
    with open(f'{args.out}.csv', 'w', newline='') as f:
        w = csv.DictWriter(f, fieldnames=list(rows[0]))
        w.writeheader()
        w.writerows(rows)
    md = [
        f'# Soak ({time.strftime("%Y-%m-%d %H:%M UTC", time.gmtime())}): '
        f'`benchmarks/soak.py --duration {args.duration:g}`',
        '',
        'config/node.yaml, 2 kHz Imu, bag rotated every '
        f'{rotate:g} s; subscriber in the measuring process; 1-minute load average '
        f'{os.getloadavg()[0]:.2f} at the end (the machine may be shared).',
        '',
        '| figure | value |',
        '|---|---|',
    ] + [f'| {k} | {v} |' for k, v in summary.items()]
    Path(f'{args.out}.md').write_text(
        '\n'.join(md) + f'\n\nPer-interval rows: `{args.out.name}.csv`.\n'
    )
    print('\n'.join(md))
    tmp.cleanup()
    ok = (
        not summary['node_died']
        and proc.returncode == 0
        and not summary['traceback']
        and summary['bag_files'] == summary['bag_files_finished']
        and g['gaps'] == g['duplicates'] == 0
        and g['irregular'] == 0
    )
    raise SystemExit(0 if ok else 1)


if __name__ == '__main__':
    main()
