# Turning right (thesis §4.5): the trot with a spine yaw offset X_3 = 0.2 rad (negative turns
# left, positive right; within ±0.3 rad). The offset's size is assumed.
name: turning_right
source: thesis §4.5; offset size assumed
frequency: {stance: 1.0, swing: 1.0}
amplitude:
  stance: {roll: 0.087, pitch: 0.0, yaw: 0.087, shoulder: 0.0, hip: 0.175, knee: 0.0}
  swing: {roll: 0.087, pitch: 0.0, yaw: 0.087, shoulder: 0.025, hip: 0.175, knee: 0.4}
# knee swing 0.4 rad, not the thesis's 0.16: on our model 0.16 lifts the swing foot too little and
# it scuffs forward, pushing the robot back (measured, 4 s trot: 0.21 m at 0.16, 0.41 m at 0.4).
offset:
  hip: -0.087
  yaw: 0.2
phase_lags_pi: [0, 0, 1.5,  1, 0, 0, 1,  0.5, 1.5, 1.5, 0.5,  1, 0, 0, 1]
