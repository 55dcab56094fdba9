"""Reliability (issue 6): fuzzed inputs, hostile scenario files, the bag under signals, kills and a
full disk, an unwritable bag path.

The helpers and the DDS isolation (LOCALHOST discovery, a random domain) are ``helpers``'. No
assertion depends on timing or throughput: the machine may be loaded; waits are generous and the
figures (how many sequences, inputs) are printed (``pytest -s``). The long versions live in
``benchmarks/`` (signals.py: 20x each signal, soak.py, load.py) and README "Reliability".
"""

from __future__ import annotations

import contextlib
import dataclasses
import math
import random
import shutil
import signal
import subprocess
import tempfile
import time
from pathlib import Path

import numpy as np
import pytest
from helpers import (
    DOMAIN,
    ROOT,
    Harness,
    Spinner,
    assert_finished,
    gap_free,
    logging_node,  # noqa: F401
    mcap_files,
    node_process,
    ns,
    read_bag,
    run_cli,
    wait_for,
)

hypothesis = pytest.importorskip('hypothesis')
import rclpy  # noqa: E402
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus  # noqa: E402
from hypothesis import HealthCheck, given, settings  # noqa: E402
from hypothesis import strategies as st  # noqa: E402
from rclpy.context import Context  # noqa: E402
from rclpy.node import Node  # noqa: E402
from rclpy.qos import QoSProfile, ReliabilityPolicy  # noqa: E402
from rclpy.serialization import deserialize_message  # noqa: E402
from sensor_msgs.msg import Imu, JointState  # noqa: E402
from std_msgs.msg import Bool, Float64  # noqa: E402
from std_srvs.srv import SetBool, Trigger  # noqa: E402

from compressor_vib_ros.bag.writer import QOS_PROFILES  # noqa: E402
from compressor_vib_ros.model.line import LINE_RANGE  # noqa: E402
from compressor_vib_ros.ros import process  # noqa: E402
from compressor_vib_ros.tools import cli  # noqa: E402

SENSOR = QoSProfile(depth=100, reliability=ReliabilityPolicy.BEST_EFFORT)
#: the node's command subscriptions are reliable, keep last 10: a burst longer than that may
#: overwrite commands the node has not taken yet, so the fuzzer waits after each burst
BURST = 8


# --- (a) fuzzing the running node ----------------------------------------------------------------

NASTY_HZ = [
    math.nan,
    -math.nan,
    math.inf,
    -math.inf,
    0.0,
    -0.0,
    -50.0,
    -1e-300,
    1e12,
    5e-324,
    2.2e-308,
    0.999999,
    1.0,
    400.0,
    400.000001,
    50.0,
    60.0,
    1e308,
    12.5,
    399.9,
]


def line_valid(hz: float) -> bool:
    lo, hi = LINE_RANGE
    return math.isfinite(hz) and lo <= hz <= hi


hz_values = st.one_of(
    st.sampled_from(NASTY_HZ),
    st.floats(allow_nan=True, allow_infinity=True),
    st.floats(min_value=1.0, max_value=400.0),
)
param_values = st.one_of(
    hz_values,
    st.integers(-(10**6), 10**6),
    st.booleans(),
    st.text(max_size=8),
    st.none(),
    st.lists(st.floats(0, 1), max_size=3),
    st.just(b'\xff'.decode('latin-1')),
)
param_names = st.sampled_from(
    [
        'line_frequency',
        'spectrum_period',
        'diagnostics_period',
        'real_time_factor',
        'status_period',
        'imu_rate',
        'bag.enabled',
        'seed',
        'use_sim_time',
        'no_such_parameter',
        'spectrum.window',
    ]
)
actions = st.one_of(
    st.tuples(st.just('motor'), st.booleans()),
    st.tuples(st.just('line'), hz_values),
    st.tuples(st.just('jump'), st.integers(1, 6)),  # 50 <-> 60 Hz, n times
    st.tuples(st.just('ramp'), hz_values, hz_values, st.integers(2, 8)),  # n steps from a to b
    st.tuples(st.just('param'), param_names, param_values),
    st.tuples(st.just('set_motor'), st.booleans()),
    st.tuples(st.just('reset')),
)


def state_finite(state) -> bool:
    for f in dataclasses.fields(state):
        if not np.all(np.isfinite(np.asarray(getattr(state, f.name)))):
            return False
    return True


