# Fault scenario: the discharge tube rattles against the shell.
# Its clamp has loosened: a 30 um gap to the shell, closed on every revolution by the tube's
# ~50 um steady excursion (one-sided impacts, contact stiffness 2e6 N/m, damping 100 N s/m).
# Healthy start and steady state, the fault appears at t = 8 s, steady state again to 16 s.
# `compressor-vib faults-report` runs every fault_*.yaml and compares the two steady spectra.
name: fault_tube_rattle
description: "the discharge tube rattles against the shell across a 30 um gap, at t = 8 s"
duration: 16.0
events:
  - {at: 0.0, motor: true}
  - {at: 8.0, set: {faults: [{kind: tube_rattle, gap: 3.0e-5, contact_stiffness: 2.0e+6, contact_damping: 100.0}]}}
