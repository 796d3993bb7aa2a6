# Sideways to the right: sideways_left with the left and right shoulder phases swapped.
name: sideways_right
source: thesis §4.5; amplitudes and frequency assumed
frequency: {stance: 1.0, swing: 1.0}
amplitude:
  stance: {roll: 0.0, pitch: 0.0, yaw: 0.0, shoulder: 0.1, hip: 0.0, knee: 0.0}
  swing: {roll: 0.0, pitch: 0.0, yaw: 0.0, shoulder: 0.1, hip: 0.0, knee: 0.3}
phase_lags_pi: [0, 0, 0,  1.5, 0.5, 0.5, 1.5,  0.5, 1.5, 0.5, 1.5,  1, 0, 1, 0]
