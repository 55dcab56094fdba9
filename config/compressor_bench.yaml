# The default compressor on a test bench with three accelerometers, as a bench mounts them, plus a
# virtual one inside on the compressor block (no real bench has that). Everything else comes from
# compressor.yaml. Each sensor gets its own topic and frame: housing/imu (the first),
# housing/<name>/imu (the other housing ones), kit/imu (the one on the kit).
extends: compressor.yaml
sensors:
  # top centre of the shell (paper Figure 9, as in compressor.yaml), sensor axes = O_ref
  - {name: housing_top, position: [-0.01117, -0.00527, 0.090], rpy: [0.0, 0.0, 0.0], output_rate: 2000.0,
     noise_density: 0.0012, range: 160.0}
  # on the side wall facing +x (cylinder side), 89.3 mm from the shell axis, glued flat: sensor
  # z along +x (pitch +90 deg)
  - {name: side_x, position: [0.07813, -0.00527, 0.0], rpy: [0.0, 1.5707963267948966, 0.0], output_rate: 2000.0,
     noise_density: 0.0012, range: 160.0}
  # on the base plate near foot 0
  - {name: base, position: [0.0531, 0.0397, -0.105], rpy: [0.0, 0.0, 0.0], output_rate: 2000.0,
     noise_density: 0.0012, range: 160.0}
  # virtual, inside: on top of the compressor block, 20 mm towards the cylinder
  - {name: kit_block, body: kit, position: [0.02, 0.0, 0.03], rpy: [0.0, 0.0, 0.0], output_rate: 2000.0,
     noise_density: 0.0012, range: 160.0}
