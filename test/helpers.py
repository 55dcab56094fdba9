"""Shared by the tests that run the node: DDS isolation, a probe node, the in-process harness,
the console process, and bag checks.

Every DDS participant stays on this machine (``ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST``) on a
domain picked at random per session, so parallel sessions do not hear each other.
"""

from __future__ import annotations

import contextlib
import gc
import math
import os
import random
import subprocess
import sys
import threading
import time
from pathlib import Path

import numpy as np
import pytest

os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'
DOMAIN = random.SystemRandom().randint(1, 100)
os.environ['ROS_DOMAIN_ID'] = str(DOMAIN)  # the console processes inherit it

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue  # noqa: E402
from mcap.reader import make_reader  # noqa: E402
from rcl_interfaces.srv import GetParameters, SetParameters  # noqa: E402
from rclpy.context import Context  # noqa: E402
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor  # noqa: E402
from rclpy.node import Node  # noqa: E402
from rclpy.parameter import Parameter  # noqa: E402
from rclpy.qos import QoSProfile, ReliabilityPolicy  # noqa: E402
from rclpy.serialization import serialize_message  # noqa: E402
from rosbags.highlevel import AnyReader  # noqa: E402
from sensor_msgs.msg import Imu, JointState  # noqa: E402
from std_msgs.msg import Bool, Float64, Float64MultiArray, MultiArrayDimension  # noqa: E402
from std_srvs.srv import SetBool, Trigger  # noqa: E402

from compressor_vib_ros.bag.inspect import mcap_files  # noqa: E402, F401
from compressor_vib_ros.bag.writer import QOS_PROFILES, TopicSpec  # noqa: E402
from compressor_vib_ros.ros import process  # noqa: E402
from compressor_vib_ros.ros.node import CompressorVibNode  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
IMU_RATE = 2000.0
IMU_NS = 500_000  # 1 / IMU_RATE
SHAFT_RATE = 250.0
SPECTRUM = {
    'spectrum.length': 2048,
    'spectrum.averages': 2,
}  # one spectrum spans 3072 samples = 1.54 s
BIG_QUEUE = QoSProfile(
    depth=5000, reliability=ReliabilityPolicy.BEST_EFFORT
)  # sensor data, no drops here


def ns(stamp) -> int:
    return stamp.sec * 1_000_000_000 + stamp.nanosec


def wait_for(predicate, timeout: float, what: str, poll: float = 0.02):
    """Poll ``predicate`` until it returns something truthy; fail after ``timeout`` seconds."""
    end = time.monotonic() + timeout
    while True:
        value = predicate()
        if value:
            return value
        if time.monotonic() > end:
            pytest.fail(f'timed out after {timeout} s waiting for {what}')
        time.sleep(poll)


