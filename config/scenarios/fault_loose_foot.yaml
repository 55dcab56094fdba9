# Fault scenario: a housing foot works loose (foot 1, 30 % of its stiffness).
# Healthy start and steady state, the fault appears at t = 8 s, steady state again to 16 s.
# `compressor-vib faults-report` runs every fault_*.yaml and compares the two steady spectra.
name: fault_loose_foot
description: "a housing foot works loose (foot 1, 30 % of its stiffness), at t = 8 s"
duration: 16.0
events:
  - {at: 0.0, motor: true}
  - {at: 8.0, set: {faults: [{kind: foot, index: 1, factor: 0.3}]}}
