"""``compressor_vib_node``: the virtual compressor as a real-time ROS 2 node.

A thin adapter: parameters -> :class:`~.model.plant.Plant` -> :class:`~.streams.Streams` and
:class:`~..runtime.monitoring.Monitor` -> publishers and the live MCAP bag. A real-time thread
wakes every ``loop_period`` on the steady clock. It keeps the model computed ahead of "now" by two
``loop_period`` to that plus one ``block_period``, in whole internal steps (catch up, never drift),
and publishes every message whose stamp has come due (:mod:`.release`): each sample goes out within
one ``loop_period`` of its instant, stamped ``t0 + n / fs`` from the model's own step counter. What
is computed and not released is provisional: a command takes effect at the first step after its
arrival, the pacer rolling the provisional model back to it at the next wake-up and recomputing the
lead (:mod:`..runtime.pacer`, :mod:`.pipeline`). With ``use_sim_time`` "now" is the ROS clock
(``/clock``); with ``publish_clock`` the node is the clock and runs at ``real_time_factor``.
Callbacks (commands, services, parameters) run on whatever executor spins the node and share one
lock with the real-time thread.

Interfaces (relative names: a namespace gives another virtual compressor):

=========================  =======================  ================================================
``motor/enable``           std_msgs/Bool            subscribed, reliable: motor on/off
``line/frequency``         std_msgs/Float64         subscribed, reliable: supply frequency [Hz]
``~/set_motor``            std_srvs/SetBool         service: motor on/off
``~/reset``                std_srvs/Trigger         service: restart the model from rest (time runs on)
``housing/imu`` ...        see :mod:`.streams`       sensor-data QoS (best effort, keep last 5)
``housing/spectrum``       std_msgs/Float64MultiArray sensor-data QoS, see :mod:`.diagnostics`
``/diagnostics``           diagnostic_msgs/DiagnosticArray reliable
``/clock``                 rosgraph_msgs/Clock      with ``publish_clock``
=========================  =======================  ================================================

Bad input never stops the stream: an invalid line frequency or parameter is rejected with a
throttled warning and counted in ``/diagnostics``; a failing bag (disk full) stops logging with an
ERROR status while publishing goes on.
"""  # noqa: E501

from __future__ import annotations

import difflib
import functools
import math
import signal
import sys
import threading
import time
import traceback
from pathlib import Path

import rclpy
import yaml
from rcl_interfaces.msg import SetParametersResult
from rclpy.clock import Clock, ClockType
from rclpy.executors import ExternalShutdownException
from rclpy.experimental import EventsExecutor
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.serialization import serialize_message
from rclpy.signals import SignalHandlerOptions
from rosgraph_msgs.msg import Clock as ClockMsg
from std_msgs.msg import Bool, Float64
from std_srvs.srv import SetBool, Trigger

from ..bag.writer import QOS_PROFILES, BagWriteError, BagWriter, TopicSpec, message_class
from ..model import params
from ..model.line import line_problem
from ..model.plant import Plant
from ..model.sampling import rate_problem
from ..model.schema import ConfigError, build
from ..runtime.monitoring import Monitor, machine_state
from ..runtime.pacer import ModelClock, Pacer
from ..runtime.timebase import stamp_ns
from . import parameters
from .diagnostics import DiagnosticsStreams
from .interfaces import COMMAND_TOPICS, LINE, MOTOR, float64_data, qos_name
from .parameters import NodeSettings
from .pipeline import ModelPipeline
from .streams import Streams

WARN_THROTTLE_S = 5.0
#: parameters rclpy declares itself, which a params file may set
ROS_OWN_PARAMETERS = ('use_sim_time', 'start_type_description_service')


def rate_problems(internal_rate: float, settings: NodeSettings) -> list[str]:
    """Every output rate that does not divide the model's internal rate."""
    rates = {
        'imu_rate': settings.imu_rate,
        'motion_rate': settings.streams.motion_rate,
        'shaft_rate': settings.streams.shaft_rate,
    }
    problems = (rate_problem(name, internal_rate, rate) for name, rate in rates.items())
    return [p for p in problems if p]


