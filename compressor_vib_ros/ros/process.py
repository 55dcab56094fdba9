"""``compressor_vib_node`` as a console process, for the tests, benchmarks and soaks that start
it, signal it and measure it: DDS discovery on this machine only, on a given ROS domain, with its
CPU time and memory read from ``/proc``."""
from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

PACKAGE_PARENT = Path(__file__).resolve().parents[2]   # where this copy of the package is imported from
CLK_TCK = os.sysconf('SC_CLK_TCK')


def node_env(domain: int) -> dict[str, str]:
    """This process's environment for a node on ``domain``, discovering on localhost only and
    importing this copy of the package."""
    path = os.pathsep.join(filter(None, [str(PACKAGE_PARENT), os.environ.get('PYTHONPATH')]))
    return os.environ | {'ROS_AUTOMATIC_DISCOVERY_RANGE': 'LOCALHOST', 'ROS_DOMAIN_ID': str(domain),
                         'PYTHONPATH': path}


def node_process(*ros_args: str, domain: int, params_file: Path | None = None, cwd: Path | None = None,
                 stdout=subprocess.PIPE) -> subprocess.Popen:
    """Start ``python -m compressor_vib_ros.ros.node --ros-args [--params-file F] ARGS``
    (text pipes; stderr always piped)."""
    args = ['--params-file', str(params_file), *ros_args] if params_file else list(ros_args)
    return subprocess.Popen([sys.executable, '-m', 'compressor_vib_ros.ros.node', '--ros-args', *args],
                            cwd=cwd, env=node_env(domain), stdout=stdout, stderr=subprocess.PIPE, text=True)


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
