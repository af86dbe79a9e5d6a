# Built-in defaults of flycast_analysis. A user config (flycast --config FILE,
# or the workflow's config/config.yaml) overrides any subset of these keys;
# an unknown key is an error. Units are in the key names; they are converted
# to SI once, when the config is read.

rod:
  # Table 1 of Hakamata et al. (2026), n = 5 links, base (handle) first.
  length_mm: [328, 760, 559, 623, 388]           # l_i, J_{i-1} to J_i
  com_from_base_mm: [116, 370, 270, 285, 210]    # l_i^L, J_{i-1} to G_i
  stiffness_Nm_per_rad: [24.3, 7.93, 3.23, 0.631]            # k_i at J_i (links i, i+1)
  damping_Nms_per_rad: [4.91e-2, 1.60e-2, 5.43e-3, 7.31e-4]   # c_i at J_i
  mass_g: [37.7, 28.8, 12.5, 11.5, 6.52]
  inertia_kgm2: [32.7e-4, 13.8e-4, 3.23e-4, 3.52e-4, 0.761e-4]   # about G_i
  gravity_m_s2: 9.80665

arm:
  # The paper gives no link lengths; ours are an adult's (and a lightweight
  # robot arm's) proportions. The hand is the rod's base link (rod.length_mm[0]).
  upper_arm_length_m: 0.30
  forearm_length_m: 0.25
  # absolute: theta_s, theta_e, theta_w are the angles of upper arm, forearm and
  #   hand (rod handle) from the horizontal;
  # relative: they are joint angles (the handle angle is their sum).
  angle_reading: absolute
  shoulder_height_m: 1.40   # above the floor; only places the synthetic take in the room

casts:
  # Gaussian velocity profile of section 2: per joint i in (s, e, w)
  # dtheta_i/dt = theta_scale_i / (sqrt(2 pi) sigma_i) exp(-(t - mu_i)^2 / (2 sigma_i^2)),
  # angles in the arm.angle_reading; after t_end_s the arm holds its final angles.
  table1:          # section 5.1 / Table 1: the simulated lifting cast
    theta0_deg: [0.0, 0.0, 0.0]
    theta_scale_deg: [10.0, 30.0, 90.0]
    t_end_s: 0.8
    mu_frac: [0.45, 0.50, 0.60]      # mu_i / t_end (Table 1)
    sigma_frac: [0.10, 0.10, 0.10]   # sigma_i / t_end (not in the paper: our choice)
  forward:         # section 6.1 experimental cast
    theta0_deg: [10.0, 60.0, 95.0]
    theta_scale_deg: [20.0, 30.0, 35.0]
    t_end_s: 0.8
    mu_frac: [0.45, 0.50, 0.60]
    sigma_frac: [0.10, 0.10, 0.10]
  back:            # the reverse swing between the same end angles (our reading; same
                   # shoulder-first timing, not the time-reversed forward cast)
    theta0_deg: [30.0, 90.0, 130.0]
    theta_scale_deg: [-20.0, -30.0, -35.0]
    t_end_s: 0.8
    mu_frac: [0.45, 0.50, 0.60]
    sigma_frac: [0.10, 0.10, 0.10]

simulation:
  dt_s: 0.001          # paper: 1 ms
  duration_s: 2.0      # the paper records 2 s from the cast start
  cast: table1         # the cast `flycast simulate` runs without --cast (our choice)

# ---- sections below are owned by the areas that consume them ----
export:
  # flycast export-motive: a simulation as a synthetic Motive CSV export.
  format_version: "1.25"   # quoted; "1.25" = Motive 3.2 (our lab's), "1.23" = Motive 2.3 (late)
  units: mm                # Length Units of the file: mm (Millimeters) or m (Meters); our choice
  rate_hz: 120.0           # capture = export frame rate [Hz]: the paper's capture rate (section 6.1)
  noise_mm: 0.1            # Gaussian noise sd per coordinate [mm]: the accuracy the paper states (6.1)
  seed: 0                  # seed of the noise generator (numpy PCG64): same seed, same bytes
  yaw_deg: 30.0            # casting plane yaw about world +Y [deg] (+ turns cast +x toward -Z);
                           #   our choice: off-axis, so readers must fit the plane, not assume it
  interpolation: cubic     # resampling of the 1 ms steps: cubic (spline) or linear; linear errs
                           #   ~0.5 mm at the tip of the table1 cast (io/_motive_writer.py docstring)
  origin_m: null           # shoulder in the world [m], [x, y, z]; null: [0, arm.shoulder_height_m, 0]
  stations: null           # rod markers: Jk, tip, or fractions of the rod length (0.5 -> Rod:S050);
                           #   null: J0 ... J(n-1) and the tip (Rod:J0 ... Rod:J4, Rod:Tip)
  arm_markers: true        # add Arm:Shoulder and Arm:Elbow (the wrist is Rod:J0)
  rigid_body_handle: false # add a "Handle" rigid body (quaternion + position of the handle link)
  gaps: []                 # occlusions, "NAME@T_START-T_END" [s], e.g. "Rod:Tip@0.9-0.95"

