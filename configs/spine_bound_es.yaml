# The ES run of spine-bound: the bound has no spine motion of its own (gaits/bound.yaml), so
# the learner starts at the still spine.
# tqbot train --task spine-bound --algorithm es --config configs/spine_bound_es.yaml
es:
  population: 12
  sigma0: 0.3
  episodes_per_candidate: 4
  episode_s: 10.0
  inputs: {spine: [command]}
  fitness: {spine: tracking}
  fall_penalty_m: 1.0
