name: seg
rig:
  links:
    - {length_m: 0.5, mass_kg: 0.08, flexural_rigidity_Nm2: 1.40, hub_inertia_kgm2: 1.46e-3, gauge_position_m: 0.10}
    - {length_m: 0.5, mass_kg: 0.05, flexural_rigidity_Nm2: 0.482, hub_inertia_kgm2: 0.60e-3, gauge_position_m: 0.10}
  hub2_mass_kg: 0.155
  payload: {mass_kg: 0.05, inertia_kgm2: 0.25e-3}
loop: {period_ms: 1, duration_s: 0.5, clock: real, priority: 10}
backend:
  type: can
  can: {interface: vcan0, sync_id: -1, encoders: [{id: 385, byte: 0, format: s32}, {id: 385, byte: 4, format: s32, order: big}]}
  sim: {seed: 7, amp_limit_V: [5, 5], noise_V: 0}
profile:
  joints:
    - {type: bang-bang, amplitude_V: -0.15, switch_s: 0.35, stop_s: 0.70}
    - type: segments
      points: [[0, 0], [0.5, 0.03], [1.0, 0]]
      interp: hold