tracks:
  # flycast analyze: from a take to the 2-D rod track (flycast_analysis/analysis/_tracks.py).
  tip_marker: null         # tip marker name; null: the first marker named like *tip*, else
                           #   tip_fallback decides (the track JSON says what was chosen)
  tip_fallback: refuse     # no tip given and no marker named *tip*: refuse the take (reason
                           #   "no rod tip marker: ... found: ..."), or farthest: the marker
                           #   farthest from the others (heuristic; a warning in the tables and
                           #   the report). Our choice: refuse, since a take that lost its tip
                           #   marker otherwise gives another marker's amplitudes
  handle_markers: null     # [butt, far end] of the rigid handle link (J0, J1); null: automatic
  handle_rigid_body: null  # rigid body whose local +X is the handle axis; exclusive with the above
  max_gap_s: 0.05          # longest gap filled by cubic interpolation [s]: 6 frames at 120 Hz
                           #   (our choice); longer gaps stay NaN and are flagged
  lowpass_hz: null         # zero-phase Butterworth cut-off on marker positions [Hz]; null = off
  up_axis: "Y"             # world up axis of the take (Motive default Y; "Z" for Z-up exports)

analysis:
  # flycast analyze: RSP, second-order model, residual-vibration metrics (analysis/_pipeline.py).
  method: free             # identification: free (the free decay after the arm stop, the default:
                           #   it reads the rod's zeta on shaped takes too, 0.0108-0.0122 against the
                           #   rod's 0.011), nls, pencil or paper (a record after the RSP, section
                           #   4.2; the nominal take's zeta 0.0099, or 0.0225 on a 2.8 s take)
  fit_window_s: 1.0        # identification record after the RSP for nls, pencil, paper [s]: ~1.8
                           #   cycles of the 1.8 Hz first mode of the Table 1 rod (our choice)
  window_s: 1.2            # peak-to-peak window W [s]: 2 s recorded - 0.8 s cast (paper 6.2; our reading)
  shaping_interval_s: 0.5  # T of the arm-stop fallback t_RSP + T [s]: ~1 damped period (our choice)
  min_bend_deg: 3.0        # a cast must bend the rod at least this much [deg] (our choice)
  arm_stop_threshold_rad_s: 0.05  # handle angular speed below which the arm has stopped [rad/s]:
                           #   13x the 3.8e-3 rad/s noise sd of 0.1 mm marker noise (analysis/_events.py)
  arm_stop_smooth_s: 0.1   # Savitzky-Golay derivative span of that speed [s] (our choice)
  arm_stop_hold_s: null    # the speed must stay low this long [s]; null: until the record end
  # Plausibility of a take (analysis/_plausibility.py): each check refuses the take (a rejected
  # trial) naming the measured value, the key and the likely fix; none corrects it silently.
  max_rate_mismatch: 0.01  # largest |Export Frame Rate / Time-column rate - 1| [-]: the Time
                           #   column, even rounded to 1 ms (1.23), gives the rate to 3e-6 on a 2 s
                           #   take, 4e-5 on 0.5 s; the closest standard rates, 240/250 Hz, differ
                           #   by 4 %. Measured: 100 Hz in the header of 120 Hz data gives f_d
                           #   1.50 Hz for 1.80
  rod_length_tolerance: 0.2  # relative tolerance of the rod measured when straight (95th
                           #   percentile of the butt-to-tip chord) against rod.length_mm [-], and
                           #   of the handle (rod.length_mm[0]) that holds the handle markers.
                           #   Simulated casts (nominal, shaped) give 0.9995-1.0001 of the rod;
                           #   0.2 leaves room for markers set off the butt or the tip, and still
                           #   refuses a unit error (x 10 to x 1000) and a tip marker mid-rod
                           #   (0.5) or on the handle (0.12)
  max_out_of_plane_m: 0.05 # largest RMS distance of the rod markers from the vertical casting
                           #   plane [m]: 0.1 mm marker noise gives 0.0001 m; the wrong up axis
                           #   0.61-0.70 cos(yaw) m (0.54-0.65 m at the export's 30 deg yaw;
                           #   within 4 deg of yaw 90 it passes, and moves the numbers < 0.3 %);
                           #   a plane tilted 1 deg from vertical 0.013-0.015 m, so 0.05 admits
                           #   ~3.5 deg (benchmarks/diag_plausibility.py prints these numbers)
  max_stroke_pause_s: 0.15 # longest pause of the handle inside one cast (its speed below
                           #   arm_stop_threshold_rad_s) [s]; two strokes with a longer pause are
                           #   two casts. Measured: a shaped cast's wrist correction (the rebound)
                           #   pauses <= 0.025 s (18 flycast shape --simulate files); a forward
                           #   and a back cast back to back pause 0.32 s