class Fuzzer:
    """Applies action sequences to the harness and keeps the books."""

    def __init__(self, h: Harness):
        self.h, self.p, self.node = h, h.probe, h.node
        self.sequences = self.inputs = self.invalid = self.topic_msgs = 0
        self.expected_commands = self.node.counters['commands']
        self.expected_rejected = self.node.counters['rejected_inputs']
        self.pending = 0

    def _topic(self, pub, msg) -> None:
        pub.publish(msg)
        self.expected_commands += 1
        self.topic_msgs += 1
        self.pending += 1
        if self.pending >= BURST:
            self.drain()
        else:
            time.sleep(0.001)  # up to 1 kHz

    def drain(self) -> None:
        """Wait until the node has taken every command published so far."""
        wait_for(
            lambda: self.node.counters['commands'] >= self.expected_commands,
            30.0,
            f'the node to take {self.expected_commands} commands (has '
            f'{self.node.counters["commands"]})',
        )
        self.pending = 0

    def line(self, hz: float) -> None:
        self.inputs += 1
        if not line_valid(hz):
            self.invalid += 1
            self.expected_rejected += 1
        self._topic(self.p.line, Float64(data=float(hz)))

    def apply(self, action) -> None:
        kind = action[0]
        if kind == 'motor':
            self.inputs += 1
            self._topic(self.p.motor, Bool(data=action[1]))
        elif kind == 'line':
            self.line(action[1])
        elif kind == 'jump':
            for i in range(action[1]):
                self.line(50.0 if i % 2 else 60.0)
        elif kind == 'ramp':
            a, b, n = action[1:]
            with np.errstate(all='ignore'):
                for hz in np.linspace(a, b, n):
                    self.line(float(hz))
        elif kind == 'param':
            name, value = action[1:]
            if name == 'status_period' and isinstance(value, float) and 0 < value < 1:
                value = 3600.0  # no log flood
            self.drain()
            self.inputs += 1
            result = self._set_remote(name, value)
            if result is None:
                return  # not representable as a ROS parameter: not sent
            if not result.successful:
                self.invalid += 1
                self.expected_rejected += 1
        elif kind == 'set_motor':
            self.inputs += 1
            self.drain()
            assert self.p.call(self.p.set_motor, SetBool.Request(data=action[1])).success
            self.expected_commands += 1
        elif kind == 'reset':
            self.inputs += 1
            self.drain()
            assert self.p.call(self.p.reset, Trigger.Request()).success

    def _set_remote(self, name, value):
        from rclpy.parameter import Parameter

        try:
            msg = Parameter(name, value=value).to_parameter_msg()
        except (TypeError, ValueError, AssertionError):
            self.inputs -= 1
            return None
        from rcl_interfaces.srv import SetParameters

        return self.p.call(self.p.set_params, SetParameters.Request(parameters=[msg])).results[0]


def test_fuzz_commands_parameters_and_services(tmp_path):
    """Random interleavings; after each sequence: alive, finite state, every rejection counted;
    at the end: the bag's Imu stamps are gap-free across everything (resets included).
    """
    ctx = Context()
    rclpy.init(context=ctx, domain_id=DOMAIN)
    h = Harness(ctx, tmp_path, {'loop_period': 0.005})
    try:
        wait_for(lambda: len(h.probe.shaft) > 10, 30.0, 'the first shaft/state messages')
        fz = Fuzzer(h)

        @settings(
            max_examples=25,
            deadline=None,
            database=None,
            derandomize=False,
            suppress_health_check=list(HealthCheck),
        )
        @given(st.lists(actions, min_size=1, max_size=12))
        def sequence(seq):
            fz.sequences += 1
            for action in seq:
                fz.apply(action)
            fz.drain()
            node = fz.node
            step = node.plant.sim.state.step
            assert all(s.thread.is_alive() for s in h.spinners), 'an executor thread died'
            assert state_finite(node.plant.sim.state), node.plant.sim.state
            assert node.counters['rejected_inputs'] == fz.expected_rejected, (
                node.counters,
                fz.expected_rejected,
            )
            assert node.counters['commands'] == fz.expected_commands
            wait_for(
                lambda: (
                    node.plant.sim.state.step > step
                    or node.plant is not None
                    and node.plant.sim.state.step > step
                ),
                30.0,
                'the model to keep stepping',
            )
            assert (
                math.isfinite(node.line_frequency)
                and LINE_RANGE[0] <= node.line_frequency <= LINE_RANGE[1]
            )

        sequence()
        print(
            f'\nfuzz: {fz.sequences} sequences, {fz.inputs} inputs ({fz.topic_msgs} topic '
            f'messages, {fz.invalid} invalid), rejected_inputs = '
            f'{h.node.counters["rejected_inputs"]}, overruns = {h.node.pacer.overruns}'
        )
        assert fz.sequences >= 10
        bag_dir = tmp_path
        t0 = h.node.t0_ns
    finally:
        h.stop()
        ctx.try_shutdown()
    files = mcap_files(bag_dir)
    assert len(files) == 1
    assert_finished(files[0])
    stamps = [ns(m.header.stamp) for _, m in read_bag(files[0].parent)['/housing/imu']]
    assert stamps[0] == t0 and gap_free(stamps), 'Imu stamps in the bag have a gap'


