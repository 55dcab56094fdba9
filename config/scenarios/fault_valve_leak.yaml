# Fault scenario: the discharge valve leaks (100 ms time constant).
# Healthy start and steady state, the fault appears at t = 8 s, steady state again to 16 s.
# `compressor-vib faults-report` runs every fault_*.yaml and compares the two steady spectra.
name: fault_valve_leak
description: "the discharge valve leaks (100 ms time constant), at t = 8 s"
duration: 16.0
events:
  - {at: 0.0, motor: true}
  - {at: 8.0, set: {faults: [{kind: valve_leak, valve: discharge, leak_time: 0.1}]}}
