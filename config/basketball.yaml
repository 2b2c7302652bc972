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
    sim_node:                    # iajr_sim sim_node (ignored by the physics core and other nodes)
      rate_hz: 100.0             # [Hz] sensor frame rate (the firmware's 10 ms frames)
      watchdog_s: 0.1            # [s] 0 % after this long without a PWM command (firmware)
      sim_time: false            # true: publish /clock, run lock-step with the controller
      lockstep_timeout: 0.1      # [s wall] sim time: advance an unanswered frame after this
      real_time_factor: 0.0      # sim time: at most this x real time (0 = as fast as it goes)
      clamp_frame: false         # true: spinner + motor on a fixed pivot (bench identification)
      publish_ground_truth: true  # iajr/ground_truth (evaluation only)
      wait_for_controller: false  # sim time: hold frame 0 until a controller is connected
    control_node:                # iajr_control control_node
      mode: idle                 # idle | identify | control (also ~/set_mode)
      rate_hz: 100.0             # [Hz] the sensor rate the loop runs at (stability bound)
      latency: 0.002             # [s] sensor-to-actuation delay for the bound and feed-forward
                                 # (sim: 0, commands act at their frame; bridge: ~1-2 ms)
      omega_d: 25.7              # [rad/s] desired spinner speed in control mode (thesis: resonance)
      lambda: 5.0                # [%/(rad/s)] velocity gain (eq 3.16); bound at 100 Hz, 2 ms: 9.6
      compensator: consistent    # none | consistent | printed | printed_sign (eqs 3.33-3.39)
      feedforward_phase: midpoint  # midpoint | sample
      identify:                  # off-line identification (thesis 3.2), frame clamped
        omega_d: 5.0             # [rad/s] (thesis 4.1)
        lambda: 5.0              # [%/(rad/s)]
      estimator: rls             # rls (faster, beyond the thesis) | gradient (thesis 3.2)
      adaptation_law: lemma1     # gradient law sign: lemma1 | printed (eq 3.14, diverges)
      gamma1: 0.02               # gradient gain of a2 (thesis 4.1)
      gamma2: 0.2                # gradient gain of a3, a4 (thesis 4.1)
      rls_memory: 10.0           # [s] RLS forgetting time constant
      rls_filter: 0.05           # [s] RLS regressor low-pass time constant
      initial_estimates: [0.0, 0.0, 0.0]  # [a2, a3, a4] at the start of an identification
      identification_file: ""    # YAML control mode loads, ~/save_identification writes
      sensor_timeout: 0.05       # [s] no encoder message this long: 0 %
      rc:                        # teleop on iajr/rc (sensor_msgs/Joy; the bridge's layout)
        required: true           # drive only while the dead-man is held
        enable_button: 0         # buttons[0]: dead-man (bridge: switch SwA, channel 5)
        speed_axis: 0            # axes[0] -> omega_d (bridge: throttle, channel 3); -1: off
        gain_axis: 1             # axes[1] -> lambda (bridge: knob VrB, channel 6); -1: off
        omega_d_min: 0.0         # [rad/s] at axis -1
        omega_d_max: 30.0        # [rad/s] at axis +1 (below the no-load speed 33.6 rad/s)
        lambda_min: 0.5          # [%/(rad/s)] at axis -1
        lambda_max: 5.0          # [%/(rad/s)] at axis +1 (below the bound)
        timeout: 0.25            # [s] RC loss after this long without a valid Joy
        spin_down_time: 0.5      # [s] omega_d ramps to 0 on release / loss, then 0 %
        rearm_after_loss: true   # after a loss, release the dead-man once before driving
