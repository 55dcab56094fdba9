# compressor_vib_node parameters (ros2 run compressor_vib_ros compressor_vib_node
#   --ros-args --params-file config/node.yaml). Every parameter, its unit and range:
#   docs/parameters.md. Doubles are written with a decimal point (an int is accepted too).
/**:
  ros__parameters:
    compressor_config: ""          # "" = the packaged config/compressor.yaml
    motor_autostart: true          # the main job starts the motor at launch
    line_frequency: 60.0           # Hz
    imu_rate: 2000.0               # Hz, one sensor_msgs/Imu per sample
    motion_rate: 500.0             # Hz, kit/pose and housing/displacement
    shaft_rate: 250.0              # Hz, shaft/state
    spectrum_period: 0.5           # s
    diagnostics_period: 1.0        # s
    spectrum:
      length: 4096
      window: hann
      averages: 4
      overlap: 0.5
      scaling: amplitude
      detrend: constant
    loop_period: 0.002             # s, release loop: a message goes out within this of its stamp
    block_period: 0.01             # s, model computed per block (runs up to a block + 2 loop periods ahead)
    status_period: 1.0             # s, one-line status (0: off)
    faults: "[]"                   # runtime: e.g. "[{kind: spring, index: 0, factor: 0.5}]"
    bag:
      enabled: true
      path: bags
      compression: zstd
      max_bytes: 0                 # B, 0: no size rotation
      max_duration: 600.0          # s, a new file every 10 minutes
      flush_period: 1.0            # s, the most a hard kill can lose
    foxglove:
      enabled: false               # true: live view in Foxglove (Open connection -> ws://127.0.0.1:8765)
      host: 127.0.0.1              # the loopback only; 0.0.0.0 serves every interface
      port: 8765
      imu_decimation: 1            # the view shows every n-th Imu sample (ROS topics and bag keep all)
