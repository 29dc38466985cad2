# motion_driver_node parameters: how to talk to your motion controller (docs/driver.md).
# A second parameters file beside the rig's (config/motion_cueing.yaml or the one
# motion_cueing_geometry wrote): `motion_driver_node --ros-args --params-file RIG.yaml
# --params-file config/motion_driver.yaml`, or `motion_cueing_sim ... --driver FILE`.
# As shipped it sends to 127.0.0.1:9000, a bench-top listener, never to a rig.
# Types matter: a double is written with a decimal point (100.0, not 100).
motion_driver_node:
  ros__parameters:
    transport: udp                 # udp | serial
    udp_address: 127.0.0.1         # the controller's numeric IP address
    udp_port: 9000                 # the controller's UDP port
    serial_device: ''              # e.g. /dev/serial/by-id/usb-... (survives re-plugging)
    serial_baud: 115200            # bit/s, 8N1; checked against packet length x rate
    # The packet (SimTools / FlyPT Mover convention): <AxisNa> = actuator N's value,
    # <k> = the byte k (0..255), <xor> = XOR of the value bytes, anything else itself.
    packet_format: '<255><255><Axis1a><Axis2a><Axis3a><Axis4a><Axis5a><Axis6a><10><13>'
    axis_bits: 16                  # 8..24 bits per value
    axis_format: binary_be         # binary_be | binary_le | decimal | hex
    # Extension sent as 0 and as 2^bits - 1, m. Default (keys absent): -/+ platform.stroke_m.
    # axis_min_m: -0.762
    # axis_max_m: 0.762
    output_rate_hz: 100.0          # packets per second while engaging, online, parking
    # Watchdog: online, and no command for this long once commands came -> park, s.
    # Default 0.5 (motion_cueing_sim --driver: 30.0 unless set here).
    # command_timeout_s: 0.5
    # Park position, m: one value for every actuator or six. Default: -platform.usable_stroke_m.
    # park_extension_m: [-0.6858]
    engage_packet: ''              # raw bytes sent once before the engage ramp, e.g. '[ena]'
    park_packet: ''                # raw bytes sent once parked
    estop_packet: ''               # raw bytes sent on ~/estop (wire the real estop in hardware)
    ramp_velocity_mps: 0.1         # engage and park ramps, m/s per actuator
    ramp_acceleration_mps2: 1.0    # engage and park ramps, m/s^2
    max_velocity_mps: 1.2          # command guard, online, m/s
    max_acceleration_mps2: 100.0   # command guard, online (and braking into a ramp), m/s^2
    retry_s: 1.0                   # reopen a serial device / reconnect, s
