"""Shared by signals.py, soak.py and load.py: console nodes as subprocesses, /proc figures, bags.

Every DDS participant stays on this machine (``ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST``) on
``ROS_DOMAIN_ID`` (a random one in 1..100 unless set).
"""
from __future__ import annotations

import os
import random
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'
os.environ.setdefault('ROS_DOMAIN_ID', str(random.SystemRandom().randint(1, 100)))
DOMAIN = int(os.environ['ROS_DOMAIN_ID'])
CLK_TCK = os.sysconf('SC_CLK_TCK')
IMU_NS = 500_000   # config/node.yaml: imu_rate 2000 Hz


def node_process(*args: str, stdout=subprocess.DEVNULL) -> subprocess.Popen:
    env = os.environ | {'PYTHONPATH': os.pathsep.join(filter(None, [str(ROOT), os.environ.get('PYTHONPATH')]))}
    return subprocess.Popen([sys.executable, '-m', 'compressor_vib_ros.ros.node', '--ros-args',
                             '--params-file', str(ROOT / 'config/node.yaml'), *args],
                            cwd=ROOT, env=env, stdout=stdout, stderr=subprocess.PIPE, text=True)


def rss_mb(pid: int) -> float:
    for line in Path(f'/proc/{pid}/status').read_text().splitlines():
        if line.startswith('VmRSS:'):
            return int(line.split()[1]) / 1024
    return float('nan')


def cpu_s(pid: int) -> float:
    """User + system CPU seconds of a process (its threads included)."""
    fields = Path(f'/proc/{pid}/stat').read_text().rsplit(')', 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / CLK_TCK


def mcap_files(root: Path) -> list[Path]:
    def order(p: Path):
        tail = p.stem.rsplit('_', 1)[-1]
        return (str(p.parent), int(tail) if tail.isdigit() else -1, p.name)
    return sorted(root.rglob('*.mcap'), key=order)   # rotated files: _0, _1, ... _10 in that order


def bag_stamps(files: list[Path], topic_suffix: str = 'housing/imu') -> tuple[list[int], list[int]]:
    """(log times of ``topic`` over every file in order, messages per file); log time = stamp."""
    from mcap.reader import make_reader
    stamps, per_file = [], []
    for path in files:
        n = 0
        with path.open('rb') as f:
            for _, channel, message in make_reader(f).iter_messages(log_time_order=False):
                if channel.topic.endswith(topic_suffix):
                    stamps.append(message.log_time)
                    n += 1
        per_file.append(n)
    return stamps, per_file


def finished(path: Path) -> bool:
    from mcap.reader import make_reader
    try:
        with path.open('rb') as f:
            return make_reader(f).get_summary() is not None
    except Exception:  # noqa: BLE001 - any failure to read the summary: not finished
        return False


def gaps(stamps: list[int], step: int = IMU_NS) -> dict[str, int]:
    """Counts of gaps, duplicates and reversals in a stamp sequence."""
    import numpy as np
    d = np.diff(np.asarray(stamps, dtype=np.int64))
    return {'gaps': int(np.sum(d > step)), 'duplicates': int(np.sum(d == 0)), 'reversals': int(np.sum(d < 0)),
            'irregular': int(np.sum((d > 0) & (d != step)))}
