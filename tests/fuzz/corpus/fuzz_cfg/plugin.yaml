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
  plugin:
    path: pd_strain.so
    params: {kp1: 1.2, ks1: "250", note: 'a "quoted" one'}
    max_bad_outputs: 5
    max_step_share: 0.25
  type: plugin
  feedback: hub
  joints:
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
