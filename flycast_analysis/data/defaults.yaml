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
  # dtheta_i/dt = theta_scale_i / (sqrt(2 pi) sigma_i) exp(-(t - mu_i)^2 / (2 sigma_i^2)).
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
  back:            # the reverse swing between the same end angles (our reading)
    theta0_deg: [30.0, 90.0, 130.0]
    theta_scale_deg: [-20.0, -30.0, -35.0]
    t_end_s: 0.8
    mu_frac: [0.45, 0.50, 0.60]
    sigma_frac: [0.10, 0.10, 0.10]

simulation:
  dt_s: 0.001          # paper: 1 ms
  duration_s: 2.0      # the paper records 2 s from the cast start
  cast: table1

# ---- sections below are owned by the areas that consume them ----
export: {}

tracks: {}

analysis: {}

shaping: {}

limits: {}

studies: {}