def with_faults(comp: params.Compressor, text: str) -> params.Compressor:
    """``comp`` with the faults of the YAML list ``text`` (validated by the compressor schema)."""
    try:
        faults = yaml.safe_load(text)
    except yaml.YAMLError as exc:
        raise ConfigError([f'faults: malformed YAML: {exc}'], 'node parameters') from None
    if not isinstance(faults, list):
        raise ConfigError(
            [f'faults: expected a YAML list of faults, got {text!r}'], 'node parameters'
        )
    problems: list[str] = []
    built = [build(params.Fault, f, f'faults[{i}]', problems) for i, f in enumerate(faults)]
    if not problems:
        out = params.replace(comp, faults=tuple(built))
        problems = [f'{key}: {msg}' for key, msg in out.check()]
    if problems:
        raise ConfigError(problems, 'node parameters')
    return out


def with_imu_rate(comp: params.Compressor, rate: float) -> params.Compressor:
    """Every accelerometer at the node's ``imu_rate``, which must divide the internal rate."""
    problem = rate_problem('imu_rate', comp.simulation.internal_rate, rate)
    if problem:
        raise ConfigError([problem], 'node parameters')
    return params.replace(
        comp, sensors=tuple(params.replace(s, output_rate=rate) for s in comp.sensors)
    )


def state_decimation(internal_rate: float, settings: NodeSettings) -> int:
    """Steps between recorded structural states: every Imu and every motion sample's step."""
    dec = [round(internal_rate / r) for r in (settings.imu_rate, settings.streams.motion_rate)]
    return math.gcd(*dec)


def _locked(callback):
    """Run an executor callback under the node's lock (the real-time thread holds it per cycle)."""

    @functools.wraps(callback)
    def wrapper(self, *args):
        with self._lock:
            return callback(self, *args)

    return wrapper


def _clock_msg(ns: int) -> ClockMsg:
    msg = ClockMsg()
    msg.clock.sec, msg.clock.nanosec = divmod(ns, 1_000_000_000)
    return msg