# --- (b) hostile scenario files ------------------------------------------------------------------


def _bomb(levels: int = 9) -> str:
    lines = ['a0: &a0 [lol, lol, lol, lol, lol, lol, lol, lol, lol]']
    for i in range(1, levels):
        lines.append(f'a{i}: &a{i} [' + ', '.join([f'*a{i - 1}'] * 9) + ']')
    return (
        '\n'.join(lines)
        + f'\nname: bomb\nduration: 1.0\nevents:\n  - {{at: 0.0, set: {{x: *a{levels - 1}}}}}\n'
    )


SCENARIOS = {
    'truncated': (ROOT / 'config/scenarios/restart_too_soon.yaml').read_bytes()[:-170],
    'truncated-mid-flow': b'name: x\nduration: 1.0\nevents:\n  - {at: 0.0, motor: tr',
    'wrong-types': b'name: 5\nduration: long\nevents: 7\n',
    'wrong-event-types': (
        b'name: x\nduration: 1.0\nevents:\n  - {at: soon, motor: maybe}\n  - [1, 2]\n'
    ),
    'unknown-keys': (
        b'name: x\nduration: 1.0\nfoo: 1\nevents:\n  - {at: 0.0, motor: true, colour: red}\n'
    ),
    'non-utf8': b'name: \xff\xfe\x00x\nduration: 1.0\n',
    'empty': b'',
    'not-a-mapping': b'- 1\n- 2\n',
    'nan-duration': b'name: x\nduration: .nan\nevents: []\n',
    'huge-duration': b'name: x\nduration: 1e300\nevents: []\n',
    'alias-bomb': _bomb().encode(),
    'recursive-alias': b'name: x\nduration: 1.0\nevents: &e\n  - {at: 0.0, set: {a: *e}}\n',
    'deep-nesting': b'name: x\nduration: 1.0\nevents: ' + b'[' * 5000 + b']' * 5000 + b'\n',
    'huge-file': b'name: x\nduration: 1.0\nevents:\n' + b'  - {at: 0.5, motor: true}\n' * 400_000,
}


@pytest.mark.parametrize('case', sorted(SCENARIOS))
def test_hostile_scenario_file_exits_2_with_a_clear_error(tmp_path, capsys, case):
    path = tmp_path / 'scenario.yaml'
    path.write_bytes(SCENARIOS[case])
    start = time.monotonic()
    code = cli.main(
        [
            'simulate',
            '--scenario',
            str(path),
            '--out',
            str(tmp_path / 'out.mcap'),
            '--duration',
            '0.05',
            '--quiet',
        ]
    )
    err = capsys.readouterr().err
    assert code == 2, (code, err)
    assert err.startswith('error: ') and str(path) in err and 'Traceback' not in err, err
    assert len(err) < 5000, f'{len(err)}-character message'
    assert time.monotonic() - start < 60.0
    assert not (tmp_path / 'out.mcap').exists()


def test_hostile_scenario_file_in_a_console_process(tmp_path):
    """The same through the console script: exit 2, one clear message, no traceback."""
    path = tmp_path / 'bomb.yaml'
    path.write_text(_bomb(), encoding='utf-8')
    proc = run_cli(
        'simulate', '--scenario', str(path), '--out', str(tmp_path / 'o.mcap'), '--quiet'
    )
    assert (
        proc.returncode == 2
        and 'Traceback' not in proc.stderr
        and proc.stderr.startswith('error: ')
    ), proc.stderr