class Probe(Node):
    """What a user of the node has: subscribers, command publishers, service clients."""

    def __init__(self, context: Context, target: str):
        super().__init__('probe', context=context)
        self.imu: list[tuple[int, int]] = []  # (receive wall ns, stamp ns)
        self.shaft: list[tuple[int, float]] = []  # (stamp ns, speed Hz)
        self.spectra: list[tuple[int, Float64MultiArray]] = []  # (receive wall ns, message)
        self.diagnostics: list[
            tuple[int, int, dict[str, str]]
        ] = []  # (receive wall ns, level, values)
        self.create_subscription(JointState, 'shaft/state', self._on_shaft, BIG_QUEUE)
        self.create_subscription(
            Float64MultiArray, 'housing/spectrum', self._on_spectrum, BIG_QUEUE
        )
        self.create_subscription(
            DiagnosticArray, '/diagnostics', self._on_diag, QOS_PROFILES['reliable']
        )
        self.motor = self.create_publisher(Bool, 'motor/enable', QOS_PROFILES['reliable'])
        self.line = self.create_publisher(Float64, 'line/frequency', QOS_PROFILES['reliable'])
        self.set_motor = self.create_client(SetBool, f'{target}/set_motor')
        self.reset = self.create_client(Trigger, f'{target}/reset')
        self.set_params = self.create_client(SetParameters, f'{target}/set_parameters')
        self.get_params = self.create_client(GetParameters, f'{target}/get_parameters')

    @contextlib.contextmanager
    def imu_listening(self):
        """Subscribe to housing/imu for the duration (2 kHz of Python callbacks in the test
        process would otherwise compete with the node for the GIL in every test).
        """
        sub = self.create_subscription(Imu, 'housing/imu', self._on_imu, BIG_QUEUE)
        try:
            start = len(self.imu)
            wait_for(lambda: len(self.imu) > start + 10, 15.0, 'housing/imu')
            yield
        finally:
            self.destroy_subscription(sub)

    def _on_imu(self, msg: Imu) -> None:
        self.imu.append((time.time_ns(), ns(msg.header.stamp)))

    def _on_shaft(self, msg: JointState) -> None:
        self.shaft.append((ns(msg.header.stamp), msg.velocity[0] / (2 * math.pi)))

    def _on_spectrum(self, msg: Float64MultiArray) -> None:
        self.spectra.append((time.time_ns(), msg))

    def _on_diag(self, msg: DiagnosticArray) -> None:
        status = msg.status[0]
        self.diagnostics.append(
            (time.time_ns(), status.level, {kv.key: kv.value for kv in status.values})
        )

    # --- helpers used by the tests ---------------------------------------------------------

    def call(self, client, request, timeout: float = 20.0):
        assert client.wait_for_service(timeout_sec=timeout), f'{client.srv_name} not available'
        future = client.call_async(request)
        wait_for(future.done, timeout, f'response of {client.srv_name}')
        return future.result()

    def set_remote(self, name: str, value):
        req = SetParameters.Request(parameters=[Parameter(name, value=value).to_parameter_msg()])
        return self.call(self.set_params, req).results[0]

    def get_remote(self, name: str):
        return self.call(self.get_params, GetParameters.Request(names=[name])).values[0]

    def speed(self, since_ns: int = 0, span_s: float = 0.1) -> float | None:
        """Mean shaft speed [Hz] over the last ``span_s`` of stamps (0.1 s: ~6 revolutions)."""
        rows = [r for r in self.shaft[-int(span_s * SHAFT_RATE) :] if r[0] >= since_ns]
        return (
            float(np.mean([v for _, v in rows])) if len(rows) >= int(span_s * SHAFT_RATE) else None
        )

    def last_stamp(self) -> int:
        return self.shaft[-1][0] if self.shaft else 0

    def latest_diag(self, after_ns: int = 0) -> dict[str, str] | None:
        rows = [d for t, _, d in self.diagnostics if t > after_ns]
        return rows[-1] if rows else None

    def spectrum_peak(self, after_ns: int) -> float | None:
        """Frequency [Hz] of the largest bin (x + y + z, above 5 Hz) of the first spectrum
        received after ``after_ns`` (wall).
        """
        msgs = [m for t, m in self.spectra if t > after_ns]
        return dominant_frequency(msgs[0]) if msgs else None


def spectrum_rows(msg: Float64MultiArray) -> np.ndarray:
    """The spectrum's (rows x bins) array, shaped from its layout alone (monitor.py)."""
    rows, bins = msg.layout.dim[0].size, msg.layout.dim[1].size
    assert msg.layout.dim[0].label.startswith('rows: frequency_hz, x, y, z')
    assert msg.layout.dim[0].stride == rows * bins and msg.layout.dim[1].stride == bins
    return np.asarray(msg.data).reshape(rows, bins)


def dominant_frequency(msg: Float64MultiArray) -> float:
    a = spectrum_rows(msg)
    freq, power = a[0], a[1:].sum(axis=0)
    power[freq < 5.0] = 0.0
    return float(freq[np.argmax(power)])


