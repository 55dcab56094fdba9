# Fault scenario: the counterweight loses 30 % of its mass.
# Healthy start and steady state, the fault appears at t = 8 s, steady state again to 16 s.
# `compressor-vib faults-report` runs every fault_*.yaml and compares the two steady spectra.
name: fault_unbalance
description: "the counterweight loses 30 % of its mass, at t = 8 s"
duration: 16.0
events:
  - {at: 0.0, motor: true}
  - {at: 8.0, set: {faults: [{kind: unbalance, counterweight_error: -0.3}]}}
