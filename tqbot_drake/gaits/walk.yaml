# Lateral-sequence walk (swing order LR → LF → RR → RF). Tables 4.1–4.3 and 5.1 of the thesis.
name: walk
source: thesis Tables 4.1, 4.2, 4.3, 5.1; hip amplitude adapted (measured)
# Hip amplitude 0.25 rad, not the thesis's 0.35: with 0.35 our robot tips over in roll after
# 5.1 s (leg kd 4.5); with 0.25 it walks 2.42 m in 20 s (measured).
frequency: {stance: 0.4, swing: 1.6}   # [Hz]
amplitude:                              # [rad]
  stance: {roll: 0.044, pitch: 0.0, yaw: 0.044, shoulder: 0.0, hip: 0.25, knee: 0.0}
  swing: {roll: 0.044, pitch: 0.0, yaw: 0.044, shoulder: 0.025, hip: 0.25, knee: 0.52}
offset:                                 # [rad]
  hip: {LF: 0.175, RF: 0.175, LR: -0.26, RR: -0.26}
  knee: {LF: -0.349, RF: -0.349, LR: -0.175, RR: -0.175}
# Oscillators 1..15 (roll, pitch, yaw, shoulders, hips, knees; legs LF LR RF RR), units of π.
phase_lags_pi: [0, 0, 1.5,  1, 1.5, 0, 0.5,  0.5, 1, 1.5, 0,  1, 1.5, 0, 0.5]
