# Fault scenario: a worn main bearing (wear, oil starvation): friction triples and the journal
# knocks in its enlarged clearance, a random radial force of 20 N RMS at the rated speed.
# Healthy start and steady state, the fault appears at t = 8 s, steady state again to 16 s.
# `compressor-vib faults-report` runs every fault_*.yaml and compares the two steady spectra.
name: fault_worn_bearing
description: "bearing friction triples and the journal knocks (20 N RMS), at t = 8 s"
duration: 16.0
events:
  - {at: 0.0, motor: true}
  - {at: 8.0, set: {faults: [{kind: bearing, factor: 3.0, noise_force: 20.0}]}}