# --- the console node under signals, kills, a full disk -----------------------------------------


def _run_and_signal(tmp_path: Path, sig: int, after_s: float, *extra: str) -> tuple[int, str]:
    proc = logging_node(tmp_path, *extra)
    return process.signal_after_first_bag(proc, tmp_path, sig, after_s)


@pytest.mark.parametrize('sig', [signal.SIGINT, signal.SIGTERM] * 3, ids=['SIGINT', 'SIGTERM'] * 3)
def test_signal_mid_write_leaves_a_finished_valid_bag(tmp_path, sig):
    after = random.uniform(1.5, 3.0)
    code, err = _run_and_signal(tmp_path, sig, after)
    assert code == 0 and 'Traceback' not in err, (after, err)
    files = mcap_files(tmp_path)
    assert len(files) == 1
    assert_finished(files[0])
    stamps = [ns(m.header.stamp) for _, m in read_bag(files[0].parent)['/housing/imu']]
    assert stamps and gap_free(stamps), after


def stream_imu_stamps(path: Path) -> list[int]:
    """Imu stamps of a possibly truncated MCAP file, read front to back until it ends."""
    from mcap.exceptions import McapError
    from mcap.records import Channel, Message
    from mcap.stream_reader import StreamReader

    stamps, imu = [], set()
    with path.open('rb') as f:
        try:
            for rec in StreamReader(f).records:
                if isinstance(rec, Channel) and rec.topic.endswith('housing/imu'):
                    imu.add(rec.id)
                elif isinstance(rec, Message) and rec.channel_id in imu:
                    stamps.append(ns(deserialize_message(rec.data, Imu).header.stamp))
        except (McapError, EOFError, ValueError, OSError):
            pass  # the torn end
    return stamps


@pytest.fixture(scope='module')
def _hearing():
    """A context of this process with a node hearing shaft/state, housing/imu and /diagnostics,
    one for the module: it is destroyed once, at the module's end. Destroying it right after a
    test had SIGKILLed the node it heard crashed the test process in rclpy's ``destroy_node``
    (segfault; clean-clone CI runs in two sessions, the second with the spin thread already
    joined, ``helpers.Spinner``): at the module's end other tests have run since the kill.
    """
    ctx = Context()
    rclpy.init(context=ctx, domain_id=DOMAIN)
    node = Node('reliability_listener', context=ctx)
    node.shaft, node.imu, node.diags = [], [0], []
    node.create_subscription(
        JointState, 'shaft/state', lambda m: node.shaft.append(ns(m.header.stamp)), SENSOR
    )
    node.create_subscription(
        Imu, 'housing/imu', lambda m: node.imu.__setitem__(0, node.imu[0] + 1), SENSOR
    )
    node.create_subscription(
        DiagnosticArray,
        '/diagnostics',
        lambda m: node.diags.append(
            (m.status[0].level, {kv.key: kv.value for kv in m.status[0].values})
        ),
        QOS_PROFILES['reliable'],
    )
    spinner = Spinner(ctx, node)
    yield node
    spinner.stop()
    node.destroy_node()
    ctx.try_shutdown()


@pytest.fixture
def listener(_hearing):
    """The module's listening node with what it heard so far forgotten."""
    _hearing.shaft.clear()
    _hearing.imu[0] = 0
    _hearing.diags.clear()
    return _hearing


def test_sigkill_loses_at_most_the_flush_period(tmp_path, listener):
    flush = 0.5
    proc = logging_node(tmp_path, '-p', f'bag.flush_period:={flush}')
    try:
        wait_for(lambda: mcap_files(tmp_path) or proc.poll() is not None, 60.0, 'the bag file')
        wait_for(
            lambda: len(listener.shaft) > 250 or proc.poll() is not None,
            60.0,
            '1 s of shaft/state',
        )
        time.sleep(random.uniform(0.5, 1.5))
        last = listener.shaft[-1]  # published, so handed to the bag before this instant
        proc.kill()
        proc.communicate(timeout=30)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.communicate()
    files = mcap_files(tmp_path)
    assert len(files) == 1
    stamps = stream_imu_stamps(files[0])
    assert stamps and gap_free(stamps)
    # the write that publishes a sample 'flush' after a chunk began flushes it; allow one loop more
    lost_s = (last - stamps[-1]) * 1e-9
    print(
        f'\nSIGKILL: last published stamp - last stamp on disk = {lost_s:.3f} s (flush_period '
        f'{flush} s)'
    )
    assert stamps[-1] >= last - int((flush + 0.05) * 1e9), lost_s


