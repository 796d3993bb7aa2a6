# Issue 29: learned feedback in swing on the blocks, on MuJoCo's fast loop, evaluated in Drake.
# A linear policy on top of the trot_rough_all prior (held: its offsets, amplitudes and phases
# stay constant under the learned swing terms), seeing the body's attitude and rates, the gait
# phase, each leg's stance weight and foot contact.
# tqbot train --task feedback-swing --algorithm es --config configs/feedback_swing_es.yaml \
#     --engine mujoco --scenario configs/randomized.yaml --workers 2 --iterations 1000 \
#     --max-wall 7200 --out policies/feedback_swing
env:
  prior: trot_rough_all
  prior_outside: hold
  observation_extras: [stance_weight, foot_contact]
  # Blocks from 60 % of ±5 cm up: a level up after a generation whose mean policy falls in
  # none of its episodes, down after one where it falls in more than half.
  curriculum: {enabled: true, levels: 5, start_level: 3, promote_forward_m: 0.2}
es:
  population: 16
  # σ₀ 0.05: with 15 unit features an exploration of about ±0.2 action units (±0.06 rad); at
  # 0.3 (measured, 2 generations) most candidates fell (population mean −0.97 against the
  # mean's +0.04), and the ranking was noise (fitness_snr 0.6–0.8).
  sigma0: 0.05
  episodes_per_candidate: 12    # one tile per generation, own starts and headings
  episode_s: 10.0
  # 15 features (roll, pitch; 3 body rates; the gait phase; 4 stance weights; 4 foot
  # contacts) x 24 swing actions + 24 = 384 parameters.
  inputs: {feedback: [attitude, angular_velocity, gait_phase, stance_weight, foot_contact]}
  fitness: {feedback: forward}
  fall_penalty_m: 1.0
