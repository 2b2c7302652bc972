# Basketball robot (Kashki's robot, thesis 1.2.2): main mass on a vertical guide, on springs,
# with one spinner.  Physical values: thesis Appendix A.1 / A.1.1.  SI units.
# ROS 2 params file: ros2 run <pkg> <node> --ros-args --params-file config/basketball.yaml
# Every float is written with a decimal point (ROS types parameters from YAML).
# The physics core (iajr_sim.params.load_config) reads the sections below; other sections
# (sim_node, control_node) belong to the nodes.
/**:
  ros__parameters:
    robot: basketball            # fixed_pivot | basketball | tapping
    variant: ""                  # named parameter variant ("" = Appendix A as printed)
    g: 9.81                      # [m/s^2] gravity (Appendix A)
    seed: 0                      # sensor-noise random seed
    spinner:
      m_p: 0.4                   # [kg] spinner mass, 0.2 x 2 spinners (Appendix A.1)
      l_p: 0.08                  # [m] spinner arm (Appendix A.1)
      I_p: 0.0                   # [kg m^2] spinner inertia about its own centre (Appendix A.1)
      delta_theta: 0.0           # [rad] encoder mounting offset (not given for this robot)
    motor:
      eta: 0.625                 # [-] efficiency (Appendix A.1.1)
      K_v: 93.2                  # [rad/(s V)] speed constant (Appendix A.1.1)
      R_g: 35.0                  # [-] gear ratio (Appendix A.1.1)
      T_s: 2104.9                # [rad/(s N m)] speed/torque gradient (A.1.1 prints rad/(m N s))
      V_b: 12.6                  # [V] battery voltage (Appendix A.1.1)
    body:
      m_m: 1.4                   # [kg] main mass (Appendix A.1)
      k: 1182.0                  # [N/m] spring rate (Appendix A.1)
      b: 5.0                     # [N s/m] spring damping (Appendix A.1)
      S_f: 0.125                 # [m] spring free length (Appendix A.1)
      spring_tension: allow      # allow: eq 2.4 as printed; clamp: ground only pushes (>= 0)
    sensors:
      encoder:
        counts_per_rev: 4096     # 1024-line quadrature encoder, x4 decoding (thesis 5.1)
      ir:                        # Sharp GP2Y0A41SK0F class range finder (thesis 5.2, eq 5.1)
        b: -0.0073               # [m] true curve: signal = m / (distance - b) ADC counts
        m: 152.5                 # [count m] (fit: ~2.6 V at 4 cm, ~0.4 V at 30 cm, 3.3 V ref)
        min_range: 0.04          # [m] specified range 4-30 cm; output saturates outside
        max_range: 0.30          # [m]
        refresh_hz: 60.0         # [Hz] internal refresh, output held in between
        adc_bits: 12             # Arduino Due ADC resolution
        noise_std: 2.0           # [counts] sensor output noise, drawn per refresh
        adc_noise_std: 1.0       # [counts] ADC noise, drawn per read
        mount_dx: 0.0            # [m] mount forward of the spring attachment
        mount_dz: 0.0            # [m] mount above y_m (reads y_m when 0)
        refresh_phase: 0.0       # [s] time of the first refresh
      contact:
        threshold: 0.0           # [m] spring compression that closes the switch
        hysteresis: 0.0          # [m] opens below threshold - hysteresis
    bridge_node:                 # iajr_hw_bridge bridge_node (the Due, or the emulated Due)
      port: /dev/ttyACM0         # the Due's programming port, or emulated_due's --link path
      baud: 250000               # docs/protocol.md s. 1; never 1200 (it erases the Due)
      exclusive: true            # lock the port: a second opener fails with a clear error
      reconnect_period: 0.2      # [s] retry opening a vanished port this often
      stale_timeout: 0.25        # [s] linked but no SENSOR frame this long: handshake again
      diagnostics_period: 1.0    # [s] /diagnostics period
      rc:                        # FlySky FS-R6B channels -> sensor_msgs/Joy on iajr/rc
        rate_hz: 50.0            # [Hz] Joy rate (the receiver repeats every ~20 ms)
        speed_channel: 3         # -> axes[0] (throttle stick)
        gain_channel: 6          # -> axes[1] (knob VrB)
        enable_channel: 5        # -> buttons[0] (switch SwA, dead-man)
        min_us: 1000.0           # [us] pulse width -> axis -1
        max_us: 2000.0           # [us] pulse width -> axis +1
        switch_threshold_us: 1500.0  # [us] a switch above this is pressed
        invert_speed: false
        invert_gain: false
        invert_enable: false
