# paper-lqr.yaml - the paper's rig under state feedback at the paper's own
# 10 ms: a steady-state Kalman filter on the observer model (both encoders,
# both gauges) and a discrete LQR on its estimate, designed at init from
# this file (model/lqgdesign.c, docs/closed-loop.md), moving both hubs to
# the paper's open-loop end angles, -0.50 and +0.35 rad, by setpoint steps.
#
#   flexrig check config/paper-lqr.yaml        # prints the design
#   flexrig run config/paper-lqr.yaml
#   flexrig run config/paper-lqr.yaml --set rig.payload.mass_kg=0.1
#
# The design follows rig.payload: each payload gets its own gains, so the
# preset covers 0..0.1 kg as long as the payload is right.  One the config
# does not know: identify it first (docs/closed-loop.md, "Payload").

name: paper-lqr

rig:
  links:
    - length_m: 0.5
      mass_kg: 0.08
      flexural_rigidity_Nm2: 1.40
      hub_inertia_kgm2: 1.46e-3
      gauge_position_m: 0.10
      thickness_m: 2.0e-3
    - length_m: 0.5
      mass_kg: 0.05
      flexural_rigidity_Nm2: 0.482
      hub_inertia_kgm2: 0.60e-3
      gauge_position_m: 0.10
      thickness_m: 1.49e-3
  hub2_mass_kg: 0.155
  payload:
    mass_kg: 0                        # kg: the design is made for this payload
    inertia_kgm2: 0
  drive:
    - gain_Nm_per_V: 1.298
    - gain_Nm_per_V: 0.646

model: {}                             # the observer: 2 modes per link

loop:
  period_ms: 10                       # ms: the paper's own period
  duration_s: 4                       # s

backend:
  type: sim
  bridges:
    - { m_per_V: 4.444e-3, offset_V: 0 }
    - { m_per_V: 5.966e-3, offset_V: 0 }

# The Kalman filter: measurement noise from the encoders' resolution and
# the bridges' noise (the defaults: 0.91 mrad, 4.5 and 6.0 um); process
# noise a white torque at each hub and a white force at each tip.
estimator:
  type: kalman
  torque_noise_Nm: [0.02, 0.01]       # N m, 1 sigma per period
  tip_force_noise_N: [0.05, 0.05]     # N
  divergence_sigma: 50                # an innovation beyond 50 sigma ...
  divergence_s: 0.1                   # ... for 0.1 s trips the rig
  # the sim counts whole edges from one at the start, floor(theta * 2000 / 2 pi):
  # a count of k means the angle lies in [k, k + 1) counts, at k + 0.5 on average
  encoder_offset_counts: 0.5

# The LQR, designed on the rigid motion and the two lowest coupled modes
# (11.1 and 12.5 Hz): the two-mode model puts link 2's upper mode at 42 Hz
# where the rig has 35 Hz, near the 50 Hz Nyquist limit, and feeding it
# back destabilised the finer plant.  Weights are sizes that cost alike;
# the volts' change at 0.02 V/s rolls the command off above the rigid
# motion, which keeps the loop clear of the modes when the rig is not its
# model (gain margin x1.7 at joint 1, where 0.15 V/s left x1.2), and each
# step passes through a reference model that takes 1.6 s to the 2 % band,
# so the step does not bend the links to the supervisor's limit
# (docs/closed-loop.md, "Robustness").
control:
  type: lqr
  feedback: hub
  design_modes: 2
  lqr:
    angle_rad: [0.015, 0.012]         # rad
    hub_rate_rad_per_s: [0.04, 0.04]  # rad/s
    tip_deflection_m: [0.002, 0.002]  # m
    tip_rate_m_per_s: [0.02, 0.02]    # m/s
    volts_V: [0.3, 0.3]               # V
    volts_rate_V_per_s: [0.02, 0.02]  # V/s: rolls the command off above the rigid motion
    max_pole_radius: 0.999            # per tick, on the observer model
    payload_margin: 0
    # integral action on the tracked angle: a bearing's stick, a drive's
    # offset or a wrong gain leave no error at rest (docs/closed-loop.md,
    # "Offset-free"); the integral takes the error clipped to +/-3 mrad,
    # and holds while a command is at its limit
    integral_rad_s: [0.004, 0.004]    # rad s
    integral_band_rad: 0.003          # rad
    # the setpoints' reference model: a step reaches its 2 % band in 1.6 s
    # with no overshoot and no jump in torque (docs/closed-loop.md,
    # "Reference prefilter")
    prefilter_s: 1.6                  # s
  joints:
    - limit_V: 0.5                    # V
    - limit_V: 0.5

profile:
  joints:
    - type: step                      # joint 1: hub-angle setpoint
      target_rad: -0.50               # rad
      start_s: 0.1                    # s
    - type: step                      # joint 2, relative to link 1
      target_rad: 0.35                # rad
      start_s: 0.1                    # s
