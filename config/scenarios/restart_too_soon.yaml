# Start-up physics: the scenario switches on the circuit (pressure equalisation, 20 s time
# constant) and the overload protector; run, stop at 6 s, restart at 8 s against an unequalised
# pressure difference -> stall, the protector trips after 8 s locked; restart after equalisation
# at 120 s -> runs.
name: restart_too_soon
description: "stop, restart 2 s later (stalls, trips), restart after equalisation (runs)"
duration: 130.0
events:
  - {at: 0.0, set: {circuit.enabled: true, circuit.equalisation_time: 20.0, protector.enabled: true}}
  - {at: 0.0, motor: true}
  - {at: 6.0, motor: false}
  - {at: 8.0, motor: true}
  - {at: 30.0, motor: false}
  - {at: 120.0, motor: true}
