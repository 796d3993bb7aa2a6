# Issue 29, the PPO run: rsl-rl's PPO (legged_gym's recipe: many short rollouts) on MuJoCo's
# fast loop, residual on the trot_rough_all prior (its offsets, amplitudes and phases are
# feedback-full's own actions; the actor's last layer zeroed: iteration 0 is the prior), acting
# on every family and on the legs' swing offsets and amplitudes, seeing each leg's stance
# weight and foot contact; terrain curriculum and domain randomisation on. Evaluated in Drake.
# tqbot train --task feedback-full --algorithm ppo --config configs/feedback_full_ppo.yaml \
#     --engine mujoco --scenario configs/randomized.yaml --envs 32 --workers 2 \
#     --iterations 100000 --max-wall 6000 --out policies/tried/feedback_full_ppo
env:
  prior: trot_rough_all
  observation_extras: [stance_weight, foot_contact]
  curriculum: {enabled: true, levels: 5, start_level: 2, promote_forward_m: 0.3}
ppo:
  num_steps_per_env: 24
  actor:
    # around a prior that already walks, a small exploration (0.2 action units: 0.03 rad of
    # offset, 0.06 rad of swing offset) rather than 0.5
    distribution_cfg: {class_name: GaussianDistribution, init_std: 0.2, std_type: scalar}
