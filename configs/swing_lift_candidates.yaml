# `tqbot feedback-probe --base trot_rough_all --candidates configs/swing_lift_candidates.yaml`:
# swing-lift changes per leg pair on top of trot_rough_all (values in rad, added to every
# oscillator of the group; families as SPEC eq. 4.17, swing_* in swing only). On flat ground in
# Drake trot_rough_all lifts its rear feet 3.7 cm but its front feet 1.4 cm (90th percentile of
# a swing's samples); the front knees' swing amplitude raises the front feet (docs/learning.md).
front_knee_swing_amp+0.1: {front_knees: {swing_amplitude: 0.1}}
front_knee_swing_amp+0.15: {front_knees: {swing_amplitude: 0.15}}
front_knee_swing_amp+0.2: {front_knees: {swing_amplitude: 0.2}}
knee_swing_amp+0.1: {knees: {swing_amplitude: 0.1}}
knee_swing_amp+0.15: {knees: {swing_amplitude: 0.15}}
rear_knee_swing_amp+0.1: {rear_knees: {swing_amplitude: 0.1}}
front_knee_amp+0.1: {front_knees: {amplitude: 0.1}}
front_knee_swing_amp+0.15_hip_swing_off-0.1: {front_knees: {swing_amplitude: 0.15}, hips: {swing_offset: -0.1}}
