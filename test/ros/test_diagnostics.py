"""ros/diagnostics.py: the spectrum payload, whose CDR prefix is kept per layout, decodes as
each spectrum's message, spectrum after spectrum and across layouts.
"""

from __future__ import annotations

import numpy as np
from rclpy.serialization import deserialize_message
from std_msgs.msg import Float64MultiArray

from compressor_vib_ros.model.params import SpectrumSettings
from compressor_vib_ros.model.spectrum import SpectrumAnalyzer
from compressor_vib_ros.ros.diagnostics import spectrum_message, spectrum_payload


def test_every_spectrum_payload_decodes_as_its_message():
    rng = np.random.default_rng(0)
    layouts = [SpectrumSettings(length=256), SpectrumSettings(length=512, scaling='asd')]
    for settings in layouts + layouts:  # the second round uses the prefixes kept
        analyzer = SpectrumAnalyzer(settings, 2000.0)
        for _ in range(2):
            analyzer.push(rng.standard_normal((settings.span, 3)))
            spec = analyzer.compute()
            payload, message = spectrum_payload(spec), spectrum_message(spec)
            assert deserialize_message(payload, Float64MultiArray) == message
            assert payload.endswith(np.asarray(message.data, '<f8').tobytes())
