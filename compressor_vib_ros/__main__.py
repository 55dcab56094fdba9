"""``python -m compressor_vib_ros`` runs the ``compressor-vib`` command line."""

from .cli import console

console()
