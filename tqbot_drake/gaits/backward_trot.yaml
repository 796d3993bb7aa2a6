# Backward trot (thesis §4.5): the hip phases of the left and right legs swapped (in a trot this
# is every hip shifted by π), with μ = π so each leg keeps its stance/swing timing (assumed).
# Adapted to our model (measured, 5 s runs): as printed — everything else as the forward trot —
# it walks *forward* 0.4 m and tips over, because the knee's lift timing, not the hip's, sets the
# direction here. With the knees' lags shifted by 3π/2 (the knee now flexes while the hip swings
# the foot back) and the spine's roll and yaw still, it walks backward 0.98 m in 5 s; with the
# spine moving as in the trot it tips over.
name: backward_trot
source: thesis §4.5 (swap of hip phases); μ = π, knee lags and still spine adapted (measured)
frequency: {stance: 1.0, swing: 1.0}
amplitude:
  stance: {roll: 0.0, pitch: 0.0, yaw: 0.0, shoulder: 0.0, hip: 0.175, knee: 0.0}
  swing: {roll: 0.0, pitch: 0.0, yaw: 0.0, shoulder: 0.025, hip: 0.175, knee: 0.4}
offset:
  hip: -0.087
phase_lags_pi: [0, 0, 1.5,  1, 0, 0, 1,  1.5, 0.5, 0.5, 1.5,  0.5, 1.5, 1.5, 0.5]
stance_phase_offset_pi: 1.0
