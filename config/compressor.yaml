# Default virtual hermetic compressor (R134a LBP, 2-pole, 60 Hz line, ~6.5 cm3).
# SI units. Frame O_ref: origin at the kit CoM at rest; x = cylinder (piston) axis,
# y = transverse, z = up along the crankshaft (REP 103). Sources: GUIDE.md section 1
# (engineering estimates from a literature search), calibrated against the paper's
# Table 1 / Table 2 as noted per value.
mechanism:
  bore: 0.022                    # 22 mm bore (GUIDE starting set)
  crank_radius: 0.0085           # 8.5 mm -> 17 mm stroke, 6.46 cm3 swept volume
  rod_length: 0.040              # 40 mm, lambda = 0.2125
  clearance_fraction: 0.03       # 3 % of swept volume (typical reed-valve compressor)
  piston_mass: 0.045             # piston + wrist pin
  rod_mass: 0.035
  rod_cm_from_big_end: 0.3333    # CoM at L/3 from the big end
  rod_inertia: 5.0e-6            # about the rod CoM
  crank_pin_mass: 0.015
  counterweight_mass: 0.0346     # balances rotating mass + 40 % of reciprocating mass at 15 mm
  counterweight_radius: 0.015
  counterweight_height: 0.045    # in the crank-pin plane
  rotor_inertia: 3.0e-4          # rotor + shaft polar inertia
  crank_axis: [-0.012, 0.0, 0.0] # shaft 12 mm behind the kit CoM (cylinder side is +x)
  crank_plane_height: 0.045      # cylinder axis 45 mm above the kit CoM
  piston_damping: 1.0            # N s/m, oil-film piston friction
  bearing_friction: 1.0e-4       # N m s, journal bearings
gas:
  suction_pressure: 114800.0     # R134a at -23.3 C evaporating (ASHRAE LBP)
  discharge_pressure: 1469800.0  # R134a at 54.4 C condensing
  polytropic_index: 1.10
motor:
  model: induction               # Kloss curve; 'paper_line' = eq. 16 capped
  poles: 2
  nominal_line_frequency: 60.0
  rated_speed: 58.5              # paper: steady speed 58.5 Hz at 60 Hz line
  rated_torque: 0.30             # steady shaft torque (GUIDE estimate, matches the P-V work)
  torque_cap_ratio: 2.5
  breakdown_torque_ratio: 2.5    # small single-phase induction motors: 2-2.5x; 2.5 admits 1.2x start
  starting_torque_ratio: 1.2     # RSIR / PTC start: 1-1.5x
kit:
  mass: 5.5
  inertia: [[0.0130, 0.0, 0.0], [0.0, 0.0115, 0.0], [0.0, 0.0, 0.0095]]
  cm: [0.0, 0.0, 0.0]
housing:
  mass: 3.0
  inertia: [[0.022, 0.0, 0.0], [0.0, 0.028, 0.0], [0.0, 0.0, 0.023]]
  cm: [0.0, 0.0, -0.015]
springs:
  - {position: [0.052, 0.065, -0.050], axial_stiffness: 3500.0, lateral_stiffness: 2800.0, loss_factor: 0.03, reference_frequency: 10.0}
  - {position: [-0.052, 0.065, -0.050], axial_stiffness: 3500.0, lateral_stiffness: 2800.0, loss_factor: 0.03, reference_frequency: 10.0}
  - {position: [-0.052, -0.065, -0.050], axial_stiffness: 3500.0, lateral_stiffness: 2800.0, loss_factor: 0.03, reference_frequency: 10.0}
  - {position: [0.052, -0.065, -0.050], axial_stiffness: 3500.0, lateral_stiffness: 2800.0, loss_factor: 0.03, reference_frequency: 10.0}
tubes:
  - {position: [0.03, -0.06, 0.02], axial_stiffness: 1000.0, lateral_stiffness: 1000.0, loss_factor: 0.02, reference_frequency: 10.0}
feet:
  - {position: [0.075, 0.055, -0.110], axial_stiffness: 60000.0, lateral_stiffness: 30000.0, loss_factor: 0.15, reference_frequency: 50.0}
  - {position: [-0.075, 0.055, -0.110], axial_stiffness: 60000.0, lateral_stiffness: 30000.0, loss_factor: 0.15, reference_frequency: 50.0}
  - {position: [-0.075, -0.055, -0.110], axial_stiffness: 60000.0, lateral_stiffness: 30000.0, loss_factor: 0.15, reference_frequency: 50.0}
  - {position: [0.075, -0.055, -0.110], axial_stiffness: 60000.0, lateral_stiffness: 30000.0, loss_factor: 0.15, reference_frequency: 50.0}
sensors:
  - {name: housing_top, position: [0.0, 0.0, 0.095], rpy: [0.0, 0.0, 0.0], output_rate: 2000.0}
simulation:
  internal_rate: 20000.0
  line_frequency: 60.0