shaping:
  # Trajectory shaping of section 4 (flycast_analysis.shaping).
  m: 8                  # Bernstein degree, m + 1 coefficients (eq. 18). Not in the paper: our
                        # choice. At T = 0.25 s, f_n = 1.5 Hz the cost is within 0.2 % (paper rows)
                        # / 5 % (velocity row) of m = 16, and the equilibrated KKT condition
                        # number is 2e5 (it grows ~x16 per 2 degrees; m >= 20 is refused).
  lambda_0: 1.0e-3      # weight on |u|^2 (eq. 21), Table 1 (minus sign of the exponent restored)
  lambda_1: 1.0e-4      # weight on |D1 u|^2, Table 1
  lambda_2: 1.0e-6      # weight on |D2 u|^2, Table 1
  gamma_in: 0.7         # input gain of eq. 10 [1]; the paper sweeps it (Fig. 8) but gives no
                        # value. Ours: the best of the default 15 x 15 sweep at n_max = 3
                        # (flycast study sweep: 0.442 m, on a valley beta ~ gamma_in - 0.2)
  beta: 0.486           # gain on the correction (eq. 26) [1]; the sweep's best, with gamma_in
  interval_reading: period_multiple   # T = t_end - t_s (fixed_end) or T = period_multiple * 2 pi /
                                # omega_d (period_multiple); the paper leaves T open: our two
                                # readings. Measured (flycast study iterations/sweep): only
                                # period_multiple reproduces Table 2's trend on our rod
  t_end_s: 0.8          # fixed end of the interval (fixed_end) [s]: the cast end, section 5.1
  period_multiple: 1.0  # T in damped periods (period_multiple) [1]: our choice
  n_max: 3              # shaping iterations (section 4.6); Table 2's best
  terminal: paper       # constraint rows for the studies: paper (x(T) = 0 only), velocity (also
                        # zero wrist velocity at t_s + T), velocity+acceleration (also u_corr'(T) = 0)
  robot_terminal: velocity   # the same for trajectories written for the robot
  quadrature: trapezoid # trapezoid (the paper's eq. 23 on the grid) or exact (piecewise-linear
                        # nominal, Gauss-Legendre for the polynomial correction)
  grid_dt_s: 0.001      # discretisation step h of section 4.5 [s]: the paper's 1 ms
  design: paper         # correction rows for the studies: paper (x(T) = 0, eqs. 23-25) or robust
                        # (also d x(T)/d omega_n = 0 and its velocity twin; shaping/_robust.py).
                        # The Table 2 study keeps the paper's design
  robot_design: robust  # the same for trajectories written for the robot (robust: it keeps more of the
                        # reduction on a rod off its model; docs/robustness.md)
  robust_order: 2       # highest frequency derivative zeroed by the robust design (1 or 2).
                        # Measured (robust iterations, Table 1 rod): order 1 stalls at 93 % (T = 2
                        # periods) or is less robust; order 2 with T = 3 periods reaches 97.7 % at n = 3
  robust_period_multiple: 3.0   # T in damped periods for the robust design [1] (period_multiple
                        # reading): insensitivity is bought with interval length.
                        # Measured: 2.0 -> 89-93 %, 2.5 diverged at n = 2, 3.0 -> 97.7 % at n = 3
  robust_x0: model_delta   # how the robust rows treat the state at the RSP: fixed, model (the
                        # linear model's d x0 / d omega_n, scaled to the measured x0) or model_delta
                        # (its delta part only). Heuristic, measured on +-10 % rods: the model gets
                        # d delta0 / d omega right (+0.149 / -0.136 vs +0.171 / -0.134 rad) but the
                        # sign of d delta_dot0 / d omega wrong; model_delta: 97.7 % at n = 3 vs fixed 95.9 %

