<?xml version="1.0"?>
<!--
  FlightGear generic protocol of the motion_cueing flight_bridge_node (protocol flightgear_generic).

  One ASCII line per UDP datagram, comma separated, newline terminated, SI units:
    t_s,roll_rad,pitch_rad,heading_rad,p,q,r,f_x,f_y,f_z,p_dot,q_dot,r_dot
  t_s: /sim/time/elapsed-sec; roll, pitch, true heading (rad); body rates p, q, r (rad/s);
  specific force at the pilot's eye point f_x, f_y, f_z (body axes x forward, y right,
  z down, m/s^2; about -9.8 in z in level flight); body angular accelerations (rad/s^2),
  which exist for JSBSim aircraft only (other flight models send 0 and the bridge
  derives them from the rates).

  FlightGear reads the file as Protocol/motion_cueing.xml of a data directory: copy it to
  $FG_ROOT/Protocol/, or to DIR/Protocol/ and give fgfs the option data=DIR; then the
  option generic=socket,out,60,127.0.0.1,PORT,udp,motion_cueing (both options with the
  usual two leading dashes; an XML comment cannot hold them). docs/bridges.md of
  motion_cueing has the whole command.
-->
<PropertyList>
  <generic>
    <output>
      <binary_mode>false</binary_mode>
      <var_separator>,</var_separator>
      <line_separator>newline</line_separator>

      <chunk>
        <name>t_s</name>
        <type>double</type>
        <format>%.4f</format>
        <node>/sim/time/elapsed-sec</node>
      </chunk>

      <chunk>
        <name>roll_rad</name>
        <type>double</type>
        <format>%.7f</format>
        <node>/orientation/roll-deg</node>
        <factor>0.017453292519943295</factor>
      </chunk>
      <chunk>
        <name>pitch_rad</name>
        <type>double</type>
        <format>%.7f</format>
        <node>/orientation/pitch-deg</node>
        <factor>0.017453292519943295</factor>
      </chunk>
      <chunk>
        <name>heading_rad</name>
        <type>double</type>
        <format>%.7f</format>
        <node>/orientation/heading-deg</node>
        <factor>0.017453292519943295</factor>
      </chunk>

      <chunk>
        <name>p_radps</name>
        <type>double</type>
        <format>%.7f</format>
        <node>/orientation/p-body</node>
      </chunk>
      <chunk>
        <name>q_radps</name>
        <type>double</type>
        <format>%.7f</format>
        <node>/orientation/q-body</node>
      </chunk>
      <chunk>
        <name>r_radps</name>
        <type>double</type>
        <format>%.7f</format>
        <node>/orientation/r-body</node>
      </chunk>

      <chunk>
        <name>f_x_mps2</name>
        <type>double</type>
        <format>%.6f</format>
        <node>/accelerations/pilot/x-accel-fps_sec</node>
        <factor>0.3048</factor>
      </chunk>
      <chunk>
        <name>f_y_mps2</name>
        <type>double</type>
        <format>%.6f</format>
        <node>/accelerations/pilot/y-accel-fps_sec</node>
        <factor>0.3048</factor>
      </chunk>
      <chunk>
        <name>f_z_mps2</name>
        <type>double</type>
        <format>%.6f</format>
        <node>/accelerations/pilot/z-accel-fps_sec</node>
        <factor>0.3048</factor>
      </chunk>

      <chunk>
        <name>p_dot_radps2</name>
        <type>double</type>
        <format>%.6f</format>
        <node>/fdm/jsbsim/accelerations/pdot-rad_sec2</node>
      </chunk>
      <chunk>
        <name>q_dot_radps2</name>
        <type>double</type>
        <format>%.6f</format>
        <node>/fdm/jsbsim/accelerations/qdot-rad_sec2</node>
      </chunk>
      <chunk>
        <name>r_dot_radps2</name>
        <type>double</type>
        <format>%.6f</format>
        <node>/fdm/jsbsim/accelerations/rdot-rad_sec2</node>
      </chunk>
    </output>
  </generic>
</PropertyList>
