r"""CPU of ``compressor_vib_node`` with the Foxglove view off, on without a client, and on with a
client subscribed to every channel (issue 12, item 1).

Each case starts the console node (``config/node.yaml``: 2 kHz Imu, MCAP on, bag in a temp dir)
as a subprocess, waits ``--warmup`` s, then measures its CPU (utime + stime, % of one core) over
``--duration`` s. The client is a ``websockets`` client in this process speaking the Foxglove
protocol (subprotocol ``foxglove.sdk.v1``): it subscribes to every advertised channel and
counts the message-data frames and bytes it receives. The cases run ``--rounds`` times in turn,
so a change in the machine's load hits each of them alike::

    ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST PYTHONPATH=. python benchmarks/bench_foxglove.py \
        [--duration 30] [--rounds 2] [--imu-decimation 1]
"""

from __future__ import annotations

import argparse
import asyncio
import json
import socket
import statistics
import tempfile
import threading
import time
from pathlib import Path

from _procnode import cpu_s, node_process
from websockets.asyncio.client import connect


def free_port() -> int:
    with socket.socket() as s:
        s.bind(('127.0.0.1', 0))
        return s.getsockname()[1]


class Client(threading.Thread):
    """A Foxglove WebSocket client subscribed to every channel, counting what it receives."""

    def __init__(self, port: int):
        super().__init__(daemon=True)
        self.port, self.frames, self.bytes, self.stop = port, 0, 0, threading.Event()
        self.subscribed = threading.Event()

    def run(self) -> None:
        asyncio.run(self._session())

    async def _session(self) -> None:
        async with connect(
            f'ws://127.0.0.1:{self.port}', subprotocols=['foxglove.sdk.v1'], max_size=None
        ) as ws:
            channels = []
            while not self.stop.is_set():
                try:
                    frame = await asyncio.wait_for(ws.recv(), 0.5)
                except TimeoutError:
                    if channels and not self.subscribed.is_set():
                        await ws.send(
                            json.dumps(
                                {
                                    'op': 'subscribe',
                                    'subscriptions': [
                                        {'id': i + 1, 'channelId': c}
                                        for i, c in enumerate(channels)
                                    ],
                                }
                            )
                        )
                        self.subscribed.set()
                    continue
                if isinstance(frame, str):
                    msg = json.loads(frame)
                    if msg['op'] == 'advertise':
                        channels += [c['id'] for c in msg['channels']]
                elif frame[0] == 1:
                    self.frames += 1
                    self.bytes += len(frame)


def run_case(case: str, duration: float, warmup: float, decimation: int) -> dict:
    """One node run; its CPU % of one core, and what the client received."""
    with tempfile.TemporaryDirectory() as tmp:
        port = free_port()
        params = ['-p', f'bag.path:={tmp}', '-p', 'status_period:=0.0']
        if case != 'off':
            params += [
                '-p',
                'foxglove.enabled:=true',
                '-p',
                f'foxglove.port:={port}',
                '-p',
                f'foxglove.imu_decimation:={decimation}',
            ]
        proc = node_process(*params)
        client = None
        try:
            deadline = time.monotonic() + 60
            while not list(Path(tmp).glob('*/*.mcap')) and time.monotonic() < deadline:
                time.sleep(0.1)
            if case == 'client':
                client = Client(port)
                client.start()
                if not client.subscribed.wait(30):
                    raise RuntimeError('the client did not subscribe')
            time.sleep(warmup)
            frames0 = client.frames if client else 0
            c0, t0 = cpu_s(proc.pid), time.monotonic()
            time.sleep(duration)
            c1, t1 = cpu_s(proc.pid), time.monotonic()
            frames = (client.frames - frames0) if client else 0
            mb = client.bytes / 1e6 if client else 0.0
        finally:
            if client:
                client.stop.set()
                client.join(5)
            proc.terminate()
            proc.communicate(timeout=30)
    return {'cpu': 100 * (c1 - c0) / (t1 - t0), 'frames_per_s': frames / (t1 - t0), 'mb': mb}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument('--duration', type=float, default=30.0)
    ap.add_argument('--warmup', type=float, default=5.0)
    ap.add_argument('--rounds', type=int, default=2)
    ap.add_argument('--imu-decimation', type=int, default=1)
    args = ap.parse_args()
    results: dict[str, list[dict]] = {'off': [], 'on': [], 'client': []}
    for _ in range(args.rounds):
        for case in results:
            results[case].append(run_case(case, args.duration, args.warmup, args.imu_decimation))
    print(
        f'node CPU, {args.rounds} rounds x {args.duration:g} s each (after {args.warmup:g} s), '
        f'foxglove.imu_decimation {args.imu_decimation}'
    )
    print(
        '| Foxglove view | node CPU % of one core (each round) | median | client frames/s |\n'
        '|---|---|---:|---:|'
    )
    labels = {
        'off': 'off',
        'on': 'on, no client',
        'client': 'on, one client subscribed to every channel',
    }
    for case, runs in results.items():
        cpus = [r['cpu'] for r in runs]
        frames = statistics.median(r['frames_per_s'] for r in runs)
        print(
            f'| {labels[case]} | {", ".join(f"{c:.1f}" for c in cpus)} | '
            f'{statistics.median(cpus):.1f} | {frames:.0f} |'
        )


if __name__ == '__main__':
    main()
