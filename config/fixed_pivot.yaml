# Fixed pivot: the tapping robot's spinner and motor with the frame clamped to a table, as used
# for the off-line spinner identification (thesis 3.2, simulation 4.1 with Appendix A.2 values,
# experiment 6.1).  SI units.  ROS 2 params file (--ros-args --params-file ...).
# Every float is written with a decimal point (ROS types parameters from YAML).
# Thesis 6.1 ran the bench test from a 12.0 V bench supply; Appendix A.2.1 (and so the
# simulation of 4.1) uses the battery's 11.6 V: set motor.V_b: 12.0 to mirror the experiment.
/**:
  ros__parameters:
    robot: fixed_pivot           # fixed_pivot | basketball | tapping
    variant: ""
    g: 9.81                      # [m/s^2] gravity
    seed: 0                      # sensor-noise random seed
    spinner:
      m_p: 0.165934              # [kg] spinner mass (Appendix A.2)
      l_p: 0.042                 # [m] spinner arm (Appendix A.2)
      I_p: 0.000461              # [kg m^2] spinner inertia (Appendix A.2)
      delta_theta: 0.448571429   # [rad] encoder mounting offset (Appendix A.2)
    motor:
      eta: 0.8                   # [-] efficiency (Appendix A.2.1)
      K_v: 41.46902303           # [rad/(s V)] speed constant (Appendix A.2.1)
      R_g: 5.8                   # [-] gear ratio (Appendix A.2.1)
      T_s: 4921.828491           # [rad/(s N m)] speed/torque gradient (Appendix A.2.1)
      V_b: 11.6                  # [V] supply voltage (Appendix A.2.1; 12.0 in experiment 6.1)
    sensors:
      encoder:
        counts_per_rev: 4096     # 1024-line quadrature encoder, x4 decoding (thesis 5.1)
      ir:                        # not used by the fixed pivot; kept for a uniform sensor set
        b: -0.0073               # [m]
        m: 152.5                 # [count m]
        min_range: 0.04          # [m]
        max_range: 0.30          # [m]
        refresh_hz: 60.0         # [Hz]
        adc_bits: 12
        noise_std: 2.0           # [counts]
        adc_noise_std: 1.0       # [counts]
        mount_dx: 0.0            # [m]
        mount_dz: 0.1            # [m] reads a constant 10 cm on the bench
        refresh_phase: 0.0       # [s]
      contact:
        threshold: 0.0           # [m]
        hysteresis: 0.0          # [m]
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
