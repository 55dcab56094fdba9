r"""Real-time behaviour of ``compressor_vib_node``, measured from another process.

The node runs as a subprocess (``python -m compressor_vib_ros.ros.node --ros-args --params-file
config/node.yaml``, MCAP on, bag in a temp dir); this script is the subscriber. DDS stays on this
machine (``ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST``) on ``ROS_DOMAIN_ID`` if set, else a random
domain. ``--tree DIR`` runs the node of another source tree (a worktree of an older commit) with
this script, for side-by-side runs.

1. Defaults (2 kHz Imu, spectra at 2 Hz, MCAP on) for ``--duration`` s (60): the node's CPU
   (utime + stime from ``/proc/<pid>/stat``, % of one core), publish lag on ``housing/imu`` =
   receive wall time - stamp (the stamps are ``t0 + n / fs`` with t0 the node's ROS clock when its
   model time started, so the difference is the lag) p50 / p99 / max, and gaps in the stamps.
2. Sweep of ``imu_rate`` (``--rates``, each dividing the 20 kHz internal rate) for
   ``--sweep-duration`` s each: the highest rate with zero gaps and lag p99 <= 5 ms.
3. Command-to-effect latency (``--trials``): ``motor/enable`` false -> first ``shaft/state`` whose
   motor torque (``effort``) is 0; back on -> torque > 0; ``line/frequency`` 50 -> first negative
   torque (the synchronous speed drops below the shaft speed); ``~/set_motor`` round trip.

The subscriber uses the sensor-data QoS (best effort, keep last 5) as a user would, or a deeper
history (``--depth``); it takes the messages serialised (``raw=True``), reads the stamp from the
CDR bytes and drains every queued message per executor wake-up, so that it costs as little as an
rclpy subscriber can; its own CPU is reported. Three lags per message, all minus the stamp:
``lag`` = the DDS reception time in the subscriber (``received_timestamp``: what the targets
mean), ``publish`` = the node's publish call (``source_timestamp``), ``taken`` = when the Python
callback had it. ``node real_time_lag`` and ``overruns`` are the node's own view from
``/diagnostics`` (how far its model was behind its clock). Usage::

    ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST PYTHONPATH=. python benchmarks/bench_node.py \
        [--duration 60] [--sweep-duration 20] [--rates 2000,5000,10000,20000] \
        [--tree /work/wt-old] [--out benchmarks/RESULTS_node.md]
"""

from __future__ import annotations

import argparse
import glob
import os
import random
import struct
import subprocess
import sys
import tempfile
import threading
import time
from dataclasses import dataclass
from pathlib import Path

os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'
DOMAIN = int(os.environ.get('ROS_DOMAIN_ID') or random.SystemRandom().randint(1, 100))
os.environ['ROS_DOMAIN_ID'] = str(DOMAIN)

import numpy as np  # noqa: E402
import rclpy  # noqa: E402
from diagnostic_msgs.msg import DiagnosticArray  # noqa: E402
from rclpy.context import Context  # noqa: E402
from rclpy.executors import SingleThreadedExecutor  # noqa: E402
from rclpy.node import Node  # noqa: E402
from rclpy.qos import QoSProfile, ReliabilityPolicy, qos_profile_sensor_data  # noqa: E402
from sensor_msgs.msg import Imu, JointState  # noqa: E402
from std_msgs.msg import Bool, Float64  # noqa: E402
from std_srvs.srv import SetBool  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]  # the tree whose node runs (--tree)
RELIABLE = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE)
CLK_TCK = os.sysconf('SC_CLK_TCK')
STAMP = struct.Struct('<iI')  # header.stamp after the 4-byte CDR encapsulation header
LAG_TARGET_MS, CPU_TARGET = 5.0, 15.0


