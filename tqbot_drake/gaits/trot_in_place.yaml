# Trot in place ("spot trot"): μ = π/2 turns the hip trajectory into stepping on the spot.
# Thesis Tables 4.1, 4.2; its frequency is not tabulated: trot's 1 Hz (assumed).
name: trot_in_place
source: thesis Tables 4.1, 4.2; frequency assumed (trot's)
frequency: {stance: 1.0, swing: 1.0}
amplitude:
  stance: {roll: 0.0, pitch: 0.0, yaw: 0.0, shoulder: 0.0, hip: 0.0, knee: 0.0}
  swing: {roll: 0.0, pitch: 0.0, yaw: 0.0, shoulder: 0.0, hip: 0.15, knee: 0.5}
phase_lags_pi: [0, 0, 0,  0, 0, 0, 0,  1, 0, 0, 1,  0, 1, 1, 0]
stance_phase_offset_pi: 0.5
