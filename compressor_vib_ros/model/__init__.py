"""The compressor's physics: plain numpy/scipy/numba, no ROS imports.

Data flows one way: :mod:`params` -> :mod:`suspension` / :mod:`kinematics` / :mod:`gas_cycle` /
:mod:`motor` / :mod:`shaft` -> :mod:`harmonic` (frequency domain) or :mod:`integrator` (time
domain) -> :mod:`sensor` -> :mod:`spectrum` (spectra, orders, RMS of the sensor samples).
"""
