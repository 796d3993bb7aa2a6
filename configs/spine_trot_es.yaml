# The ES run of spine-trot: the spine's offsets, amplitudes and phases as a linear function
# of the commanded speed, on top of the library trot's own spine motion.
# tqbot train --task spine-trot --algorithm es --config configs/spine_trot_es.yaml \
#     --scenario aligned --workers 1 --iterations 20
env:
  prior: trot_spine_motion
es:
  population: 8                 # pycma: 4 + 3 ln 18 = 12; 8 halves a generation
  sigma0: 0.3
  episodes_per_candidate: 4     # commands stratified over the range, one per quarter
  episode_s: 10.0
  inputs: {spine: [command]}    # 9 x 1 + 9 = 18 parameters
  fitness: {spine: tracking}
  fall_penalty_m: 1.0
