"""compressor_vib_ros: a physics-based virtual hermetic refrigeration compressor."""
