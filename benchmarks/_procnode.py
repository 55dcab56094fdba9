"""Shared by signals.py, soak.py and load.py: the node as a console process on this run's domain.

Every DDS participant stays on this machine (``ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST``) on
``ROS_DOMAIN_ID`` (a random one in 1..100 unless set). The process and bag helpers are the
package's (``compressor_vib_ros.ros.process``, ``compressor_vib_ros.bag.inspect``).
"""

from __future__ import annotations

import os
import random
import subprocess
from pathlib import Path

from compressor_vib_ros.ros import process

ROOT = Path(__file__).resolve().parents[1]
os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'
os.environ.setdefault('ROS_DOMAIN_ID', str(random.SystemRandom().randint(1, 100)))
DOMAIN = int(os.environ['ROS_DOMAIN_ID'])
IMU_NS = 500_000  # config/node.yaml: imu_rate 2000 Hz


def node_process(*args: str, stdout=subprocess.DEVNULL) -> subprocess.Popen:
    """The node with config/node.yaml and ``args`` on this run's domain."""
    return process.node_process(
        *args, domain=DOMAIN, params_file=ROOT / 'config/node.yaml', cwd=ROOT, stdout=stdout
    )
