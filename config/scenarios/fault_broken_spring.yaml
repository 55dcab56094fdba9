# Fault scenario: a suspension spring breaks (spring 0, stiffness 0).
# Healthy start and steady state, the fault appears at t = 8 s, steady state again to 16 s.
# `compressor-vib faults-report` runs every fault_*.yaml and compares the two steady spectra.
name: fault_broken_spring
description: "a suspension spring breaks (spring 0, stiffness 0), at t = 8 s"
duration: 16.0
events:
  - {at: 0.0, motor: true}
  - {at: 8.0, set: {faults: [{kind: spring, index: 0, factor: 0.0}]}}
