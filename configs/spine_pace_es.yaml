# The ES run of spine-pace: the spine's offsets, amplitudes and phases as a linear function of
# the commanded speed, from the still spine. `tqbot spine-probe --task spine-pace` in Drake at
# 1 ms (5° roll and yaw, 8 x 8 phase shifts, one flat 10 s episode each): still 0.217 m/s, the
# middle of the command range (0.11-0.33); roll and yaw shift 0 at 5° 0.312 m/s, the same motion
# negated (both shifts π) 0.039 m/s, 1 fall in the 64 cells: the still spine's phases are
# already the cell to scale, so no prior. Trained in Drake: MuJoCo's still pace goes 0.063 m/s
# (the same grid's pattern, a third of the speed), so the speed it tracks would not carry over.
# tqbot train --task spine-pace --algorithm es --config configs/spine_pace_es.yaml \
#     --workers 2 --iterations 40 --max-wall 3600
env:
  spine_action_scale: {phase: 3.1416}   # ±π: every phase shift is in reach
es:
  population: 8
  sigma0: 0.1
  episodes_per_candidate: 4     # commands stratified over the range, its two ends included
  episode_s: 10.0
  inputs: {spine: [command]}    # 9 x 1 + 9 = 18 parameters
  fitness: {spine: tracking}
  fall_penalty_m: 1.0