def cpu_seconds(pid: int) -> float:
    """Utime + stime of a process (all its threads) [s]."""
    fields = Path(f'/proc/{pid}/stat').read_text().rsplit(')', 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / CLK_TCK


def node_module(tree: Path) -> str:
    """The node's module in ``tree`` (``ros/node.py``; the flat layout before the layers)."""
    layered = (tree / 'compressor_vib_ros' / 'ros' / 'node.py').exists()
    return 'compressor_vib_ros.ros.node' if layered else 'compressor_vib_ros.node'


class NodeProcess:
    """compressor_vib_node in a subprocess, bag in a temp dir."""

    extra: tuple[str, ...] = ()  # --param, for every run
    tree: Path = ROOT  # --tree: the source tree the node runs from

    def __init__(self, *params: str):
        self.tmp = tempfile.TemporaryDirectory(prefix='bench_node_')
        env = os.environ | {
            'PYTHONPATH': os.pathsep.join(
                filter(None, [str(self.tree), os.environ.get('PYTHONPATH')])
            )
        }
        args = [
            '--params-file',
            str(self.tree / 'config/node.yaml'),
            '-p',
            f'bag.path:={self.tmp.name}',
            '-p',
            'status_period:=0.0',
        ]
        for p in (*self.extra, *params):
            args += ['-p', p]
        self.proc = subprocess.Popen(
            [sys.executable, '-m', node_module(self.tree), '--ros-args', *args],
            cwd=self.tree,
            env=env,
            stderr=subprocess.PIPE,
            text=True,
        )

    def wait_started(self, timeout: float = 30.0) -> None:
        end = time.monotonic() + timeout
        while not glob.glob(f'{self.tmp.name}/*/*.mcap'):
            if self.proc.poll() is not None:
                raise RuntimeError(
                    f'node exited {self.proc.returncode}: {self.proc.stderr.read()}'
                )
            if time.monotonic() > end:
                raise RuntimeError('node did not start')
            time.sleep(0.05)

    def stop(self, cleanup: bool = True) -> str:
        """Stop the node (SIGINT: it finishes its bag); its stderr. ``cleanup``: remove the bag
        (else the caller reads it in ``tmp`` and removes it).
        """
        self.proc.send_signal(2)
        try:
            _, err = self.proc.communicate(timeout=20)
        except subprocess.TimeoutExpired:
            self.proc.kill()
            _, err = self.proc.communicate()
        if cleanup:
            self.tmp.cleanup()
        return err

    def bag_bytes(self) -> int:
        return sum(os.path.getsize(f) for f in glob.glob(f'{self.tmp.name}/*/*.mcap'))


class Subscriber(Node):
    """housing/imu (raw), shaft/state, command publishers, set_motor client."""

    def __init__(self, context: Context, depth: int):
        super().__init__('bench_subscriber', context=context)
        self.recording = False
        self.imu: list[tuple[int, int, int, int]] = []  # (stamp, source, received, taken) ns
        self.shaft: list[tuple[int, float, float]] = []  # (receive wall ns, speed Hz, torque N m)
        qos = (
            qos_profile_sensor_data
            if depth == qos_profile_sensor_data.depth
            else QoSProfile(depth=depth, reliability=ReliabilityPolicy.BEST_EFFORT)
        )
        self.imu_sub = self.create_subscription(Imu, 'housing/imu', self._on_imu, qos, raw=True)
        self.create_subscription(
            JointState, 'shaft/state', self._on_shaft, qos_profile_sensor_data
        )
        self.diag: list[dict[str, str]] = []  # the node's own view: real_time_lag_s, overruns
        self.create_subscription(DiagnosticArray, '/diagnostics', self._on_diag, RELIABLE)
        self.motor = self.create_publisher(Bool, 'motor/enable', RELIABLE)
        self.line = self.create_publisher(Float64, 'line/frequency', RELIABLE)
        self.set_motor = self.create_client(SetBool, 'compressor_vib/set_motor')

    def _on_imu(self, raw: bytes, info: dict) -> None:
        """Record this message and take every other one already queued (one executor wake-up
        per burst instead of per message: rclpy's executor costs ~0.1-0.2 ms a wake-up here).
        """
        sub, out = self.imu_sub, self.imu
        while True:
            if self.recording:
                sec, nsec = STAMP.unpack_from(raw, 4)
                out.append(
                    (
                        sec * 1_000_000_000 + nsec,
                        info['source_timestamp'],
                        info['received_timestamp'],
                        time.time_ns(),
                    )
                )
            with sub.handle:
                taken = sub.handle.take_message(sub.msg_type, sub.raw)
            if taken is None:
                return
            raw, info = taken

    def _on_diag(self, msg: DiagnosticArray) -> None:
        if self.recording:
            self.diag.append({kv.key: kv.value for kv in msg.status[0].values})

    def _on_shaft(self, msg: JointState) -> None:
        self.shaft.append((time.time_ns(), msg.velocity[0] / 6.283185307179586, msg.effort[0]))


@dataclass
class Window:
    rate: float
    seconds: float
    received: int
    missing: int
    disorder: int
    lag_ms: np.ndarray  # DDS reception at the subscriber - stamp
    pub_ms: np.ndarray  # DDS source timestamp (the node's publish call) - stamp
    app_ms: np.ndarray  # taken by the Python callback - stamp
    node_cpu: float
    sub_cpu: float
    bag_mb: float
    node_lag_ms: float  # largest real_time_lag_s the node reported (model behind its clock)
    overruns: int  # overruns the node counted during the window

    @property
    def gap_free(self) -> bool:
        return self.missing == 0 and self.disorder == 0

    def lag(self, q: float, which: str = 'lag_ms') -> float:
        v = getattr(self, which)
        return float(np.percentile(v, q)) if v.size else float('nan')


def measure(
    sub: Subscriber, node: NodeProcess, rate: float, seconds: float, warmup: float
) -> Window:
    """Record housing/imu for ``seconds`` after ``warmup``; CPU over the same window."""
    end = time.monotonic() + 10.0
    while not sub.imu and time.monotonic() < end:  # first messages: discovery done
        sub.recording = True
        time.sleep(0.05)
    time.sleep(warmup)
    sub.imu.clear()
    sub.diag.clear()
    bag0 = node.bag_bytes()
    c0, s0, w0 = cpu_seconds(node.proc.pid), os.times(), time.monotonic()
    time.sleep(seconds)
    c1, s1, w1 = cpu_seconds(node.proc.pid), os.times(), time.monotonic()
    sub.recording = False
    rows = np.array(sub.imu, dtype=np.int64).reshape(-1, 4)
    sub.imu.clear()
    diag, sub.diag = sub.diag, []
    overruns = int(diag[-1]['overruns']) - int(diag[0]['overruns']) if len(diag) > 1 else -1
    node_lag = max((float(d['real_time_lag_s']) for d in diag), default=float('nan')) * 1e3
    period = round(1e9 / rate)
    rows = rows[np.argsort(rows[:, 2], kind='stable')]  # in reception order
    d = np.diff(rows[:, 0]) if len(rows) > 1 else np.zeros(0, dtype=np.int64)
    missing = int(np.sum(np.maximum(d // period - 1, 0)[d > period]))
    disorder = int(np.sum(d <= 0) + np.sum((d > 0) & (d % period != 0)))
    wall = w1 - w0
    ms = lambda col: (rows[:, col] - rows[:, 0]) * 1e-6  # noqa: E731
    return Window(
        rate,
        wall,
        len(rows),
        missing,
        disorder,
        ms(2),
        ms(1),
        ms(3),
        100.0 * (c1 - c0) / wall,
        100.0 * (s1.user + s1.system - s0.user - s0.system) / wall,
        (node.bag_bytes() - bag0) / 1e6,
        node_lag,
        overruns,
    )


def wait_shaft(sub: Subscriber, since: int, predicate, timeout: float = 5.0) -> int | None:
    """Receive wall time of the first shaft/state received after ``since``
    satisfying ``predicate``.
    """
    end = time.monotonic() + timeout
    i = 0
    while time.monotonic() < end:
        rows = sub.shaft
        while i < len(rows):
            t, speed, torque = rows[i]
            i += 1
            if t > since and predicate(speed, torque):
                return t
        time.sleep(0.0005)
    return None


def latencies(sub: Subscriber, trials: int) -> dict[str, list[float]]:
    """Command-to-effect latencies [ms] (see the module docstring)."""
    out = {
        'motor/enable false -> torque 0': [],
        'motor/enable true -> torque > 0': [],
        'line/frequency 50 -> torque < 0': [],
        '~/set_motor round trip': [],
    }
    end = time.monotonic() + 10.0
    while (
        sub.motor.get_subscription_count() == 0 or sub.line.get_subscription_count() == 0
    ) and time.monotonic() < end:
        time.sleep(0.05)
    sub.set_motor.wait_for_service(timeout_sec=10.0)
    running = lambda s, tq: s > 57.5 and tq > 0.0  # noqa: E731
    for _ in range(trials):
        if wait_shaft(sub, time.time_ns(), running, 10.0) is None:
            raise RuntimeError('the compressor is not running')
        time.sleep(0.2 + random.random() * 0.1)  # random phase against the node's loop
        t = time.time_ns()
        sub.motor.publish(Bool(data=False))
        hit = wait_shaft(sub, t, lambda s, tq: tq == 0.0)
        out['motor/enable false -> torque 0'].append((hit - t) * 1e-6 if hit else float('nan'))
        t = time.time_ns()  # back on while the shaft still turns fast
        sub.motor.publish(Bool(data=True))
        hit = wait_shaft(sub, t, lambda s, tq: tq > 0.0)
        out['motor/enable true -> torque > 0'].append((hit - t) * 1e-6 if hit else float('nan'))
        if wait_shaft(sub, time.time_ns(), running, 10.0) is None:
            raise RuntimeError('the compressor did not recover')
        time.sleep(0.2 + random.random() * 0.1)
        t = time.time_ns()
        sub.line.publish(Float64(data=50.0))
        hit = wait_shaft(sub, t, lambda s, tq: tq < 0.0)
        out['line/frequency 50 -> torque < 0'].append((hit - t) * 1e-6 if hit else float('nan'))
        sub.line.publish(Float64(data=60.0))
        wait_shaft(sub, time.time_ns(), running, 10.0)
        t = time.monotonic_ns()
        future = sub.set_motor.call_async(SetBool.Request(data=True))
        while not future.done():
            time.sleep(0.0002)
        out['~/set_motor round trip'].append((time.monotonic_ns() - t) * 1e-6)
    return out


def machine() -> str:
    model = next(
        (
            line.split(':', 1)[1].strip()
            for line in subprocess.run(
                ['lscpu'], capture_output=True, text=True
            ).stdout.splitlines()
            if line.startswith('Model name')
        ),
        '?',
    )
    return f'{os.cpu_count()} CPUs (nproc {len(os.sched_getaffinity(0))}), {model}'


def commit() -> str:
    r = subprocess.run(
        ['git', 'rev-parse', '--short', 'HEAD'],
        cwd=NodeProcess.tree,
        capture_output=True,
        text=True,
    )
    dirty = subprocess.run(
        ['git', 'status', '--porcelain', '--untracked-files=no'],
        cwd=NodeProcess.tree,
        capture_output=True,
        text=True,
    ).stdout.strip()
    return r.stdout.strip() + (' (with uncommitted changes)' if dirty else '')


def write_results(text: str, out: Path | None) -> None:
    """Print the results and, with ``--out``, write them (Markdown) there."""
    print(text)
    if out:
        out.write_text(text + '\n', encoding='utf-8')


def fmt_window(w: Window, label: str) -> str:
    return (
        f'| {label} | {w.rate:g} | {w.seconds:.1f} | {w.received} | {w.missing} | {w.disorder} | '
        f'{w.lag(50):.2f} | {w.lag(99):.2f} | {w.lag(100):.2f} | {w.lag(99, "pub_ms"):.2f} | '
        f'{w.lag(99, "app_ms"):.2f} | {w.node_cpu:.1f} | {w.sub_cpu:.1f} | '
        f'{w.bag_mb / w.seconds:.2f} | {w.node_lag_ms:.1f} | {w.overruns} |'
    )


HEAD = (
    '| run | imu_rate [Hz] | window [s] | Imu received | missing | out of order / off grid | '
    'lag p50 [ms] | lag p99 [ms] | lag max [ms] | publish p99 [ms] | taken p99 [ms] | '
    'node CPU [% of a core] | subscriber CPU [%] | bag [MB/s] | node real_time_lag max [ms] | '
    'node overruns |\n|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|'
)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split('\n')[0])
    ap.add_argument('--duration', type=float, default=60.0, help='defaults run [s]')
    ap.add_argument(
        '--sweep-duration', type=float, default=20.0, help='each imu_rate of the sweep [s]'
    )
    ap.add_argument(
        '--rates', default='2000,5000,10000,20000', help='imu_rate sweep [Hz], comma-separated'
    )
    ap.add_argument('--trials', type=int, default=10, help='command-to-effect trials')
    ap.add_argument(
        '--warmup',
        type=float,
        default=3.0,
        help='seconds after the first message before measuring',
    )
    ap.add_argument(
        '--depth',
        type=int,
        default=5,
        help='history depth of the best-effort Imu subscription (5: the sensor-data QoS)',
    )
    ap.add_argument(
        '--param',
        action='append',
        default=[],
        metavar='NAME:=VALUE',
        help='extra node parameter for every run (repeatable), e.g. loop_period:=0.002',
    )
    ap.add_argument(
        '--tree',
        type=Path,
        default=ROOT,
        help='run the node of this source tree (e.g. a worktree of another commit)',
    )
    ap.add_argument('--out', type=Path, help='also write the results (Markdown) to this file')
    args = ap.parse_args(argv)
    rates = [float(r) for r in args.rates.split(',') if r]
    NodeProcess.extra, NodeProcess.tree = tuple(args.param), args.tree.resolve()

    ctx = Context()
    rclpy.init(context=ctx, domain_id=DOMAIN)
    sub = Subscriber(ctx, args.depth)
    ex = SingleThreadedExecutor(context=ctx)
    ex.add_node(sub)
    threading.Thread(target=ex.spin, daemon=True).start()
    started = time.strftime('%Y-%m-%d %H:%M:%S %Z')
    load0 = os.getloadavg()
    lines = []
    try:
        print(f'domain {DOMAIN}; defaults for {args.duration:g} s ...', flush=True)
        node = NodeProcess()
        try:
            node.wait_started()
            main_run = measure(sub, node, 2000.0, args.duration, args.warmup)
            lat = latencies(sub, args.trials) if args.trials else {}
        finally:
            err = node.stop()
        overruns = err.count('behind real time')
        sweep = []
        for rate in rates:
            print(f'imu_rate {rate:g} Hz for {args.sweep_duration:g} s ...', flush=True)
            node = NodeProcess(f'imu_rate:={rate}')
            try:
                node.wait_started()
                sweep.append(measure(sub, node, rate, args.sweep_duration, args.warmup))
            finally:
                node.stop()
    finally:
        ex.shutdown()
        sub.destroy_node()
        ctx.try_shutdown()
    load1 = os.getloadavg()

    ok = [w.rate for w in sweep if w.gap_free and w.lag(99) <= LAG_TARGET_MS]
    lines += [
        f'Run {started}, commit {commit()}, {machine()}; load average (1/5/15 min) '
        f'{load0[0]:.2f}/{load0[1]:.2f}/{load0[2]:.2f} at start, '
        f'{load1[0]:.2f}/{load1[1]:.2f}/{load1[2]:.2f} at the end. Python '
        f'{sys.version.split()[0]}, rclpy (Fast DDS), subscriber in another process: '
        + (
            'sensor-data QoS (best effort, keep last 5)'
            if args.depth == 5
            else f'best effort, keep last {args.depth}'
        )
        + (
            f'; node parameters {", ".join(args.param)} on top of config/node.yaml'
            if args.param
            else '; config/node.yaml'
        )
        + '.',
        '',
        HEAD,
        fmt_window(main_run, f'defaults, {args.duration:g} s'),
        *[fmt_window(w, f'sweep, {args.sweep_duration:g} s') for w in sweep],
        '',
        '| target (defaults) | measured | met |',
        '|---|---|---|',
        f'| node CPU <= {CPU_TARGET:g} % of one core | {main_run.node_cpu:.1f} % | '
        f'{"yes" if main_run.node_cpu <= CPU_TARGET else "**no**"} |',
        f'| publish lag p99 <= {LAG_TARGET_MS:g} ms | {main_run.lag(99):.2f} ms | '
        f'{"yes" if main_run.lag(99) <= LAG_TARGET_MS else "**no**"} |',
        f'| no gaps over {args.duration:g} s | {main_run.missing} missing | '
        f'{"yes" if main_run.gap_free else "**no**"} |',
        f'| highest imu_rate with zero gaps and lag p99 <= {LAG_TARGET_MS:g} ms (goal >= 10 kHz) '
        f'| {max(ok):g} Hz | {"yes" if ok and max(ok) >= 10000 else "**no**"} |'
        if ok
        else f'| highest imu_rate with zero gaps and lag p99 <= {LAG_TARGET_MS:g} ms '
        f'(goal >= 10 kHz) | none | **no** |',
        '',
        f'Node overrun warnings during the defaults run: {overruns}.',
    ]
    if lat:
        lines += [
            '',
            '| command -> effect (defaults) | trials | p50 [ms] | max [ms] |',
            '|---|---|---|---|',
        ]
        for name, values in lat.items():
            v = np.array(values)
            lines.append(
                f'| {name} | {np.sum(np.isfinite(v))}/{len(v)} | {np.nanmedian(v):.2f} | '
                f'{np.nanmax(v):.2f} |'
            )
    write_results('\n'.join(lines), args.out)
    return 0


if __name__ == '__main__':
    sys.exit(main())