loop:
  # The lab's loop (flycast_analysis.iteration): play iteration k's robot file
  # (results/trajectories/{cast}_iter{k}.csv; k = 0: the commanded cast), record the takes
  # next_trials.csv lists, run again: the next file is designed from the takes.
  update: twin            # paper (the paper's KKT step from the identified model, section 4.6),
                          # ilc (the robust KKT design, then increments from the measured residual)
                          # or twin (a nonlinear twin calibrated to the takes; the default: the only
                          # one of the three measured to converge on rods the config does not describe)
  repeats: 2              # takes of each iteration's file (the twin's two probes come on top)
  worse_by_points: 1.0    # an iteration measuring more than this many points (percent of iteration
                          # 0's peak-to-peak) above the best before it is refused, and the next file
                          # steps back from the best [%]
  step_back: 0.5          # after a refused iteration the next file is the best plus this fraction of
                          # the refused step (its square after two refusals, ...) [1]
  correction_max_deg: null        # bound on the wrist correction |theta_w - theta_w,commanded| [deg];
                                  # null: only the joint limits (flycast study budget shows the trade)
  correction_rate_max_deg_s: null # bound on the correction's rate [deg/s]; null: only the limits
  twin:
    period_multiple: 2.0   # correction length T in the twin's damped periods [1] (1 period: 85 %
                           # nominal, 82-84 % at +-10 % on the Table 1 rod; 2 periods: 93 %, 89-95 %)
    band_pct: 10.0         # probes play a file 1 -/+ band/100 times as fast: rods off by -/+ band [%]
    band_reading: stiffness  # what the design plays for the off-nominal members on the twin: time
                           # (the probes' time scaling) or stiffness (twins whose first mode is off by
                           # -/+ band; measured 89 / 98.9 / 93 % against time's 90 / 99.1 / 85 % at
                           # -10 / 0 / +10 %)
    nominal_weight: 3.0    # weight of the file itself against each probe [1]
    design_evaluations: 30 # twin simulations (of each member) the first design may spend
    update_evaluations: 10 # ... each later update
    calibration_evaluations: 60  # ... the calibration of the twin's stiffness and damping
    calibration_max_rms_m: 0.08  # largest RMS miss of the calibrated twin's tip (relative to the
                           # butt) on iteration 0's takes [m]; above it the calibration is refused.
                           # Measured: 0.017-0.028 m on rods off by 10-25 % with +-1 % take-to-take
                           # variation; 0.65-0.80 m before calibration
    calibration_prior_log_sd: 0.15  # prior sd of each joint's log stiffness scale around the
                           # uniform one [1]: without it the tip joints follow the take-to-take
                           # variation (tip-link rod fitted at x1.76 on joint 3; 95-97 % at
                           # iterations 1-3); with 0.15: 98.7-99.2 % on rods off by 10-25 %

