# Start-up physics (needs circuit.enabled and protector.enabled, e.g. config/compressor_startup.yaml):
# run, stop at 6 s, restart at 8 s against an unequalised pressure difference -> stall, the
# overload protector trips; restart again after equalisation at 120 s -> runs.
name: restart_too_soon
description: "stop, restart 2 s later (stalls, trips), restart after equalisation (runs)"
duration: 130.0
events:
  - {at: 0.0, motor: true}
  - {at: 6.0, motor: false}
  - {at: 8.0, motor: true}
  - {at: 30.0, motor: false}
  - {at: 120.0, motor: true}
