# Backward trot (thesis §4.5): the hip phases of the left and right legs swapped (in a trot this
# is every hip shifted by π), everything else as the forward trot. Our reading (assumed): μ = π
# keeps each leg's stance/swing timing, so the knees still lift in swing while each hip now
# swings its foot backward in swing and pushes it forward in stance.
name: backward_trot
source: thesis §4.5 (swap of hip phases); μ = π assumed
frequency: {stance: 1.0, swing: 1.0}
amplitude:
  stance: {roll: 0.087, pitch: 0.0, yaw: 0.087, shoulder: 0.0, hip: 0.175, knee: 0.0}
  swing: {roll: 0.087, pitch: 0.0, yaw: 0.087, shoulder: 0.025, hip: 0.175, knee: 0.4}
# knee swing 0.4 rad, not the thesis's 0.16: on our model 0.16 lifts the swing foot too little and
# it scuffs forward, pushing the robot back (measured, 4 s trot: 0.21 m at 0.16, 0.41 m at 0.4).
offset:
  hip: -0.087
phase_lags_pi: [0, 0, 1.5,  1, 0, 0, 1,  1.5, 0.5, 0.5, 1.5,  1, 0, 0, 1]
stance_phase_offset_pi: 1.0