def test_unwritable_bag_path_exits_2_at_start_up(tmp_path):
    blocker = tmp_path / 'a_file'
    blocker.write_text('not a directory')
    for path in (blocker / 'bags', Path('/proc/compressor_vib_bags')):
        proc = node_process(
            '--params-file', str(ROOT / 'config/node.yaml'), '-p', f'bag.path:={path}'
        )
        _, err = proc.communicate(timeout=120)
        assert proc.returncode == 2, err
        assert 'configuration error' in err and 'bag.path' in err and 'Traceback' not in err, err


@contextlib.contextmanager
def _tmpfs(size: str):
    """A tmpfs of ``size`` mounted on a fresh directory (the test is skipped where mounting is
    not allowed); unmounted and removed afterwards.
    """
    mnt = Path(tempfile.mkdtemp(prefix='cv_tmpfs_'))
    try:
        done = subprocess.run(
            ['mount', '-t', 'tmpfs', '-o', f'size={size}', 'tmpfs', str(mnt)],
            capture_output=True,
            text=True,
            timeout=30,
        )
    except (OSError, subprocess.SubprocessError):
        done = None
    if done is None or done.returncode != 0:
        mnt.rmdir()
        pytest.skip(
            'cannot mount a tmpfs here (needs root / CAP_SYS_ADMIN): disk-full case not run'
        )
    try:
        yield mnt
    finally:
        subprocess.run(['umount', str(mnt)], capture_output=True, timeout=30)
        shutil.rmtree(mnt, ignore_errors=True)


def test_disk_full_stops_logging_with_an_error_and_streaming_goes_on(listener):
    with _tmpfs('2m') as mnt:
        proc = logging_node(
            mnt,
            '-p',
            'bag.compression:=none',
            '-p',
            'bag.flush_period:=0.2',
            '-p',
            'diagnostics_period:=0.5',
        )
        try:
            diag = wait_for(
                lambda: (
                    proc.poll() is not None
                    or next(
                        (
                            d
                            for lvl, d in listener.diags
                            if 'bag_error' in d and lvl == DiagnosticStatus.ERROR
                        ),
                        None,
                    )
                ),
                120.0,
                'diagnostics ERROR with bag_error',
            )
            assert proc.poll() is None, proc.communicate()
            assert 'No space left' in diag['bag_error'] or 'ENOSPC' in diag['bag_error'], diag
            count = listener.imu[0]
            wait_for(lambda: listener.imu[0] > count + 200, 60.0, 'Imu after the disk filled')
            proc.send_signal(signal.SIGINT)
            _, err = proc.communicate(timeout=60)
        finally:
            if proc.poll() is None:
                proc.kill()
                proc.communicate()
        assert proc.returncode == 0 and 'Traceback' not in err, err
        assert 'MCAP logging stopped' in err
        files = mcap_files(mnt)
        assert files
        stamps = stream_imu_stamps(files[0])
        assert stamps and gap_free(stamps)
        print(
            f'\ndisk full: {len(stamps)} Imu samples ({len(stamps) * 0.5e-3:.1f} s) on a 2 MB '
            f'tmpfs, {files[0].stat().st_size} B file, diag: {diag["bag_error"][:120]}'
        )


def test_simulate_onto_a_full_disk_exits_1_with_a_clear_error_and_a_readable_file():
    """The offline writer (a child process) hits ENOSPC: one 'error:' line naming it, exit 1, no
    traceback, and the file keeps every complete chunk (gap-free Imu up to where it ends).
    """
    with _tmpfs('1m') as mnt:
        out = mnt / 'run.mcap'
        proc = run_cli('simulate', '--scenario', 'paper', '--out', str(out), '--quiet')
        assert (
            proc.returncode == 1
            and proc.stderr.startswith('error: ')
            and 'Traceback' not in proc.stderr
        ), proc.stderr
        assert 'No space left' in proc.stderr and 'messages lost' in proc.stderr, proc.stderr
        stamps = stream_imu_stamps(out)
        assert stamps and gap_free(stamps)
        print(
            f'\nsimulate, disk full: {len(stamps)} Imu samples kept in {out.stat().st_size} B; '
            f'{proc.stderr.strip()}'
        )
