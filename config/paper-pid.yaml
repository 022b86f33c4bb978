# paper-pid.yaml - the paper's rig under closed-loop hub-angle control:
# a PID per joint inside the tick (daemon/servo.c, docs/closed-loop.md)
# moving both hubs to the paper's open-loop end angles, -0.50 and
# +0.35 rad, by setpoint steps.
#
#   flexrig run config/paper-pid.yaml
#   flexrig run config/paper-pid.yaml --set profile.joints.0.type=min-jerk \
#       --set profile.joints.0.move_s=1 --set profile.joints.1.type=min-jerk \
#       --set profile.joints.1.move_s=1
#
# The loop runs at 2 ms, not the paper's 10 ms.  The hubs are light
# against their drives (J_h1 = 1.46e-3 kg m^2 behind 1.296 N m/V): in one
# 10 ms period a hub reaches the rate a volt gives it before the link's
# own inertia takes part, so a rate gain above about 0.05 V s/rad makes
# the loop chatter, and that leaves the arm's rigid motion underdamped
# (over 20 % overshoot and no 2 % settling in 6 s at 10 ms).  At 2 ms the
# same gains settle both steps in 1.2-1.6 s with under 2 % overshoot
# (docs/closed-loop.md has the figures and the payload range).

name: paper-pid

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
    mass_kg: 0                        # kg; the gains hold for 0..0.1 kg
    inertia_kgm2: 0
  drive:
    - gain_Nm_per_V: 1.296
    - gain_Nm_per_V: 0.652

model: {}

loop:
  period_ms: 2                        # ms: see the top of this file
  duration_s: 4                       # s

backend:
  type: sim
  bridges:
    - { m_per_V: 4.444e-3, offset_V: 0 }
    - { m_per_V: 5.966e-3, offset_V: 0 }

control:
  type: pid
  feedback: hub
  joints:
    # rigid inertia about hub 1 ~0.069 kg m^2: kp and kd place the
    # closed-loop rigid pole pair near 0.8 Hz, well below the 11 Hz mode
    - kp_V_per_rad: 1.0               # V/rad
      ki_V_per_rad_s: 0               # V/(rad s): no steady load in a horizontal plane
      kd_V_s_per_rad: 0.45            # V s/rad
      derivative_filter_s: 0.005      # s
      limit_V: 0.5                    # V
    - kp_V_per_rad: 0.6
      ki_V_per_rad_s: 0
      kd_V_s_per_rad: 0.13
      derivative_filter_s: 0.005
      limit_V: 0.5

profile:
  joints:
    - type: step                      # joint 1: hub-angle setpoint
      target_rad: -0.50               # rad
      start_s: 0.1                    # s
    - type: step                      # joint 2, relative to link 1
      target_rad: 0.35                # rad
      start_s: 0.1                    # s
