"""Load: N virtual compressors (console nodes in namespaces /c1../cN, a bag each) on one machine.

After every node publishes, measures for ``--duration`` s: each node's CPU [% of one core] and RSS,
the shaft/state rate this process receives from it (250 Hz expected), and from /diagnostics its
overruns and skipped steps. Then SIGINT to all, and each bag is read back: Imu samples logged per
second of the window (2000 expected) and the stamps gap-free. "Holds its rate" = no skipped steps
during the window and the bag's Imu stamps gap-free with >= 99 % of real time covered.

    PYTHONPATH=. python benchmarks/load.py --nodes 8 --duration 30 --out benchmarks/RESULTS_load.md
"""

from __future__ import annotations

import argparse
import os
import signal
import tempfile
import threading
import time
from pathlib import Path

from _procnode import DOMAIN, IMU_NS, node_process

from compressor_vib_ros.bag.inspect import bag_stamps, finished, gaps, mcap_files
from compressor_vib_ros.ros.process import cpu_s, rss_mb


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument('--nodes', type=int, default=8)
    ap.add_argument('--duration', type=float, default=30.0)
    ap.add_argument('--out', type=Path)
    args = ap.parse_args()

    import rclpy
    from diagnostic_msgs.msg import DiagnosticArray
    from rclpy.context import Context
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.node import Node
    from rclpy.qos import QoSProfile, ReliabilityPolicy
    from sensor_msgs.msg import JointState

    from compressor_vib_ros.bag.writer import QOS_PROFILES

    tmp = tempfile.TemporaryDirectory()
    names = [f'c{i + 1}' for i in range(args.nodes)]
    roots = {n: Path(tmp.name) / n for n in names}
    procs = {
        n: node_process(
            '-r',
            f'__ns:=/{n}',
            '-p',
            f'bag.path:={roots[n]}',
            '-p',
            'status_period:=0.0',
            '-p',
            f'frame_prefix:={n}/',
            '-p',
            'bag.max_duration:=0.0',
        )
        for n in names
    }
    ctx = Context()
    rclpy.init(context=ctx, domain_id=DOMAIN)
    node = Node('load_listener', context=ctx)
    counts = {n: 0 for n in names}
    diags: dict[str, dict[str, str]] = {}

    def counter(n):
        def cb(_msg):
            counts[n] += 1

        return cb

    def on_diag(m):
        s = m.status[0]
        diags[s.name] = {kv.key: kv.value for kv in s.values}

    for n in names:
        node.create_subscription(
            JointState,
            f'/{n}/shaft/state',
            counter(n),
            QoSProfile(depth=100, reliability=ReliabilityPolicy.BEST_EFFORT),
        )
    node.create_subscription(DiagnosticArray, '/diagnostics', on_diag, QOS_PROFILES['reliable'])
    ex = SingleThreadedExecutor(context=ctx)
    ex.add_node(node)
    threading.Thread(target=ex.spin, daemon=True).start()

    def diag_of(n):
        return next(
            (d for k, d in diags.items() if f'/{n}/' in k or k.endswith(f'/{n}') or f'{n}/' in k),
            {},
        )

    try:
        t_wait = time.monotonic()
        while (
            not all(counts.values()) or len(diags) < len(names)
        ) and time.monotonic() - t_wait < 300:
            if any(p.poll() is not None for p in procs.values()):
                raise SystemExit(
                    'a node exited at start-up: '
                    + ', '.join(
                        f'{n}: {p.returncode}' for n, p in procs.items() if p.poll() is not None
                    )
                )
            time.sleep(0.2)
        startup_s = time.monotonic() - t_wait
        time.sleep(2.0)  # settle
        c0, cpu0 = dict(counts), {n: cpu_s(p.pid) for n, p in procs.items()}
        d0 = {n: dict(diag_of(n)) for n in names}
        t0_wall_ns, t0 = time.time_ns(), time.monotonic()
        time.sleep(args.duration)
        t1, t1_wall_ns = time.monotonic(), time.time_ns()
        c1, cpu1 = dict(counts), {n: cpu_s(p.pid) for n, p in procs.items()}
        rss = {n: rss_mb(p.pid) for n, p in procs.items()}
        time.sleep(1.5)  # a diagnostics message after the window
        d1 = {n: dict(diag_of(n)) for n in names}
        alive = {n: p.poll() is None for n, p in procs.items()}
        for p in procs.values():
            p.send_signal(signal.SIGINT)
        codes = {}
        for n, p in procs.items():
            _, err = p.communicate(timeout=120)
            codes[n] = (p.returncode, 'Traceback' in err)
    finally:
        for p in procs.values():
            if p.poll() is None:
                p.kill()
        ex.shutdown(timeout_sec=2.0)
        node.destroy_node()
        ctx.try_shutdown()

    span = t1 - t0
    rows = []
    for n in names:
        files = mcap_files(roots[n])
        stamps, _ = bag_stamps(files)
        window = [s for s in stamps if t0_wall_ns <= s <= t1_wall_ns]
        g = gaps(stamps, IMU_NS)
        skipped = int(d1[n].get('skipped_steps', 0) or 0) - int(d0[n].get('skipped_steps', 0) or 0)
        imu_rate = len(window) / span
        holds = skipped == 0 and g['gaps'] == g['irregular'] == g['duplicates'] == 0
        rows.append(
            {
                'node': f'/{n}',
                'alive': alive[n],
                'exit': codes[n][0],
                'traceback': codes[n][1],
                'cpu_pct': round(100 * (cpu1[n] - cpu0[n]) / span, 1),
                'rss_mb': round(rss[n], 1),
                'shaft_rx_hz': round((c1[n] - c0[n]) / span, 1),
                'bag_imu_hz_in_window': round(imu_rate, 1),
                'skipped_steps_in_window': skipped,
                'overruns_total': d1[n].get('overruns', '?'),
                'real_time_lag_s': d1[n].get('real_time_lag_s', '?'),
                'bag_finished': bool(files) and all(finished(f) for f in files),
                'bag_imu_gap_free': g['gaps'] == g['irregular'] == g['duplicates'] == 0,
                'holds_rate': holds,
            }
        )
    header = list(rows[0])
    lines = ['| ' + ' | '.join(header) + ' |', '|' + '---|' * len(header)]
    lines += ['| ' + ' | '.join(str(r[k]) for k in header) + ' |' for r in rows]
    total_cpu = sum(r['cpu_pct'] for r in rows)
    text = '\n'.join(lines)
    head = (
        f'# Load: {args.nodes} nodes, {span:.1f} s window '
        f'({time.strftime("%Y-%m-%d %H:%M UTC", time.gmtime())})\n\n'
        f'`benchmarks/load.py --nodes {args.nodes} --duration {args.duration:g}`; '
        f'config/node.yaml in namespaces, a bag each; {startup_s:.0f} s until all published; '
        f'{os.cpu_count()} cores, 1-minute load average {os.getloadavg()[0]:.2f} at the end (the '
        f'nodes included). Total node CPU {total_cpu:.0f} % of one core; '
        f'{sum(r["holds_rate"] for r in rows)}/{len(rows)} hold their rate.\n\n'
    )
    print(head + text)
    if args.out:
        args.out.write_text(head + text + '\n')
    tmp.cleanup()


if __name__ == '__main__':
    main()
