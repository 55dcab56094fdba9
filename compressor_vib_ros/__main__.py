"""``python -m compressor_vib_ros`` runs the ``compressor-vib`` command line."""

from .tools.cli import console

console()
