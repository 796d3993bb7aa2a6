# `tqbot feedback-probe --base trot_rough_all --candidates configs/swing_lift_candidates_2.yaml`:
# the second round (docs/learning.md): smaller front-knee lifts than the first round's, and the
# spine's pitch offset, which moves the swing lift between the front feet and the rear ones on
# flat ground (trot_rough_all holds +0.15 rad there: front 1.4 cm, rear 3.7 cm; 0.05: front
# 2.1, rear 3.2 cm: 90th percentiles of the swing samples from 3 to 8 s of a flat trot in Drake).
spine_pitch_off-0.05: {spine_pitch: {offset: -0.05}}
spine_pitch_off-0.1: {spine_pitch: {offset: -0.1}}
front_knee_swing_amp+0.05: {front_knees: {swing_amplitude: 0.05}}
front_knee_amp+0.05: {front_knees: {amplitude: 0.05}}
spine_pitch_off-0.1_front_knee_swing_amp+0.05: {spine_pitch: {offset: -0.1}, front_knees: {swing_amplitude: 0.05}}
