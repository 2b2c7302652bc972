# Tapping robot (Adam's robot, thesis 1.2.3 and chapter 5): body pivoting on its back legs,
# two front springs, one (double) spinner.  Physical values: thesis Appendix A.2 / A.2.1.
# SI units.  ROS 2 params file (--ros-args --params-file config/tapping.yaml).
# Every float is written with a decimal point (ROS types parameters from YAML).
# Geometry (docs/physics.md): body frame at the back pivot, x forward, z up; centre of mass
# and spinner pivot at (l_m, h_p + h_m); springs hang from (l_m + l_s, h_m).
# Variant "thesis_ch2" (set variant: thesis_ch2) swaps h_m and h_p: the values the thesis's
# chapter 2-3 numbers (35.3 rad/s, eq 3.39) were computed with; see docs/errata.md.
/**:
  ros__parameters:
    robot: tapping               # fixed_pivot | basketball | tapping
    variant: ""                  # "" = Appendix A.2 as printed; "thesis_ch2" = h_m/h_p swapped
    g: 9.81                      # [m/s^2] gravity (Appendix A.2)
    seed: 0                      # sensor-noise random seed
    spinner:
      m_p: 0.165934              # [kg] spinner mass (Appendix A.2)
      l_p: 0.042                 # [m] spinner arm (Appendix A.2)
      I_p: 0.000461              # [kg m^2] spinner inertia (Appendix A.2 prints kg*m)
      delta_theta: 0.448571429   # [rad] encoder mounting offset (Appendix A.2)
    motor:                       # Maxon A-max 32 + GP 32 A 5.8:1 (thesis 5.1)
      eta: 0.8                   # [-] efficiency (Appendix A.2.1)
      K_v: 41.46902303           # [rad/(s V)] speed constant (Appendix A.2.1)
      R_g: 5.8                   # [-] gear ratio (Appendix A.2.1)
      T_s: 4921.828491           # [rad/(s N m)] speed/torque gradient (A.2.1 prints rad/(m N s))
      V_b: 11.6                  # [V] battery voltage (Appendix A.2.1)
    body:
      m_m: 1.62                  # [kg] body mass (Appendix A.2)
      I_m: 0.015                 # [kg m^2] body inertia about its centre (A.2 prints kg*m)
      l_m: 0.3048                # [m] back pivot to centre of mass along the frame (A.2)
      l_s: 0.0635                # [m] centre of mass to springs along the frame (A.2)
      h_m: 0.00296               # [m] frame height (A.2; thesis_ch2 variant: 0.10759)
      h_p: 0.10759               # [m] spinner pivot above the frame (A.2; thesis_ch2: 0.00296)
      k: 3600.0                  # [N/m] spring rate, both springs (A.2; thesis 5.1 lists 2800)
      b: 5.0                     # [N s/m] spring damping (Appendix A.2)
      S_f: 0.087                 # [m] spring free length (A.2; the spring sheet in 5.1 says 127 mm)
      mu_s: 0.3                  # [-] static friction at the back pivot (A.2, guessed, ch. 8)
      mu_k: 0.25                 # [-] kinetic friction (A.2, guessed, ch. 8)
      friction_load: pivot_and_spring  # Coulomb normal load: pivot_and_spring (eq 2.10) | pivot
      spring_tension: allow      # allow: eq 2.7 as printed; clamp: ground only pushes (>= 0)
    sensors:
      encoder:
        counts_per_rev: 4096     # CALT GHS38-6G1024BML5, 1024 lines, x4 decoding (thesis 5.1)
      ir:                        # Sharp 0A41SK (GP2Y0A41SK0F class), thesis 5.2, eq 5.1
        b: -0.0073               # [m] true curve: signal = m / (distance - b) ADC counts
        m: 152.5                 # [count m]
        min_range: 0.04          # [m]
        max_range: 0.30          # [m]
        refresh_hz: 60.0         # [Hz] internal refresh, output held in between
        adc_bits: 12             # Arduino Due ADC resolution
        noise_std: 2.0           # [counts] per refresh
        adc_noise_std: 1.0       # [counts] per ADC read
        mount_dx: 0.0            # [m] beam along the body's down axis from the spring attachment:
        mount_dz: 0.0            # [m]   reads the spring length (l_m + l_s) tan(psi) + h_m
        refresh_phase: 0.0       # [s] time of the first refresh
      contact:
        threshold: 0.0           # [m] spring compression that closes the switch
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
      omega_d: 35.3              # [rad/s] desired spinner speed in control mode (thesis 4.21)
      lambda: 0.5625             # [%/(rad/s)] velocity gain (eq 3.16); bound at 100 Hz, 2 ms: 25.7
      compensator: consistent    # none | consistent | printed | printed_sign (eqs 3.33-3.39)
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
        omega_d_min: 0.0         # [rad/s] at axis -1 (negative: spin and hop the other way)
        omega_d_max: 45.0        # [rad/s] at axis +1 (below the no-load speed 82.9 rad/s)
        lambda_min: 0.1          # [%/(rad/s)] at axis -1
        lambda_max: 10.0         # [%/(rad/s)] at axis +1 (below the bound)
        timeout: 0.25            # [s] RC loss after this long without a valid Joy
        spin_down_time: 0.5      # [s] omega_d ramps to 0 on release / loss, then 0 %
        rearm_after_loss: true   # after a loss, release the dead-man once before driving
