# Pace: lateral legs in phase. Thesis Tables 4.1–4.3, 5.1.
name: pace
source: thesis Tables 4.1, 4.2, 4.3, 5.1
frequency: {stance: 1.3, swing: 1.3}
amplitude:
  stance: {roll: 0.0, pitch: 0.0, yaw: 0.0, shoulder: 0.0, hip: 0.175, knee: 0.0}
  swing: {roll: 0.0, pitch: 0.0, yaw: 0.0, shoulder: 0.025, hip: 0.175, knee: 0.52}
offset:
  hip: -0.087
phase_lags_pi: [0, 0, 0,  1.5, 1.5, 0.5, 0.5,  1, 1, 0, 0,  1.5, 1.5, 0.5, 0.5]
