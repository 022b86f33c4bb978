# paper-shaped.yaml - the paper's experiment (config/paper.yaml) with both
# bang-bang commands passed through a ZVD input shaper designed for the
# lowest coupled mode (link 1's, ~11.1 Hz with no payload), from the
# observer model's own frequency and damping at model.pose_theta2_rad.
#
# Run it beside the paper's:
#   flexrig run config/paper.yaml --out runs/plain
#   flexrig run config/paper-shaped.yaml --out runs/shaped
#   flexrig report runs/shaped --baseline runs/plain
# The measured reductions of the residual vibration: docs/shaping.md.
# `--set profile.shaper.type=zv` (or ei) for the other shapers.
#
# paper.yaml - the rig and experiment of Khairudin et al. (2013), "two-link
# flexible manipulator", with physically consistent parameters.
#
# Check it:    flexrig check config/paper.yaml
# Variations:  flexrig check config/paper.yaml --set rig.payload.mass_kg=0.05
# Every key, unit, default and range: docs/config.md.
#
# Where the numbers come from (paper Table 1, corrected as in
# docs/paper-errata.md, section "Table 1", and docs/model.md):
#   - mass_kg, length_m, hub_inertia_kgm2, hub2_mass_kg and the thickness are
#     Table 1's values.
#   - Table 1's "rho, mass density, kg m^-1" (2666.67, 2684.56) is really the
#     volumetric density of aluminium in kg m^-3; the model uses the per-length
#     density mass_kg / length_m (0.16 and 0.10 kg/m), so rho is not a key.
#   - Table 1's EI (1768.80, 597.87 N m^2) is about 1250 times too large for
#     these strips.  flexural_rigidity_Nm2 here is E*w*t^3/12 with E = 70 GPa:
#       link 1: 70e9 * 0.030 * (2.00e-3)^3 / 12 = 1.40  N m^2
#       link 2: 70e9 * 0.025 * (1.49e-3)^3 / 12 = 0.482 N m^2
#     (set model.stiffness/damping to `paper` to use the paper's own
#     eq. (29)/(30) instead of the consistent modal ones).
#   - Table 1's J_o (m*l^2/4) is the links' own rotary inertia, which the
#     distributed link mass already carries: it is deliberately not a key.
#   - The strain gauges sit 10 cm from the hubs (section 2).
#   - Fig. 4's switching times are not given.  0.42 s / 0.84 s come from
#     Table 2: a rigid arm driven rest to rest by +A for T and -A for T
#     enters the 2 % band at 1.8 T, and the experiment settles at 0.88 s and
#     0.63 s, so T = mean / 1.8 = 0.42 s (tools/calibrate.c,
#     docs/reproduction.md).

name: paper-shaped

rig:
  links:
    # link 1, driven by hub 1 at the base
    - length_m: 0.5                   # m
      mass_kg: 0.08                   # kg
      flexural_rigidity_Nm2: 1.40     # N m^2, E*w*t^3/12 (not Table 1's 1768.80)
      hub_inertia_kgm2: 1.46e-3       # kg m^2, J_h1
      gauge_position_m: 0.10          # m from hub 1
      thickness_m: 2.0e-3             # m
    # link 2, driven by hub 2 at link 1's tip
    - length_m: 0.5                   # m
      mass_kg: 0.05                   # kg
      flexural_rigidity_Nm2: 0.482    # N m^2, E*w*t^3/12 (not Table 1's 597.87)
      hub_inertia_kgm2: 0.60e-3       # kg m^2, J_h2
      gauge_position_m: 0.10          # m from hub 2
      thickness_m: 1.49e-3            # m
  hub2_mass_kg: 0.155                 # kg, M_h2: motor 2 at link 1's tip
  payload:
    mass_kg: 0                        # kg, M_p (Table 1 maximum: 0.1)
    inertia_kgm2: 0                   # kg m^2, J_p (Table 1 maximum: 0.5e-3)
  # The paper gives no gear ratio, torque constant or amplifier gain, so
  # volts -> torque is a calibration: these gains make the bang-bang below
  # reach the paper's zero-payload steady states, -0.50 rad and +0.35 rad
  # (section 4.1), on the model with no payload (docs/model.md, Drive;
  # tools/calibrate.c solves for them).
  drive:
    - gain_Nm_per_V: 1.296            # N m/V, joint 1
    - gain_Nm_per_V: 0.652            # N m/V, joint 2

# The observer model: every key at its default (2 modes per link, consistent
# stiffness, 2 % modal damping, RK4 substeps chosen automatically: 3 at 10 ms).
model: {}

loop:
  period_ms: 10                       # ms: the paper samples at 10 ms
  duration_s: 5                       # s: the paper records 5 s

backend:
  type: sim
  # Bridge calibration, deflection at the gauge per bridge volt: what a
  # static tip-load calibration gives for the sim's bridges (quarter bridge,
  # gauge factor 2.1, 5 V excitation, gain 500): w(x_g)/w''(x_g) =
  # x_g^2 (3l - x_g) / (6 (l - x_g)) = 5.833e-3 m per 1/m of curvature,
  # over 1312.5 V/strain * t/2 (docs/hal.md).
  bridges:
    - { m_per_V: 4.444e-3, offset_V: 0 }   # link 1, t = 2.0 mm
    - { m_per_V: 5.966e-3, offset_V: 0 }   # link 2, t = 1.49 mm

# The bang-bang torque input of section 4 (Fig. 4): +A until switch_s, -A
# until stop_s, then 0 V.  Amplitudes are the paper's; the times are
# calibrated from its Table 2 (see the top of this file).
profile:
  # ZVD: zero vibration with zero slope at the mode, five impulses on the
  # 10 ms period over 0.10 s; the move ends at 0.84 + 0.10 s.
  shaper:
    type: zvd                         # none | zv | zvd | ei
    mode: 1                           # the lowest coupled flexible mode
  joints:
    - type: bang-bang                 # joint 1
      amplitude_V: -0.15              # V
      start_s: 0.0                    # s
      switch_s: 0.42                  # s
      stop_s: 0.84                    # s
    - type: bang-bang                 # joint 2: the same form; its polarity
      amplitude_V: -0.03              # V  is the one that ends at +0.35 rad
      start_s: 0.0                    # s
      switch_s: 0.42                  # s
      stop_s: 0.84                    # s