limits:
  # Joint limits a written robot trajectory must respect (flycast_analysis.io).
  # PLACEHOLDERS for a lightweight robot arm, not from the paper: a lab must set its own.
  # Angles are in the arm's configured reading (arm.angle_reading).
  # jerk_max_deg_s3: largest |jerk| [deg/s^3]; the acceleration may change by at most
  # jerk_max x (1 / controller_rate_hz) between rows (check-trajectory). Also PLACEHOLDERS, set
  # ~4x above what the package's KKT-designed files need (measured, period_multiple reading, casts
  # table1, forward, back, iterations 0-5, robot_terminal velocity and velocity+acceleration):
  # shoulder 15,600, elbow 23,400, wrist 248,000 deg/s^3. The twin design's files (studies.
  # robust_iteration: twin, the default of flycast shape --simulate with robot_design robust) need
  # up to 442,500 deg/s^3 at the wrist (table1 iterations 1-5, forward and back 1 and 3), 2.3x
  # below the wrist limit. The fixed_end reading (T ~ 0.2 s) needs 1.0e6-3.8e6 deg/s^3 at the
  # wrist and is refused.
  controller_rate_hz: 1000   # sample rate of written trajectories [Hz]: the paper's 1 ms step
  shoulder:
    angle_min_deg: -30.0
    angle_max_deg: 200.0
    velocity_max_deg_s: 720.0
    acceleration_max_deg_s2: 20000.0
    jerk_max_deg_s3: 1.0e+5
  elbow:
    angle_min_deg: -30.0
    angle_max_deg: 200.0
    velocity_max_deg_s: 720.0
    acceleration_max_deg_s2: 20000.0
    jerk_max_deg_s3: 1.0e+5
  wrist:             # wider: the robot's shaped files (robust design with the twin iteration,
                     # iterations 1-5 of `flycast shape --simulate` on table1, 1 and 3 on forward and
                     # back) reach -6.6..204 deg, 528 deg/s and 5,090 deg/s^2 at the wrist (the Table 1
                     # cast's own peaks: 0..155 deg, 449 deg/s, 3,400 deg/s^2); a lab sets its own
                     # arm's limits here
    angle_min_deg: -90.0
    angle_max_deg: 270.0
    velocity_max_deg_s: 1080.0
    acceleration_max_deg_s2: 36000.0
    jerk_max_deg_s3: 1.0e+6

robot:
  # flycast export-trajectory: a trajectory file as the robot controller takes it
  # (flycast_analysis/io/_robot_export.py). The file holds, per joint,
  #   controller angle = sign * (angle - zero_offset)     [rad; rates, accelerations: sign * rate]
  # with the angle in `convention` (converted from the file's own, arm.angle_reading). Our
  # defaults: a controller of joint angles, zero where the package's angles are zero, same sense.
  joint_names: [shoulder, elbow, wrist]   # the controller's joint names, shoulder first (ROS 2
                           #   joint names: a letter or _, then letters, digits, _ . / -)
  convention: joint        # joint: relative joint angles (elbow from the upper arm, wrist from the
                           #   forearm); link: absolute link angles from the horizontal
  zero_offsets_deg: [0.0, 0.0, 0.0]   # angle in `convention` at which the controller reads 0 [deg]
  signs: [1, 1, 1]         # 1: counter-clockwise positive (as the package), -1: the other way
  rate_hz: null            # controller sample rate to resample to [Hz]; null: limits.controller_rate_hz
  home_deg: [0.0, 0.0, 0.0]   # the controller's angles at home [deg], start of the move-to-start
  move_to_start_s: 0.0     # smooth rest-to-rest move from home to the first row [s]; 0: none. A
                           #   duration too short for the limits is lengthened (and said so)

