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
      omega_d: 5.0               # [rad/s] desired spinner speed in control mode (thesis 4.1)
      lambda: 10.0               # [%/(rad/s)] velocity gain (eq 3.16); bound at 100 Hz, 2 ms: 27.1
      compensator: none          # none | consistent | printed | printed_sign (eqs 3.33-3.39)
      feedforward_phase: midpoint  # midpoint | sample
      identify:                  # off-line identification (thesis 3.2), frame clamped
        omega_d: 5.0             # [rad/s] (thesis 4.1)
        lambda: 10.0             # [%/(rad/s)]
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
        omega_d_max: 40.0        # [rad/s] at axis +1 (below the no-load speed 82.9 rad/s)
        lambda_min: 1.0          # [%/(rad/s)] at axis -1
        lambda_max: 20.0         # [%/(rad/s)] at axis +1 (below the bound)
        timeout: 0.25            # [s] RC loss after this long without a valid Joy
        spin_down_time: 0.5      # [s] omega_d ramps to 0 on release / loss, then 0 %
        rearm_after_loss: true   # after a loss, release the dead-man once before driving
