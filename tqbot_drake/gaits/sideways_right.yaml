# Sideways to the right: sideways_left with every shoulder half a cycle later, so each foot
# steps the other way (with the diagonal support pattern, the thesis's "swap the left and right
# shoulder phases" would leave them unchanged: LF and RF already share a phase).
name: sideways_right
source: thesis §4.5; adapted as sideways_left (measured)
frequency: {stance: 1.0, swing: 1.0}
amplitude:
  stance: {roll: 0.0, pitch: 0.0, yaw: 0.0, shoulder: 0.15, hip: 0.0, knee: 0.0}
  swing: {roll: 0.0, pitch: 0.0, yaw: 0.0, shoulder: 0.15, hip: 0.0, knee: 0.3}
phase_lags_pi: [0, 0, 0,  1.5, 0.5, 1.5, 0.5,  0.5, 1.5, 1.5, 0.5,  0.5, 1.5, 1.5, 0.5]
