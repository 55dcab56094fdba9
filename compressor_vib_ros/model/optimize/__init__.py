"""Suspension-geometry optimisation (paper section 6): new spring layouts with a quieter housing.

The paper varies "each spring's length" and "the angular position of each spring, constrained
to [-45 deg, 45 deg]" with a genetic algorithm and reports a 36 % lower RMS of the housing
vibration. This package does the same with :func:`scipy.optimize.differential_evolution` on the
frequency-domain model (eq. 17), under the constraints a designer would insist on. No ROS.

* :mod:`.spring` -- the helical spring: rates from wire, coil and pitch, calibrated on the
  baseline springs;
* :mod:`.settings` -- what is varied, minimised and required, and how the search runs;
* :mod:`.design` -- the design vector and the suspension geometry and statics it makes;
* :mod:`.constraints` -- statics, travel, ground force, the frequency-margin rule;
* :mod:`.kernel` -- the compiled eq. 17 solves of a batch of designs;
* :mod:`.problem` -- designs -> objective, constraints, scores, the written compressor;
* :mod:`.search` -- differential evolution over batched generations, polish, the result.

Reports, figures and the time-domain check of a result are output tools
(``compressor_vib_ros.tools.optimize_report``, ``compressor_vib_ros.tools.optimize_check``).
"""

from .constraints import active_limits, baseline_band_modes
from .problem import G0, PENALTY, Evaluation, SuspensionProblem
from .search import BatchMap, Result, optimize, polish
from .settings import SEARCH_FIELDS, VARIABLE_KINDS, Settings
from .spring import SpringModel

__all__ = [
    'G0',
    'PENALTY',
    'SEARCH_FIELDS',
    'VARIABLE_KINDS',
    'BatchMap',
    'Evaluation',
    'Result',
    'Settings',
    'SpringModel',
    'SuspensionProblem',
    'active_limits',
    'baseline_band_modes',
    'optimize',
    'polish',
]