class Spinner:
    """An executor spinning ``nodes`` in a daemon thread until :meth:`stop`.

    The thread checks a flag between ``spin_once`` calls; :meth:`stop` sets it, joins the thread
    and only then shuts the executor down. ``Executor.shutdown`` from another thread while
    ``spin`` runs destroys the guard condition under it (ros2/rclpy#968, open): seen here as
    "'NoneType' object has no attribute 'handle'" in an executor thread at a fixture's teardown.
    """

    def __init__(self, context: Context, *nodes: Node):
        self.executor = SingleThreadedExecutor(context=context)
        for n in nodes:
            self.executor.add_node(n)
        self._stop = threading.Event()
        self.thread = threading.Thread(target=self._spin, daemon=True)
        self.thread.start()

    def _spin(self) -> None:
        try:
            while not self._stop.is_set() and self.executor.context.ok():
                self.executor.spin_once(timeout_sec=0.05)
        except ExternalShutdownException:
            pass  # the context was shut down: nothing left to spin

    def stop(self) -> None:
        self._stop.set()
        self.thread.join(timeout=10.0)
        assert not self.thread.is_alive(), 'the executor thread did not stop within 10 s'
        self.executor.shutdown()


class Harness:
    """The node and the probe, each spun by its own executor thread.

    The objects the test process holds when it starts (~300 000 after test/bag and test/model)
    are frozen (``gc.freeze``) until :meth:`stop`: the probe's messages (2 000 Imu a second) drive
    the collector, and a full collection of those objects held the GIL for 213 ms (traced),
    putting the node that long behind the clock. A console node's process does not collect at
    all at defaults (one gen-0 collection in 60 s, measured); this is the test process's cost.
    """

    def __init__(self, context: Context, bag_dir: Path, overrides: dict):
        params = (
            {
                'bag.path': str(bag_dir),
                'motor_autostart': True,
                'status_period': 0.0,
                'spectrum_period': 0.25,
                'diagnostics_period': 0.25,
            }
            | SPECTRUM
            | overrides
        )
        self.node = CompressorVibNode(
            context=context, parameter_overrides=[Parameter(k, value=v) for k, v in params.items()]
        )
        self.probe = Probe(context, self.node.get_fully_qualified_name())
        gc.collect()
        gc.freeze()
        self.spinners = [Spinner(context, n) for n in (self.node, self.probe)]
        self.stopped = False

    def stop(self) -> None:
        if self.stopped:
            return
        self.stopped = True
        for spinner in self.spinners:
            spinner.stop()
        self.node.close()
        self.node.destroy_node()
        self.probe.destroy_node()
        gc.unfreeze()


def gap_free(stamps) -> bool:
    d = np.diff(np.asarray(stamps, dtype=np.int64))
    return d.size > 0 and bool(np.all(d == IMU_NS))


def read_bag(path: Path) -> dict[str, list]:
    out: dict[str, list] = {}
    with AnyReader([path]) as reader:
        for conn, t, raw in reader.messages():
            out.setdefault(conn.topic, []).append((t, reader.deserialize(raw, conn.msgtype)))
    return out


def assert_finished(path: Path) -> None:
    with path.open('rb') as f:
        assert make_reader(f).get_summary() is not None, f'{path} has no summary'


@contextlib.contextmanager
def spinning(context: Context, *nodes: Node):
    spinner = Spinner(context, *nodes)
    try:
        yield
    finally:
        spinner.stop()
        for n in nodes:
            if isinstance(n, CompressorVibNode):
                n.close()
            n.destroy_node()


def node_process(*args: str) -> subprocess.Popen:
    """The console node with ``--ros-args ARGS`` on this session's domain (text pipes)."""
    return process.node_process(*args, domain=DOMAIN, cwd=ROOT)