class CompressorVibNode(Node):
    """The virtual compressor node; see the module docstring."""

    def __init__(self, **kwargs):
        # the overrides (params files, -p, parameter_overrides) become parameters at once, so
        # that _declare() can read them through the public API and validate them all together
        super().__init__(
            'compressor_vib', automatically_declare_parameters_from_overrides=True, **kwargs
        )
        self.settings = self._declare()
        comp = params.load_compressor(self.settings.compressor_config or None)
        problems = rate_problems(comp.simulation.internal_rate, self.settings)
        if problems:
            raise ConfigError(problems, f'node {self.get_fully_qualified_name()}')
        self.comp = with_faults(with_imu_rate(comp, self.settings.imu_rate), self.settings.faults)
        self.line_frequency = self.settings.line_frequency
        self._steady = Clock(clock_type=ClockType.STEADY_TIME)
        self.t0_ns = self.get_clock().now().nanoseconds  # provisional: _start_clock() sets it
        self.counters = {'rejected_inputs': 0, 'commands': 0}
        self._command_log: list[tuple[int, str, bytes]] = []  # (stamp, topic, CDR), to log
        self._unlogged: list = []  # released batches, to the bag every block_period
        self._logged_ns = 0  # the due stamp [ns] when the bag was last written
        self._last_warn = {}
        self._lock = threading.RLock()  # the real-time thread vs executor callbacks
        self._halt = threading.Event()
        self.failure: BaseException | None = None  # what stopped the real-time thread, if anything
        self._use_sim_time = bool(self.get_parameter('use_sim_time').value)  # read-only here
        self.pacer = Pacer(
            self.settings.pacer, self.comp.simulation.internal_rate
        )  # survives ~/reset
        self._start_pipeline(self.t0_ns)
        self._start_interfaces()
        self.foxglove = self._open_foxglove() if self.settings.foxglove.enabled else None
        self.bag = self._open_bag() if self.settings.bag.enabled else None
        self._staged: tuple[NodeSettings, params.Compressor] | None = None  # validated, to apply
        self.add_pre_set_parameters_callback(self._count_refusal)
        self.add_on_set_parameters_callback(self._validate_parameters)
        self.add_post_set_parameters_callback(self._apply_parameters)
        if self.settings.motor_autostart:
            self.plant.motor_on = True
        self.plant.sim.step(
            0
        )  # loads (or compiles) the integrator's kernels before the clock starts
        self._start_status_timer(self.settings.status_period)
        self._start_clock()
        self._thread = threading.Thread(target=self._run, name='compressor_vib_loop', daemon=True)
        self._thread.start()

    # --- set-up ---------------------------------------------------------------------------------

    def _declare(self) -> NodeSettings:
        """Validate the overrides (params file, ``-p``) with the schema, then declare every
        parameter.

        Left to itself, rclpy checks each override against its descriptor while declaring it and
        raises on the first one out of range, with a traceback; the schema reports every problem
        at once (key, value, unit, range) and takes an int where a double is expected
        (``line_frequency: 60``). Each parameter is then declared with its validated value, so its
        ROS type is the schema's (a double stays a double).
        """
        leaves = parameters.leaves()
        names = {name for name, _ in leaves}
        declared = [n for n in self.list_parameters([], 0).names if n not in ROS_OWN_PARAMETERS]
        overrides = {p.name: p.value for p in self.get_parameters(declared)}
        for name in declared:  # declared again below with descriptors, or ignored
            self.undeclare_parameter(name)
        unknown = sorted(
            n for n in overrides if n not in names and not n.startswith('qos_overrides.')
        )
        if unknown:
            hints = [
                f'{n} (did you mean {close[0]}?)'
                if (close := difflib.get_close_matches(n, names, n=1))
                else n
                for n in unknown
            ]
            self.get_logger().warning(f'ignoring unknown parameter(s): {", ".join(hints)}')
        values = parameters.default_values() | {n: v for n, v in overrides.items() if n in names}
        settings = parameters.from_flat(
            values, f'node {self.get_fully_qualified_name()} parameters'
        )
        flat = parameters.to_flat(settings)
        for name, spec in leaves:
            d = parameters.descriptor(name, spec)
            d.dynamic_typing = (
                True  # the on-set callback checks types with the schema (ints for doubles too)
            )
            self.declare_parameter(name, flat[name], d, ignore_override=True)
        return settings

    def _values(self) -> dict[str, object]:
        return {name: self.get_parameter(name).value for name, _ in parameters.leaves()}

    def _start_pipeline(self, t0: int, emit_initial: bool = True) -> None:
        """(Re)build plant, streams and monitor; the plant's step 0 is stamped ``t0`` [ns].

        ``emit_initial=False``: sample 0 is not published (the previous plant's last sample has
        that instant).
        """
        s = self.settings
        self.plant = Plant(
            self.comp,
            seed=s.seed,
            state_decimation=state_decimation(self.comp.simulation.internal_rate, s),
            emit_initial=emit_initial,
        )
        self.plant.sim.line_frequency = self.line_frequency
        self.pipeline_t0_ns = t0
        self.streams = Streams(self.plant, s.streams, t0)
        self.monitor = Monitor(self.plant, s.monitor)
        self.diagnostics = DiagnosticsStreams(
            self.monitor, t0, name=self.get_fully_qualified_name()
        )
        self.pipe = ModelPipeline(
            self.plant, self.streams, self.monitor, self.diagnostics, t0, self._status
        )
        self.pacer.barrier(self.pipe)  # nothing before the new plant's step 0 is recomputed

    def _start_clock(self) -> None:
        """Model time 0 is now: the stamp origin (ROS clock) and the steady origin, taken together.

        Called once the slow set-up (plant, bag, the kernels' first call) is done: otherwise the
        first wake-up finds the model that far behind and publishes it in one burst (which a
        best-effort keep-last subscriber drops) or, beyond ``max_catch_up``, skips it.
        """
        self.t0_ns = self.pipeline_t0_ns = self.get_clock().now().nanoseconds
        # with use_sim_time the ROS clock reads 0 until the first /clock message
        self._awaiting_clock = self.t0_ns == 0 and self.get_parameter('use_sim_time').value
        self.streams.t0_ns = self.diagnostics.t0_ns = self.pipe.t0_ns = self.t0_ns
        # the steady clock (CLOCK_MONOTONIC, cheaper than rclpy's), at the real-time factor
        self.clock = ModelClock(
            self.settings.real_time_factor if self.settings.publish_clock else 1.0
        )
        self.pacer.rtf = self.clock.rtf

    def _start_interfaces(self) -> None:
        self.pubs, self.full_names = {}, {}
        for topic, msg_type in self.streams.topics() + self.diagnostics.topics():
            self.pubs[topic] = self.create_publisher(
                message_class(msg_type), topic, QOS_PROFILES[qos_name(topic)]
            )
            self.full_names[topic] = self.pubs[topic].topic_name
        for topic, _ in COMMAND_TOPICS:
            self.full_names[topic] = self.resolve_topic_name(topic)
        if self.settings.publish_clock:
            self.pubs['/clock'] = self.create_publisher(
                ClockMsg, '/clock', QOS_PROFILES['reliable']
            )
        reliable = QOS_PROFILES['reliable']
        self.create_subscription(Bool, MOTOR[0], self._on_motor, reliable)
        # raw: the 8-byte value is read from the CDR bytes (float64_data), which are logged as
        # they came; rclpy does not build a message object per value of a 1 kHz stream
        self.create_subscription(Float64, LINE[0], self._on_line, reliable, raw=True)
        self.create_service(SetBool, '~/set_motor', self._srv_set_motor)
        self.create_service(Trigger, '~/reset', self._srv_reset)

    def _open_bag(self) -> BagWriter | None:
        b = self.settings.bag
        name = time.strftime('compressor_vib_%Y%m%d_%H%M%S', time.gmtime())
        topics = [
            TopicSpec(self.full_names[t], ty, qos_name(t))
            for t, ty in self.streams.topics() + self.diagnostics.topics() + COMMAND_TOPICS
        ]
        try:
            return BagWriter(
                Path(b.path) / name,
                topics,
                compression=b.compression,
                flush_period=b.flush_period,
                max_bytes=b.max_bytes,
                max_duration=b.max_duration,
                on_error=self._on_bag_error,
                custom_data={
                    parameters.BAG_SETTINGS_KEY: yaml.safe_dump(parameters.to_flat(self.settings))
                },
            )
        except BagWriteError as exc:
            raise ConfigError([f'bag.path: {exc}'], 'node parameters') from exc

    def _open_foxglove(self):
        """The live Foxglove view of every published and received topic (:mod:`.foxglove_view`)."""
        from .foxglove_view import FoxgloveView

        f = self.settings.foxglove
        topics = [
            (self.full_names[t], ty)
            for t, ty in self.streams.topics() + self.diagnostics.topics() + COMMAND_TOPICS
        ]
        try:
            view = FoxgloveView(f, topics, self.get_fully_qualified_name())
        except OSError as exc:
            raise ConfigError([f'foxglove.host/port: {exc}'], 'node parameters') from exc
        self.get_logger().info(f'Foxglove WebSocket server on ws://{f.host}:{view.port}')
        return view

    # --- the loop -------------------------------------------------------------------------------

    # Model time t [ns since t0] follows the steady clock (times real_time_factor with
    # publish_clock) or, with use_sim_time, the ROS clock; the pacer (runtime/pacer.py) turns it
    # into the due stamp, the lead and the releases. ~/reset starts a new plant whose step 0
    # continues the stamps on the same grid.

    def _clock_ns(self) -> int:
        """Model time [ns since t0] the clock says it is now."""
        if self._use_sim_time:
            return self.get_clock().now().nanoseconds - self.t0_ns
        return self.clock.read()

    def due_ns(self) -> int:
        """The stamp [ns] that is due now: every message stamped up to it goes out at this
        wake-up.
        """
        return self.pacer.due_ns(self.t0_ns + self._clock_ns())

    def stamp_now_ns(self) -> int:
        """Stamp of the model's current state [ns]: where a command takes effect (and is
        logged).
        """
        return stamp_ns(self.pipeline_t0_ns, self.plant.step, self.plant.rate)

    def _run(self) -> None:
        """The real-time thread: every ``loop_period`` (steady clock), one :meth:`_cycle`."""
        period, wake = self.settings.pacer.loop_period, time.monotonic()
        while not self._halt.is_set():
            wake += period
            delay = wake - time.monotonic()
            if delay > 0.0:
                time.sleep(delay)
            else:
                wake = time.monotonic()  # woke late: keep the period from now, do not spiral
            with self._lock:
                if self._halt.is_set() or not self.context.ok():
                    return
                try:
                    self._cycle()
                except Exception as exc:  # noqa: BLE001 - report it, stop streaming, let main() exit 1
                    self._fail(exc)
                    return

    def _fail(self, exc: Exception) -> None:
        if not self.context.ok():
            return  # shut down under our feet: not a failure
        self.failure = exc
        self.get_logger().fatal(f'real-time loop stopped: {exc!r}\n{traceback.format_exc()}')

    def _cycle(self) -> None:
        """Publish what has come due, then top up the model's lead over the clock (and publish
        what that block made due at once: after a start or a stall the lead can be short).
        """
        if self._awaiting_clock:
            if self.get_clock().now().nanoseconds == 0:
                return  # use_sim_time and no /clock yet
            self._start_clock()  # model time 0 = the first /clock time
        due = self.due_ns()
        self.pacer.apply_commands(self.pipe, due)  # before releasing: they may change what is due
        self._publish(self.pacer.release(due, self.pipe), due)
        plan = self.pacer.plan(due, self.stamp_now_ns())
        if plan.skipped:
            self._warn(
                'overrun',
                f'fell {-plan.late_ns * 1e-9:.3f} s behind real time; '
                f'skipping {plan.skipped / self.plant.rate:.3f} s',
            )
        if plan.steps:
            self.pacer.compute(self.pipe, plan.steps)
            self._publish(self.pacer.release(due, self.pipe), due)
        if self.settings.publish_clock:
            self.pubs['/clock'].publish(_clock_msg(due))

    def _publish(self, released, due: int) -> None:
        """Publish released batches (and mirror them to the Foxglove view, logged at ``due``),
        then log them: the bag holds what went out, never a provisional message that a command's
        rollback replaced.
        """
        for batch in released:
            publish = self.pubs[batch.topic].publish
            for payload in batch.payloads:
                publish(payload)
            if self.foxglove is not None:
                self.foxglove.publish(self.full_names[batch.topic], batch.payloads, due)
        if self.bag is not None and released:
            self._unlogged += released
            if due - self._logged_ns >= self.settings.pacer.block_period * 1e9:
                self._log_released()
                self._logged_ns = due

    def _log_released(self) -> None:
        """One block of the bag: the batches released since the last and the commands that took
        effect up to their latest stamp, merged by log time (the bag stays in log-time order).
        Written every ``block_period`` of releases, not at every wake-up: the writer's cost is
        per call as much as per message.
        """
        released, self._unlogged = self._unlogged, []
        last = max(int(b.stamps_ns[-1]) for b in released) if released else -1
        block = [(self.full_names[b.topic], b.stamps_ns.tolist(), b.payloads) for b in released]
        while self._command_log and self._command_log[0][0] <= last:
            stamp, topic, data = self._command_log.pop(0)
            block.append((topic, [stamp], [data]))
        self.bag.write_block(block)

    def lag_s(self) -> float:
        """How far the computed model is behind the due stamp [s]: negative while it runs ahead."""
        return (self.due_ns() - self.stamp_now_ns()) * 1e-9

    def _status(self) -> tuple[dict[str, str], str]:
        """Diagnostics the node adds to the monitor's, and the level (when a message is due)."""
        return self._extra_diagnostics(), self._diagnostic_level()

    def _extra_diagnostics(self) -> dict[str, str]:
        pacer = self.pacer
        extra = {
            'rejected_inputs': str(self.counters['rejected_inputs']),
            'overruns': str(pacer.overruns),
            'skipped_steps': str(pacer.skipped_steps),
            'commands': str(self.counters['commands']),
            'real_time_lag_s': f'{self.lag_s():.6f}',
            'publish_lag_max_s': f'{pacer.take_release_lag() * 1e-9:.6f}',
        }
        if self.bag is not None:
            extra |= {
                'bag_file': str(self.bag.files[-1]) if self.bag.files else '',
                'bag_bytes': str(self.bag.bytes_written),
                'bag_messages_lost': str(self.bag.messages_lost),
            }
            if self.bag.error is not None:
                extra['bag_error'] = str(self.bag.error)
        return extra

    def _diagnostic_level(self) -> str:
        if self.bag is not None and self.bag.error is not None:
            return 'ERROR'
        return 'WARN' if self.pacer.overruns or self.counters['rejected_inputs'] else 'OK'

    @_locked
    def _log_status(self) -> None:
        summary = self.monitor.last_summary  # the period /diagnostics reported last
        nan = float('nan')
        rms = [summary.get(f'rms_{a}_ms2', nan) for a in 'xyz']
        bag = f'{self.bag.bytes_written / 1e6:.1f} MB' if self.bag is not None else 'off'
        self.get_logger().info(
            f'{machine_state(self.plant)} speed {summary.get("speed_hz", nan):6.2f} Hz '
            f'(ripple {summary.get("speed_ripple_hz", nan):.2f}) line {self.line_frequency:g} Hz '
            f'rms [{rms[0]:.3f} {rms[1]:.3f} {rms[2]:.3f}] m/s^2 '
            f'lag {self.lag_s() * 1e3:.1f} ms bag {bag}'
        )

    # --- inputs ---------------------------------------------------------------------------------

    def _warn(self, key: str, text: str) -> None:
        now = time.monotonic()
        if now - self._last_warn.get(key, -math.inf) >= WARN_THROTTLE_S:
            self._last_warn[key] = now
            self.get_logger().warning(text)

    # --- commands: submitted with their arrival, applied by the pacer at that step ------------

    def _submit(self, arrival_ns: int, topic: str, msg, apply) -> None:
        """Hand a command to the pacer (:meth:`Pacer.submit`): at the next wake-up it is applied
        at the step of its arrival and logged at the model time it takes effect.
        """
        with self._lock:
            self.counters['commands'] += 1
            self.pacer.submit(arrival_ns, lambda: (self._log_command(topic, msg), apply()))

    def _log_command(self, topic: str, msg) -> None:
        """Log a command at the model time it takes effect (the pipeline's step while applying):
        into the bag with the release that reaches that stamp, to the Foxglove view at once.
        """
        if self.bag is None and self.foxglove is None:
            return
        data = msg if isinstance(msg, bytes) else serialize_message(msg)
        stamp = self.stamp_now_ns()
        if self.bag is not None:
            self._command_log.append((stamp, self.full_names[topic], data))
        if self.foxglove is not None:
            self.foxglove.publish(self.full_names[topic], [data], stamp)

    def _on_motor(self, msg: Bool) -> None:
        arrival = self.due_ns()  # before waiting for the lock: the instant it arrived
        self._submit(
            arrival, 'motor/enable', msg, lambda: setattr(self.plant, 'motor_on', bool(msg.data))
        )

    def _on_line(self, cdr: bytes) -> None:
        """A ``Float64`` as CDR bytes: a bad value is refused, counted and warned about at once
        (and logged where it arrived).
        """
        arrival, hz = self.due_ns(), float64_data(cdr)
        problem = line_problem(hz)
        if problem:
            with self._lock:
                self.counters['rejected_inputs'] += 1
                self._warn('line', f'line/frequency rejected: {problem}')
        self._submit(
            arrival,
            'line/frequency',
            cdr,
            (lambda: None) if problem else (lambda: self.set_line_frequency(hz)),
        )

    def set_line_frequency(self, hz: float) -> str | None:
        """Apply a line frequency [Hz]; returns the reason when it is refused."""
        problem = line_problem(hz)
        if problem:
            return problem
        self.line_frequency = self.plant.sim.line_frequency = hz
        return None

    def _srv_set_motor(
        self, request: SetBool.Request, response: SetBool.Response
    ) -> SetBool.Response:
        arrival, on = self.due_ns(), bool(request.data)
        self._submit(
            arrival, 'motor/enable', Bool(data=on), lambda: setattr(self.plant, 'motor_on', on)
        )
        response.success, response.message = True, f'motor {"on" if request.data else "off"}'
        return response

    @_locked
    def _srv_reset(self, request: Trigger.Request, response: Trigger.Response) -> Trigger.Response:
        """Restart the model from rest; every stream's stamps continue on their grid, gap-free.

        The old plant runs on to the next step on which every stream has a sample (a few ms at
        most); the new plant's step 0 is that instant, and its sample 0 is not published again.
        """
        self.pacer.apply_commands(self.pipe)  # what arrived before the reset, on the old plant
        sim = self.plant.sim
        grid = math.lcm(
            self.streams.motion_dec,
            self.streams.shaft_dec,
            *(m.decimation for m in self.plant.sensor_models.values()),
        )
        end = -(-sim.state.step // grid) * grid
        if end > sim.state.step:
            self.pacer.compute(self.pipe, end - sim.state.step)
        self.pacer.barrier(self.pipe)  # the old plant's messages, built
        t0 = stamp_ns(self.pipeline_t0_ns, end, self.plant.rate)
        motor = self.plant.motor_on
        self._start_pipeline(t0, emit_initial=end == 0)
        self.plant.motor_on = motor
        response.success = True
        response.message = f'model restarted from rest at t = {(t0 - self.t0_ns) * 1e-9:.6f} s'
        return response

    # --- parameters: counted before rclpy's checks, validated on set, applied after set ---------

    def _check(
        self, changes: list[Parameter]
    ) -> tuple[str | None, NodeSettings | None, params.Compressor]:
        """Why a parameter request is refused (None when it is not), and the settings and
        compressor it would give: the same verdict as rclpy's own checks (declared, read-only,
        ranges: the descriptors come from the same schema) plus the schema's and the faults'.
        """
        declared = {name for name, _ in parameters.leaves()}
        unknown = [
            p.name for p in changes if p.name not in declared and p.name not in ROS_OWN_PARAMETERS
        ]
        if unknown:
            return f'{", ".join(unknown)}: not a parameter of this node', None, self.comp
        # use_sim_time among them: the model's time line follows one clock from start to end
        fixed = [p.name for p in changes if p.name not in parameters.RUNTIME]
        if fixed:
            return f'{", ".join(fixed)}: cannot change while the node runs', None, self.comp
        try:
            settings = parameters.from_flat(self._values() | {p.name: p.value for p in changes})
            comp = (
                with_faults(self.comp, settings.faults)
                if settings.faults != self.settings.faults
                else self.comp
            )
        except ConfigError as exc:
            return '; '.join(exc.problems), None, self.comp
        return None, settings, comp

    @_locked
    def _count_refusal(self, changes: list[Parameter]) -> list[Parameter]:
        """Pre-set callback: every request that will be refused counts once in
        ``rejected_inputs``, including those rclpy refuses before any other callback runs.
        """
        if self._check(changes)[0] is not None:
            self.counters['rejected_inputs'] += 1
        return changes

    @_locked
    def _validate_parameters(self, changes: list[Parameter]) -> SetParametersResult:
        """On-set callback: refuse with the reason, or keep the validated result for post-set."""
        reason, settings, comp = self._check(changes)
        if reason is not None:
            return SetParametersResult(successful=False, reason=reason)
        self._staged = (settings, comp)
        return SetParametersResult(successful=True)

    @_locked
    def _apply_parameters(self, changes: list[Parameter]) -> None:
        """Post-set callback: apply what :meth:`_validate_parameters` accepted."""
        (settings, comp), self._staged = self._staged, None
        self.pacer.apply_commands(self.pipe)  # commands that arrived before, then the change
        self.pacer.barrier(self.pipe)  # which applies where the model is computed, for good
        if comp is not self.comp:
            self.comp = comp
            self.plant.set_compressor(comp)
            self.get_logger().info(f'faults now {settings.faults}')
        # applied whenever it is set: line/frequency may have changed the line since the last set
        if any(p.name == 'line_frequency' for p in changes):
            self.set_line_frequency(float(settings.line_frequency))
        self.settings = settings
        self.monitor.set_periods(
            settings.monitor.spectrum_period, settings.monitor.diagnostics_period
        )
        rtf = settings.real_time_factor if settings.publish_clock else 1.0
        self.clock.set_rate(rtf)
        self.pacer.rtf = rtf
        if settings.status_period != self._status_period:
            if self._status_timer is not None:
                self.destroy_timer(self._status_timer)
            self._start_status_timer(settings.status_period)

    def _start_status_timer(self, period: float) -> None:
        self._status_period = period
        self._status_timer = (
            self.create_timer(period, self._log_status, clock=self._steady) if period else None
        )

    def _on_bag_error(self, err: BagWriteError) -> None:
        self.get_logger().error(f'MCAP logging stopped: {err}; streaming continues')

    def close(self) -> None:
        """Stop the real-time thread, then finish the bag (summary, indexes) -- on every shutdown
        path.
        """
        self._halt.set()
        thread = getattr(self, '_thread', None)  # absent when the constructor failed
        if thread is not None and thread.is_alive() and thread is not threading.current_thread():
            thread.join()
        with self._lock:
            if self.bag is not None:
                if self._unlogged:
                    self._log_released()
                if self._command_log:  # received, applied, and nothing released after them
                    self.bag.write_block(
                        [(topic, [stamp], [data]) for stamp, topic, data in self._command_log]
                    )
                    self._command_log.clear()
                self.bag.close()
            if getattr(self, 'foxglove', None) is not None:
                self.foxglove.close()

    def destroy_node(self) -> None:
        self.close()
        super().destroy_node()


def main(argv: list[str] | None = None) -> int:
    """Console entry point: run until SIGINT/SIGTERM; the bag is always finished.

    Exit codes: 0 after SIGINT/SIGTERM, 2 for a configuration error (every problem listed) or
    ROS arguments rcl cannot parse (a params file that is missing or not YAML), 1 when the
    real-time loop failed (the error is logged; the bag is finished).

    Stopping is cooperative: the handlers only note the signal; the executor loop ends between
    two callbacks and :meth:`CompressorVibNode.close` stops the real-time thread between two
    cycles. rclpy's own handlers are not installed: they shut the context down from another
    thread while a callback may be publishing (RCLError "publisher's context is invalid", exit 1)
    and raise KeyboardInterrupt wherever the main thread happens to be, e.g. inside a bag write.
    """
    try:
        rclpy.init(
            args=argv if argv is not None else sys.argv,
            signal_handler_options=SignalHandlerOptions.NO,
        )
    except Exception as exc:  # noqa: BLE001 - rcl's RCLError, whose class rclpy does not export
        print(f'compressor_vib_node: bad ROS arguments\n  - {exc}', file=sys.stderr)
        return 2
    stop: list[int] = []
    for sig in (signal.SIGINT, signal.SIGTERM):
        signal.signal(sig, lambda signum, _frame: stop.append(signum))
    try:
        node = CompressorVibNode()
    except ConfigError as exc:
        print(f'compressor_vib_node: configuration error\n{exc}', file=sys.stderr)
        rclpy.try_shutdown()
        return 2
    # rclpy's events executor (C++): a command stream of 1 kHz costs about a third of what the
    # SingleThreadedExecutor's wait set per message does (benchmarks/RESULTS_hil.md)
    executor = EventsExecutor()
    executor.add_node(node)
    try:
        while not stop and rclpy.ok() and node.failure is None:
            executor.spin_once(timeout_sec=0.1)  # commands, services, parameters, status
    except ExternalShutdownException:
        pass
    finally:
        node.close()
        if stop:
            node.get_logger().info(f'{signal.Signals(stop[0]).name}: stopped, bag finished')
        executor.shutdown()
        node.destroy_node()
        rclpy.try_shutdown()
    return 1 if node.failure is not None else 0


def console() -> None:
    sys.exit(main())


if __name__ == '__main__':
    console()
