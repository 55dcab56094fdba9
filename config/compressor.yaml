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
  bearing_friction: 2.0e-5       # N m s, viscous (hydrodynamic) part of the journal-bearing friction
  boundary_friction: 0.05        # N m, dry (mixed-lubrication) part: with the viscous part ~0.06 N m
                                 # at speed (GUIDE ~1e-4 N m s x 367 rad/s = 0.04); stops a rocking shaft
  boundary_speed: 1.0            # rad/s over which the dry friction builds up
  main_bearing_height: 0.020     # main journal bearing centre on the crank axis, between crank plane and rotor
  bearing_noise_force: 0.0       # N RMS at rated speed: a worn bearing's knocking (fault 'bearing', noise_force)
gas:
  suction_pressure: 114800.0     # R134a at -23.3 C evaporating (ASHRAE LBP)
  discharge_pressure: 1469800.0  # R134a at 54.4 C condensing
  polytropic_index: 1.10
motor:
  model: induction               # Kloss curve; 'paper_line' = eq. 16 capped
  poles: 2
  nominal_line_frequency: 60.0
  rated_speed: 58.5              # paper: steady speed 58.5 Hz at 60 Hz line
  rated_torque: 0.325            # steady shaft torque: the model's own load at 58.5 Hz (P-V work 0.246
                                 # + friction); GUIDE estimate 0.30
  torque_cap_ratio: 2.5
  breakdown_torque_ratio: 2.5    # small single-phase induction motors: 2-2.5x; 2.5 admits 1.2x start
  starting_torque_ratio: 1.2     # RSIR / PTC start: 1-1.5x
# --- Structure. No paper publishes these: values are the GUIDE.md starting set, then fitted by
# scripts/calibrate.py (bounded least squares, plausible ranges listed there) so that the
# rigid-base modes reproduce Table 1 and the housing top-centre amplitudes at the running speed
# reproduce Table 2 (analytic columns). Agreement with those columns is therefore by
# calibration; the experimental columns are the independent comparison.
# --- Structure. No paper publishes these: values are the GUIDE.md starting set, then fitted by
# scripts/calibrate.py (bounded least squares within the plausible ranges listed there, with
# every coupled mode kept >= 10 % away from the running speed) so that the rigid-base modes
# reproduce Table 1 and the housing top-centre amplitudes at the running speed reproduce
# Table 2 (analytic columns). Agreement with those columns is by calibration; the experimental
# columns are the independent comparison.
kit:
  mass: 5.5                      # block + stator + rotor + mechanism (GUIDE)
  # fitted; GUIDE start 0.0130/0.0115/0.0095 kg m^2. Ixx > Iyy puts "longitudinal rotation"
  # (rx) below "transverse rotation" (ry) as in Table 1. Radii of gyration 49/42/37 mm.
  inertia: [[0.01334, 0.0, 0.0], [0.0, 0.00976, 0.0], [0.0, 0.0, 0.00770]]
  cm: [0.0, 0.0, 0.0]            # O_ref is the kit CoM by definition
housing:
  mass: 3.0                      # shell + base plate + oil (GUIDE)
  inertia: [[0.022, 0.0, 0.0], [0.0, 0.028, 0.0], [0.0, 0.0, 0.023]]
  # fitted lateral offset of the shell CoM (terminal box, base-plate brackets): the realistic
  # asymmetry that couples rocking into the vertical response (GUIDE.md section 1)
  cm: [-0.0076, 0.0043, -0.015]
# Four vertical coil springs kit -> housing. Fitted 3163 N/m axial, 2484 N/m lateral (GUIDE start
# 3500/2800); rectangle 91 x 109 mm, 60.8 mm below the kit CoM, its centre offset (+5.0, +1.2) mm
# from the kit CoM (the kit CoM is off the spring pattern's centre).
springs:
  - {position: [0.0504, 0.0556, -0.0608], axial_stiffness: 3163.0, lateral_stiffness: 2484.0, loss_factor: 0.03, reference_frequency: 10.0}
  - {position: [-0.0405, 0.0556, -0.0608], axial_stiffness: 3163.0, lateral_stiffness: 2484.0, loss_factor: 0.03, reference_frequency: 10.0}
  - {position: [-0.0405, -0.0532, -0.0608], axial_stiffness: 3163.0, lateral_stiffness: 2484.0, loss_factor: 0.03, reference_frequency: 10.0}
  - {position: [0.0504, -0.0532, -0.0608], axial_stiffness: 3163.0, lateral_stiffness: 2484.0, loss_factor: 0.03, reference_frequency: 10.0}
# Discharge tube kit -> housing, on one side (GUIDE position); fitted 2110 N/m per direction
# (GUIDE range 300-3000). A steel tube: small loss factor.
tubes:
  - {position: [0.03, -0.06, 0.02], axial_stiffness: 2110.0, lateral_stiffness: 2110.0, loss_factor: 0.02, reference_frequency: 10.0}
# Rubber grommets housing -> ground, 150 x 110 mm pattern, 95 mm below the shell CoM. Fitted
# 69 kN/m vertical, 25.1 kN/m horizontal (GUIDE start 60/30); rubber loss factor 0.15 matched at
# 50 Hz, where the shell's rocking modes lie (48.9-52.6 Hz). Pattern 3.3 mm off the shell CoM.
feet:
  - {position: [0.0707, 0.055, -0.110], axial_stiffness: 69000.0, lateral_stiffness: 25100.0, loss_factor: 0.15, reference_frequency: 50.0}
  - {position: [-0.0793, 0.055, -0.110], axial_stiffness: 69000.0, lateral_stiffness: 25100.0, loss_factor: 0.15, reference_frequency: 50.0}
  - {position: [-0.0793, -0.055, -0.110], axial_stiffness: 69000.0, lateral_stiffness: 25100.0, loss_factor: 0.15, reference_frequency: 50.0}
  - {position: [0.0707, -0.055, -0.110], axial_stiffness: 69000.0, lateral_stiffness: 25100.0, loss_factor: 0.15, reference_frequency: 50.0}
# Accelerometer at the top centre of the shell (paper Figure 9), 86.1 mm above the kit CoM
# (fitted within the shell-height range). Noise: a MEMS-class part, 120 ug/sqrt(Hz).
sensors:
  - {name: housing_top, position: [0.0, 0.0, 0.0861], rpy: [0.0, 0.0, 0.0], output_rate: 2000.0,
     noise_density: 0.0012, range: 160.0, resolution: 0.0}
simulation:
  internal_rate: 20000.0
  line_frequency: 60.0
