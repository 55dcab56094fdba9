# Fault scenario: the discharge tube touches the shell.
# Healthy start and steady state, the fault appears at t = 8 s, steady state again to 16 s.
# `compressor-vib faults-report` runs every fault_*.yaml and compares the two steady spectra.
name: fault_tube_contact
description: "the discharge tube touches the shell, at t = 8 s"
duration: 16.0
events:
  - {at: 0.0, motor: true}
  - {at: 8.0, set: {faults: [{kind: tube_contact, stiffness: 200000.0}]}}