studies:
  # Simulation studies of section 5 (flycast_analysis.studies, flycast study ...).
  cast: table1                 # the Table 1 lifting cast (section 5.1)
  n_max: 5                     # Table 2: n_max = 0 ... 5
  peak_to_peak_reading: arm_stop   # reported peak-to-peak: arm_stop (window_s from the arm stop,
                               # as the analysis pipeline) or rsp (RSP to record end); both are
                               # always computed. Measured: only arm_stop can fall near Table 2
  peak_to_peak_window_s: 1.2   # window from the arm stop [s]: 2 s record - 0.8 s cast (our reading)
  sysid_method: nls            # identification on the simulated tip (nls, pencil, paper)
  sysid_rate_hz: 120.0         # the simulated lag deflection is subsampled to this rate [Hz] for
                               # the fit: the paper's camera rate; keeps the pencil's SVD cheap
  x0_source: fit               # model state at the RSP: the fit's (delta0, delta_dot0) or measured
  fit_start: rsp               # identified record starts at the RSP (paper) or the arm stop
  fit_window_s: 0.8            # identified record length from its start [s] (0: to the record
                               # end). Section 4.2 models y(t) on [t_s, t_s + T]; T is one damped
                               # period (0.50-0.55 s) here. Measured: 0.8 s (1.5 periods) gives
                               # Table 2's trend; 0.6 s stops at 72 %, the whole record zig-zags
  sweep_n_gamma: 15            # Fig. 8 grid (at least 15 x 15 to resolve its valley)
  sweep_n_beta: 15
  sweep_gamma_range: [0.2, 1.2]    # gamma_in axis [1]: our choice (the paper gives no values)
  sweep_beta_range: [0.1, 1.0]     # beta axis [1]: our choice
  sweep_n_max: 3               # section 5.3.1: three iterations
  workers: 2                   # sweep worker processes
  terminal_angle_scales_deg: [60.0, 70.0, 80.0, 90.0, 100.0, 110.0, 120.0]   # theta_w,scale, Fig. 9
  terminal_angle_n_max: 3      # shapings per terminal-angle case
  rebound_n_max: 3             # section 5.4: n_max = 3
  robust_iteration: twin       # how shaping.design: robust iterates in the studies: ilc (the
                               # linear model's increment from the measured residual, one take per
                               # iteration) or twin (a nonlinear chain calibrated to the takes; the
                               # loop's twin update, flycast_analysis.iteration)
  twin_model_error_pct: 15.0   # the studies' twin starts from the rod section with masses,
                               # inertias and stiffnesses off by +/- this alternately [%]: in a
                               # study the rod section is the truth, and a lab's model never is
                               # (0: an exact model). The twin's own settings: loop.twin
  rebound_threshold_rad_s: 0.25  # least rise of the handle rate from its first minimum after
                               # the RSP to the next maximum that counts as a rebound [rad/s]
                               # (heuristic: 3 % of the 7.8 rad/s peak; round-off is ~1e-9)
  montecarlo:                  # flycast study montecarlo: the robot's design (the robust design
                               # iterated by robust_iteration), ZVD and EI played unchanged on n rods
                               # drawn here; each rod scales every k, every c, every m (with its I)
                               # and every link length (with its centre of mass) by one factor per
                               # group; the reduction per rod is against the unshaped cast on it
    n: 1000                    # rods drawn [count] (<= 100000; 1000 rods: ~4000 casts)
    seed: 2026                 # seed of the draws (the same seed, the same rods)
    iterations: 1              # iterations of the robot's loop whose file is played (>= 1; the
                               # robustness study's twin_1; twin_n is within 1 point of it)
    # per group: range_pct [%] is the half-width of a uniform factor 1 + r U(-1, 1) (<= 90) or the
    # standard deviation of a normal one 1 + r Z, Z truncated at 3 sd (<= 30): factors stay > 0.1.
    # Our choice, not the paper's: a rod a lab might mount, +-10 % stiff, damping +-50 %
    stiffness: {range_pct: 10.0, distribution: uniform}
    damping: {range_pct: 50.0, distribution: uniform}
    mass: {range_pct: 5.0, distribution: uniform}
    length: {range_pct: 2.0, distribution: uniform}

workflow:
  # The Snakemake workflow (snakemake --cores 2): what it runs on and what it makes. Checked
  # against workflow/schemas/config.schema.yaml (types) after it is merged over these defaults.
  raw_dir: data/raw               # the lab's takes: every *.csv (Motive) and *.c3d here is one take
  trials_sheet: config/trials.tsv # optional per-take metadata (*.tsv); this default may be missing
  casts: [forward, back]          # the casts the lab runs (presets of the casts section; section 6.1)
  synthetic:                      # the bundled simulator playing the lab, when raw_dir is empty
    enabled_when_no_raw: true     # false: an empty raw folder plans the lab's first takes instead
    seed: 2026                    # base seed of each take's rod perturbation and marker noise
    rod_perturbation_frac: 0.02   # +-2 % on each k, c, m per take [-]: a rig's take-to-take variation
    noise_mm: 0.1                 # marker noise sd [mm] (the paper's stated accuracy)
    format_version: "1.25"        # Motive 3.2 CSV
    units: mm
  synthetic_iterations: 3         # iterations of the loop the simulator plays (takes of files 0...3)
  shaping: true                   # design each cast's next robot file (the loop)
  studies: true                   # the simulation studies (Table 2, Figs. 6-10, robustness)
  study_names: [fig6, iterations, sweep, terminal-angle, rebound, robustness, budget, montecarlo]
  analyze_batch: auto             # takes per analysis job: auto = one each up to 16, else ~16 jobs
  sweep_chunks: 8                 # jobs the Fig. 8 sweep is split into (same numbers for any value)

