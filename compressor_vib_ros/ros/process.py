"""``compressor_vib_node`` as a console process, for the tests, benchmarks and soaks that start
it, signal it and measure it: DDS discovery on this machine only, on a given ROS domain, with its
CPU time and memory read from ``/proc``.
"""

from __future__ import annotations

import os
import subprocess
import sys
import time
from pathlib import Path

from ..bag.inspect import mcap_files

PACKAGE_PARENT = (
    Path(__file__).resolve().parents[2]
)  # where this copy of the package is imported from
CLK_TCK = os.sysconf('SC_CLK_TCK')


def node_env(domain: int) -> dict[str, str]:
    """This process's environment for a node on ``domain``, discovering on localhost only and
    importing this copy of the package.
    """
    path = os.pathsep.join(filter(None, [str(PACKAGE_PARENT), os.environ.get('PYTHONPATH')]))
    return os.environ | {
        'ROS_AUTOMATIC_DISCOVERY_RANGE': 'LOCALHOST',
        'ROS_DOMAIN_ID': str(domain),
        'PYTHONPATH': path,
    }


def node_process(
    *ros_args: str,
    domain: int,
    params_file: Path | None = None,
    cwd: Path | None = None,
    stdout=subprocess.PIPE,
) -> subprocess.Popen:
    """Start ``python -m compressor_vib_ros.ros.node --ros-args [--params-file F] ARGS``
    (text pipes; stderr always piped).
    """
    args = ['--params-file', str(params_file), *ros_args] if params_file else list(ros_args)
    return subprocess.Popen(
        [sys.executable, '-m', 'compressor_vib_ros.ros.node', '--ros-args', *args],
        cwd=cwd,
        env=node_env(domain),
        stdout=stdout,
        stderr=subprocess.PIPE,
        text=True,
    )


def rss_mb(pid: int) -> float:
    """Resident memory of a process [MiB] (NaN when /proc does not say)."""
    for line in Path(f'/proc/{pid}/status').read_text().splitlines():
        if line.startswith('VmRSS:'):
            return int(line.split()[1]) / 1024
    return float('nan')


def cpu_s(pid: int) -> float:
    """User + system CPU seconds of a process (its threads included)."""
    fields = Path(f'/proc/{pid}/stat').read_text().rsplit(')', 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / CLK_TCK


def signal_after_first_bag(
    proc: subprocess.Popen,
    bag_dir: Path,
    sig: int,
    after_s: float,
    start_timeout: float = 60.0,
    stop_timeout: float = 60.0,
) -> tuple[int, str]:
    """Wait until the node has created its first bag file under ``bag_dir``, let it run
    ``after_s`` [s] more, send ``sig``: its (exit code, stderr). Kills it if it does not stop
    within ``stop_timeout``; raises when it exits early or makes no bag in ``start_timeout``.
    """
    deadline = time.monotonic() + start_timeout
    try:
        while not mcap_files(bag_dir) and proc.poll() is None:
            if time.monotonic() > deadline:
                raise TimeoutError(f'no bag file under {bag_dir} after {start_timeout:g} s')
            time.sleep(0.05)
        if proc.poll() is not None:
            raise RuntimeError(
                f'the node exited early ({proc.returncode}): {proc.communicate()[1][-2000:]}'
            )
        time.sleep(after_s)
        proc.send_signal(sig)
        _, err = proc.communicate(timeout=stop_timeout)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.communicate()
    return proc.returncode, err