def logging_node(bag_dir: Path, *args: str) -> subprocess.Popen:
    """The console node with ``config/node.yaml``, its bag under ``bag_dir``, no status line and
    the further ROS arguments ``args``, on this session's domain (text pipes).
    """
    return node_process(
        '--params-file',
        str(ROOT / 'config/node.yaml'),
        '-p',
        f'bag.path:={bag_dir}',
        '-p',
        'status_period:=0.0',
        *args,
    )


def cli_command(*args: str) -> list[str]:
    """The command line ``compressor-vib ARGS`` as this interpreter runs it (``-m``)."""
    return [sys.executable, '-m', 'compressor_vib_ros', *args]


def run_cli(*args: str, timeout: float = 300) -> subprocess.CompletedProcess:
    """Run ``compressor-vib ARGS`` in a process from the repository root, this tree first on
    the path, and wait for it (text output captured).
    """
    return subprocess.run(
        cli_command(*args),
        env=os.environ | {'PYTHONPATH': str(ROOT)},
        cwd=ROOT,
        capture_output=True,
        text=True,
        timeout=timeout,
    )


# --- bag test data (test_mcap_log, test_bag_process) --------------------------------------------

TOPICS = [
    TopicSpec('/imu/housing', 'sensor_msgs/msg/Imu', 'sensor_data'),
    TopicSpec('/joint_states', 'sensor_msgs/msg/JointState', 'sensor_data'),
    TopicSpec('/spectrum', 'std_msgs/msg/Float64MultiArray', 'sensor_data'),
    TopicSpec('/diagnostics', 'diagnostic_msgs/msg/DiagnosticArray', 'reliable'),
    TopicSpec('/motor/enabled', 'std_msgs/msg/Bool', 'reliable_transient_local'),
    TopicSpec('/shaft/speed', 'std_msgs/msg/Float64', 'sensor_data'),
]
T0 = 1_700_000_000 * 10**9  # log times start here (ns)


def stamped(msg, t):
    msg.header.stamp.sec, msg.header.stamp.nanosec = divmod(t - T0 + 10**9 * 5, 10**9)
    return msg


def scenario(seconds: float, imu_hz: int = 2000):
    """(topic, message, log time, publish time) in global log-time order; values follow n."""
    items = []
    for n in range(int(seconds * imu_hz)):
        t = T0 + n * (10**9 // imu_hz)
        m = stamped(Imu(), t)
        m.header.frame_id = 'housing_top'
        m.linear_acceleration.x, m.linear_acceleration.y, m.linear_acceleration.z = (
            n * 1e-3,
            -n * 2e-3,
            9.81,
        )
        m.angular_velocity.z = n * 1e-6
        m.orientation_covariance[0] = -1.0
        items.append(('/imu/housing', m, t, t + 1000))
        if n % 20 == 0:
            js = stamped(JointState(), t)
            # effort filled: Fast-CDR pads an empty trailing float64[] with 4 bytes, which
            # rosbags 0.11 rejects as a size mismatch (mcap_ros2 and rclpy accept it)
            js.name, js.position, js.velocity, js.effort = (
                ['crank'],
                [n * 0.01],
                [367.0 + n],
                [0.3],
            )
            items.append(('/joint_states', js, t, t))
            items.append(('/shaft/speed', serialize_message(Float64(data=n * 0.5)), t, t))
        if n % 200 == 0:
            spec = Float64MultiArray(data=[float(n + k) for k in range(64)])
            spec.layout.dim = [MultiArrayDimension(label='frequency_bin_1Hz', size=64, stride=64)]
            items.append(('/spectrum', spec, t, t))
        if n % 1000 == 0:
            d = stamped(DiagnosticArray(), t)
            d.status = [
                DiagnosticStatus(
                    level=DiagnosticStatus.WARN,
                    name='compressor',
                    message=f'n={n}',
                    values=[KeyValue(key='n', value=str(n))],
                )
            ]
            items.append(('/diagnostics', d, t, t))
            items.append(('/motor/enabled', Bool(data=n % 2000 == 0), t, t))
    return items
