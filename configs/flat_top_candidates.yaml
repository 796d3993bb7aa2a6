# `tqbot feedback-probe --base trot_rough_all --flat-top knee=K --candidates
# configs/flat_top_candidates.yaml`: on the trot with flat-topped knee swings (tqbot_drake.cpg:
# the knee held near its top for most of the swing), the two changes that moved the lift
# between the body's ends on the cosine knee (docs/learning.md): the spine's pitch offset
# (trot_rough_pitch) and the rear knees' swing amplitude.
spine_pitch_off-0.1: {spine_pitch: {offset: -0.1}}
rear_knee_swing_amp+0.1: {rear_knees: {swing_amplitude: 0.1}}
