# motion_cueing parameters: the seed's defaults (A. Marodi, "An Improved Evaluation
# Method for Airplane Simulator Motion Cueing"), in SI units.
# One ROS 2 parameters file for every node (`--ros-args --params-file`) and for the
# offline tools (`--config`). Types matter: a double must be written with a decimal
# point (120.0, not 120). Unknown keys are an error in the offline tools.
/**:
  ros__parameters:
    # Iteration rate of the cueing loop, Hz (seed 2.2.2.4: 30 Hz; the test cases of
    # 3.4.2 run at 15 Hz and set their own rate below, docs/errata.md item 7).
    rate_hz: 30.0
    gravity_mps2: 9.80665
    # Input seen by the washout inside one cueing step (docs/cueing_step.md).
    # first_order: linear from the previous sample to the new one (trapezoid; with the
    # second-order integrator the pose is second order in the step size);
    # zero_order: the new sample held over the whole step, as the seed does
    # (2.2.2.4; first order in the step size). The first step after a start or reset
    # has no previous sample and holds.
    input_hold: first_order

    platform:
      # Table 2.2. Upper joints A_i,c in the platform frame (A_i,z = 0), lower joints
      # B_i in motion_base_ned. Index = actuator number - 1.
      upper_joints_x_m: [2.1117, 2.1117, -0.98986, -1.12185, -1.12185, -0.98986]
      upper_joints_y_m: [0.0762, -0.0762, -1.8669, -1.7907, 1.7907, 1.8669]
      upper_joints_z_m: [0.0, 0.0, 0.0, 0.0, 0.0, 0.0]
      lower_joints_x_m: [1.5021, 1.5021, 0.96471, -2.46683, -2.46683, 0.96471]
      lower_joints_y_m: [1.9812, -1.9812, -2.29147, -0.31027, 0.31027, 2.29147]
      # B_i,z = 2.58064 m (seed 2.2.3). It gives a quiescent extension of -0.1151 m,
      # not the -0.145 m the seed says (docs/errata.md item 8): see the README.
      lower_joints_z_m: [2.58064, 2.58064, 2.58064, 2.58064, 2.58064, 2.58064]
      neutral_length_m: 3.38       # L of eq. 2-70
      stroke_m: 0.762              # half of the total extension range, eq. 2-71
      usable_stroke_m: 0.6858      # half range actually usable (hardware protection), 2.2.3
      da_scale_factor: 1.0         # D/A scale factor of eq. 2-72
      actuator_bandwidth_radps: 15.71   # first-order actuator model, eq. 2-73

    input:
      # Lever arm R from the aircraft cg to the motion centroid, aircraft body FRD, m
      # (seed 2.2.1.1, B737-100: R_X, R_Y, R_Z).
      lever_arm_m: [12.192, 0.2286, 1.74]
      # Input clamps of 2.2.2.1, applied before scaling: specific force deviation
      # from 1 g level flight (f - (0, 0, -g)) to +-10 m/s^2, rates to +-57.3 deg/s.
      specific_force_limit_mps2: 10.0
      rate_limit_radps: 1.0

    scaling:
      # eq. 2-13: y = S f for |f| <= X1, y = S f - r S (f - sign(f) X1) beyond.
      # r = 0.7 in the seed. Order of the arrays: [f_x, f_y, f_z, P, Q, R].
      # f_x from Fig. 2.10 (S = 0.5, X1 = 3.66 m/s^2); the others are this
      # project's choice (see README).
      scale: [0.5, 0.5, 0.5, 1.0, 1.0, 1.0]
      breakpoint: [3.66, 3.66, 3.66, 0.35, 0.35, 0.35]
      slope_reduction: 0.7

    washout:
      # Table 2.1, SI units. Lower bounds on the gain rates (d lambda/dt >= ...) are
      # the `*_rate_min` keys (docs/errata.md item 12).
      longitudinal:
        k_lambda: 0.3229173125     # s^3 m^-2
        k_delta: 0.0107639104      # s^3 m^-2
        ki_lambda: 0.02            # s^-1
        ki_delta: 0.5              # s^-1
        d: 0.707                   # s^-1
        e: 0.25                    # s^-2
        gamma: 0.1640419948        # s m^-1
        b: 0.01                    # s^-4
        c: 0.2                     # s^-2
        w: 0.00929                 # m^2 s^-2
        lambda_min: -0.1
        lambda_max: 1.0
        lambda_rate_min: -0.06     # s^-1
        lambda_0: 1.0
        delta_min: 0.0
        delta_max: 1.0
        delta_rate_min: -1000.0    # s^-1
        delta_0: 0.5
      lateral:
        k_lambda: 0.516668
        k_delta: 0.269098
        ki_lambda: 0.05
        ki_delta: 1.5
        d: 1.2727
        e: 0.81
        gamma: 0.1640419948
        b: 0.1
        c: 2.0
        w: 0.00929
        lambda_min: -0.1
        lambda_max: 0.8
        lambda_rate_min: -0.06
        lambda_0: 0.8
        delta_min: 0.0
        delta_max: 0.3
        delta_rate_min: -0.2
        delta_0: 0.3
      vertical:
        k_eta: 0.516669            # s^3 m^-2
        ki_eta: 0.05               # s^-1
        d: 1.2727                  # s^-1
        e: 0.81                    # s^-2
        b: 0.1                     # s^-4
        c: 0.1                     # s^-2
        eta_min: 0.0
        eta_max: 0.25
        eta_rate_min: -0.06        # s^-1
        eta_0: 0.25
      directional:
        k_eta: 100.0               # s (revised units, Table 2.1 *)
        ki_eta: 0.1                # s^-1
        e: 0.3                     # s^-1 (first-order yaw washout)
        b: 1.0                     # s^-2
        eta_min: 0.0
        eta_max: 1.0
        eta_rate_min: -0.4         # s^-1
        eta_0: 1.0

    cueing:
      # Cueing algorithm of the pipeline: adaptive (the seed's four adaptive channels,
      # Table 2.1, `washout.*`), classical (Reid & Nahon form, `classical.*`) or mpc
      # (model-predictive cueing, `mpc.*`, docs/mpc.md).
      algorithm: adaptive

    classical:
      # Classical washout in the form of Reid & Nahon (1985, UTIAS Report 296): per
      # translational channel a high-pass on the inertial acceleration a_i of the
      # scaled specific force, s^2/(s^2 + 2 zeta w s + w^2) * s/(s + w_b) (third
      # order; w_b = 0 gives the second-order filter); tilt coordination by a
      # second-order low-pass on the scaled f_x / f_y and tilt = asin(f_low / g) (the
      # tilt whose g sin(tilt) is f_low; the adaptive washout keeps the seed's atan2
      # target) with a tilt-rate limit; a second-order high-pass
      # s^2/(s^2 + 2 zeta w s + w^2) on the rotation (input: the Euler-rate command of
      # eq. 2-26). The numbers are this
      # project's choice inside the range of published classical tunings for large
      # hexapods (docs/classical_washout.md says how they were checked): they keep the
      # seed's cases 1 / 1A inside the usable stroke.
      # [surge, sway, heave]:
      hp_natural_frequency_radps: [2.5, 2.5, 4.0]
      hp_damping: [1.0, 1.0, 1.0]
      hp_break_frequency_radps: [0.5, 0.5, 1.0]
      # [surge -> pitch, sway -> roll]: low-pass of the tilt coordination.
      tilt_natural_frequency_radps: [5.0, 5.0]
      tilt_damping: [1.0, 1.0]
      # 3 deg/s: the tilt-rate limit commonly used to keep the tilt below the
      # rotation perception threshold (Reid & Nahon 1985; Groen & Bles 2004).
      tilt_rate_limit_radps: 0.05236
      # Rate at which the tilt catches up with its target after it was rate limited,
      # 1/s (our choice; no effect while the limit is not hit).
      tilt_tracking_gain_per_s: 2.0
      # [roll, pitch, yaw]: rotational high-pass.
      rotation_hp_natural_frequency_radps: [1.0, 1.0, 1.0]
      rotation_hp_damping: [1.0, 1.0, 1.0]

    mpc:
      # Model-predictive cueing (docs/mpc.md): at every step a quadratic program (OSQP)
      # plans the platform's accelerations over a horizon so that the simulator pilot's
      # perceived specific force and rotation (the perception.* models, linear) follow
      # the airplane pilot's, with every actuator inside the usable stroke (leg lengths
      # linearised about the previous plan), bounded rates and accelerations, and the
      # tilt rate below the rotation threshold. The numbers are this project's choice,
      # from the design runs on case 1A and the 737 take-off (docs/mpc.md, "Design").
      horizon_s: 2.0               # prediction horizon, s (whole cueing steps)
      # Move blocking: the platform acceleration is constant over each of `blocks`
      # blocks; the first `single_step_blocks` last one step, the others grow
      # geometrically to fill the horizon. The cost is evaluated at every step.
      blocks: 12
      single_step_blocks: 2
      # Cost per second of the horizon. Perceived error in threshold units, per
      # channel [f_x, f_y, f_z, p, q, r]: a channel with a small error counts more.
      perceived_weight: [1.0, 2.0, 4.0, 2.0, 4.0, 2.0]
      # Per DOF [x, y, z, roll, pitch, yaw], units 1/m^2 (1/rad^2) per second and the
      # like. Pitch is cheap to hold: a sustained surge cue is a sustained tilt.
      position_weight: [0.3, 0.3, 0.3, 0.3, 0.05, 0.3]
      velocity_weight: [0.3, 0.3, 0.3, 1.0, 1.0, 1.0]
      acceleration_weight: [0.01, 0.01, 0.01, 0.05, 0.05, 0.05]   # must be > 0
      move_weight: [0.01, 0.01, 0.01, 0.05, 0.05, 0.05]   # per change between blocks
      # Terminal cost at the end of the horizon: the washout to the null pose.
      terminal_position_weight: [20.0, 20.0, 20.0, 2.0, 2.0, 20.0]
      terminal_velocity_weight: [20.0, 20.0, 20.0, 20.0, 20.0, 20.0]
      # Bounds of the commanded motion, [x, y, z] and [roll, pitch, yaw] (Euler rates).
      velocity_max_mps: [0.8, 0.8, 0.8]
      angular_velocity_max_radps: [0.5, 0.5, 0.5]
      acceleration_max_mps2: [5.0, 5.0, 5.0]
      angular_acceleration_max_radps2: [3.0, 3.0, 3.0]
      # Every actuator extension within platform.usable_stroke_m minus this margin, m
      # (the margin keeps the linearisation error and the actuator lag inside).
      stroke_margin_m: 0.05
      # Roll and pitch rates differ from the airplane's by at most the rotation
      # threshold (perception.rate_threshold_radps) minus this margin, rad/s: a tilt
      # is not felt as a rotation.
      tilt_rate_margin_radps: 0.002
      # The future input is unknown: over the horizon the airplane's deviation from
      # the 1 g rest decays with these time constants, s (.inf: held).
      force_decay_s: 5.0           # specific force
      rate_decay_s: 1.0            # body rates
      # The airplane pilot's perception is tracked at this scale (1: unscaled; the
      # workspace is kept by the constraints, not by scaling).
      reference_scale: 1.0
      actuator_lag: true           # predict the first-order actuator model (eq. 2-73)
      # Exact cab signals (g sin(theta), 1 - cos, rotated accelerations) along the
      # previous plan as a known correction of the linear model.
      nonlinear_correction: true
      # OSQP: tolerances, iteration cap per step, wall-clock budget per step, s
      # (0.0: none, so equal inputs give equal commands whatever the load; a live
      # node at 100 Hz on a loaded machine may want 0.004). A step whose solve fails
      # (status not solved, or solved inaccurate above accept_primal_residual) or
      # runs out of budget follows the previous plan, shifted.
      eps_abs: 1.0e-3
      eps_rel: 1.0e-3
      max_iterations: 400
      time_budget_s: 0.0
      accept_primal_residual: 2.0e-3
      # After failures in a row for this long, s (the shifted plan stays valid for
      # about a horizon), the fallback: settle (a bounded return to the null pose,
      # then the adaptive washout) or adaptive (the adaptive washout at once, from
      # the current pose and velocity).
      failure_limit_s: 0.5
      fallback: settle

    limits:
      # Table 3.1 maximum single-DOF excursions, the targets of the seed's
      # steepest-descent limits method (eq. 3-15). Order [x, y, z, roll, pitch, yaw],
      # pose convention of docs/interfaces.md (z down: heave up is negative z; pitch up
      # is positive). So heave "Up: 0.991 m" is z_lower = -0.991 and "Dn: 0.762 m" is
      # z_upper = +0.762; surge "Fwd 1.24 / Aft 1.22" is x_upper / x_lower.
      table_3_1_lower: [-1.22, -1.22, -0.991, -0.384, -0.349, -0.559]
      table_3_1_upper: [1.24, 1.22, 0.762, 0.384, 0.524, 0.559]
      seed_step: 0.01              # constant step of the seed's method (3.3.3)
      seed_max_iterations: 100000
      seed_min_gradient: 1.0e-6
      filter_tau_s: 0.5            # first-order low-pass of the plotted limits, 3.4.2

    inverse_kinematics:
      # Inverse transformation (seed 3.3.1): only the physical branch counts as a
      # solution (every upper joint above its lower joint, roll and yaw in (-pi, pi],
      # |pitch| < pi/2; docs/limits.md). A warm-started solution further than this
      # from the previous pose (a jump in the measured extensions) is discarded and
      # solved again from the null pose. No motion base moves that far in one sample
      # at >= 10 Hz; a smaller bound only costs restarts.
      max_jump_m: 0.25             # m, per DOF x, y, z
      max_jump_rad: 0.25           # rad, per angle

    cases:
      # Test cases of seed 3.4.2 (eq. 3-17): a surge specific-force pulse with
      # f_z = -g, 50 s at 15 Hz. Timing and edges are not in the seed
      # (docs/errata.md item 10): a 1 s ramp-on at 2 s, held for 20 s, 1 s ramp-off,
      # so the onset, the tilt coordination and the washout are all visible.
      names: ["1", "1A", "1B"]
      rate_hz: 15.0
      duration_s: 50.0
      pulse_start_s: 2.0
      pulse_hold_s: 20.0
      pulse_ramp_s: 1.0
      pulse_magnitude_mps2: [2.0, 3.0, 3.0]
      # Input channel of each case's pulse (f_x, f_y, f_z in m/s^2 added to level
      # flight; p, q, r in rad/s). The seed's cases are surge pulses; another channel
      # is for checks such as a lateral pulse (README, "Choices where the seed is silent").
      pulse_channel: ["f_x", "f_x", "f_x"]
      # Case 1B (docs/errata.md item 11): the actuator extension transformation clamps
      # the commands to this half stroke, m, instead of the usable stroke, while the
      # limits routine keeps the nominal one. 0.0 = no fault (usable stroke).
      # 0.15 m: the rear actuators saturate and the pitch peaks at 0.118 rad against a
      # 0.152 rad tilt target (78 %, 2 deg short), while the quiescent extension
      # (-0.115 m) stays inside. 0.12 m would give 62 %, 0.2 m 97 % (hard to see).
      # Cases 1 and 1A (usable stroke 0.6858 m) reach the target.
      command_stroke_m: [0.0, 0.0, 0.15]

    perception:
      # What the pilot feels (docs/perception.md): vestibular models applied to the
      # airplane pilot's and the simulator pilot's motion, and the comparison's settings.
      # Model defaults: Telban & Cardullo 2005, "Motion Cueing Algorithm Development:
      # Human-Centered Linear and Nonlinear Approaches", NASA/CR-2005-213747 (T&C).
      # The report itself could not be read from this build machine: the values are
      # those an outside review of this project quoted from it; docs/perception.md says which were
      # cross-checked where (the canal tau_L ~ 5.7 s and tau_a 80 s also appear in the
      # observer model of Rader, Oman & Merfeld 2009). Put in your own model any time.
      # Otolith organs, per axis [x, y, z]: specific force -> perceived specific force,
      # K (tau_a s + 1) / ((tau_L s + 1)(tau_s s + 1)).
      otolith_gain: [0.4, 0.4, 0.4]              # K, 1 (T&C, as quoted)
      otolith_tau_a_s: [13.2, 13.2, 13.2]        # tau_a, s (T&C, as quoted)
      otolith_tau_l_s: [5.33, 5.33, 5.33]        # tau_L, s (T&C, as quoted)
      otolith_tau_s_s: [0.66, 0.66, 0.66]        # tau_s, s (T&C, as quoted)
      # Semicircular canals, per axis [roll, pitch, yaw]: angular velocity -> perceived
      # angular velocity, tau_L tau_a s^2 / ((tau_L s + 1)(tau_s s + 1)(tau_a s + 1)).
      # Gain 0.999 at +0.7 deg at 5 rad/s, above 0.707 from 0.18 to 199 rad/s.
      # The other set in use, Reid & Nahon 1985 after Zacharias 1978 (tau_L 6.1 / 5.3 /
      # 10.2 s, tau_s 0.1 s, tau_a 30 s: 0.894 at -24 deg at 5 rad/s, band 0.2 .. 10
      # rad/s), is an option: write those numbers into the three keys below.
      canal_tau_l_s: [5.73, 5.73, 5.73]          # tau_L, s (T&C, as quoted)
      canal_tau_s_s: [0.005, 0.005, 0.005]       # tau_s, s (T&C, as quoted)
      canal_tau_a_s: [80.0, 80.0, 80.0]          # tau_a (adaptation), s (T&C as quoted)
      # Perception thresholds on the model outputs: [x, y, z] m/s^2 and [roll, pitch,
      # yaw] rad/s (3.0, 3.6, 2.6 deg/s). The otolith model's gain rises from K = 0.4 at
      # low frequency to 0.89 near 0.5 rad/s (asymptote K tau_a / tau_L = 0.99), so an
      # onset cue is compared with the threshold in about stimulus units, while a
      # sustained difference below 0.17 / 0.4 = 0.43 m/s^2 stays below it for good.
      specific_force_threshold_mps2: [0.17, 0.17, 0.28]  # m/s^2 (T&C as quoted)
      rate_threshold_radps: [0.05235987755982989, 0.06283185307179587, 0.04537856055185257]  # T&C as quoted
      # The pilot's head relative to the motion centroid, platform axes FRD, m (z down:
      # above the centroid is negative z). Seed silent: 0 puts the simulator pilot where
      # the cueing aims (the centroid, reached by input.lever_arm_m, seed 2.2.1.1); the
      # airplane pilot is then at input.lever_arm_m + head_position_m from the cg.
      head_position_m: [0.0, 0.0, 0.0]
      # Pose differentiation (offline: centred Savitzky-Golay; live: the causal fit):
      # window length, s, and polynomial order (>= 2: second derivatives are needed).
      differentiation_window_s: 0.3
      differentiation_polyorder: 3
      # Comparison: lags searched up to +-lag_search_s; a channel whose best lag exceeds
      # cue_lag_max_s (with correlation >= cue_lag_min_correlation) is a cue_lag finding;
      # cue findings shorter than min_duration_s are not reported. This project's choices.
      lag_search_s: 2.0
      cue_lag_max_s: 0.3
      cue_lag_min_correlation: 0.5
      min_duration_s: 0.2
