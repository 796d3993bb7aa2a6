# The learning configuration: environments (actions, commands, rewards) and PPO (rsl-rl-lib).
# `tqbot train --config FILE` layers a YAML file over this one (give only what changes); the
# resolved configuration is saved beside the checkpoints as config.yaml.
env:
  policy_rate_hz: 50.0          # (thesis)
  episode_s: 20.0               # (thesis)
  # Rough ground (feedback tasks): each episode starts at a uniform place within ± start_range
  # of the env's tile centre (x and y) and a heading uniform in ± heading_range; every
  # terrain_redraw_episodes episodes the whole tile is redrawn (about 2 s: tqbot_drake.terrain).
  start_range: 3.0              # [m] (assumed: 20 s of trot covers < 3 m, so the robot stays on
                                # the 12 m tile)
  heading_range: 3.14159        # [rad]
  terrain_redraw_episodes: 16   # measured: a redraw took 2.0 s quiet and 26 s with both cores
                                # busy, against 3-8 s per episode (tqbot_drake.rl.evaluate)
  # a ∈ [-1, 1] (the action space) → feedback F = scale · a, per feedback family [rad]
  # (assumed: offsets and amplitudes up to 0.15 rad, the size of the gait's own amplitudes —
  # hip 0.175, knee 0.4 rad; phase shifts up to ±π/4).
  # The swing families (feedback-swing, feedback-full) act in swing only, on the legs: up to
  # 0.3 rad of extra offset and amplitude while a leg swings (assumed: room to lift a swing
  # foot over a 5 cm step, which the knee's own 0.4 rad swing does not always clear).
  action_scale: {offset: 0.15, amplitude: 0.15, phase: 0.785, swing_offset: 0.3,
                 swing_amplitude: 0.3}
  # The action is prior + learned (residual learning: Silver et al. 2018): the prior is a
  # constant feedback kept as data (tqbot_drake/rl/priors/NAME.json, or a path to such a file:
  # 45 entries F^x, F^r, F^v [rad] and where they came from); `none` is a zero prior. The
  # learned part starts at exactly zero (PPO: the actor's last layer zeroed; ES: parameters
  # start at 0), so iteration 0 is the prior. prior_feedback holds the prior's 45 numbers once
  # resolved (written into every run's config.yaml; leave it null).
  prior: none
  prior_feedback: null
  # A prior's entries outside the task's actions (an amplitude and phase prior under
  # feedback-offset): `refuse` them with their names, or `hold` them — feedback =
  # M·clip(prior_action + learned, -1, 1) + held, the held part constant, so the learned
  # residual acts on the task's family on top of the whole prior.
  prior_outside: refuse
  # What the actor sees besides the motors, the IMU, the hips' phases, the previous action and
  # the command (tqbot_drake.rl.policy.actor_observation): `stance_weight` (λ per leg, the
  # internal feedback's stance/swing switch, 4) and `foot_contact` (each foot touching the
  # ground, 4: what TQbot's foot force sensors measure; the station's tqbot.foot_contact).
  # Empty: the observation the shipped policies were trained with.
  observation_extras: []
  # The task's gait with flat-topped waveforms (tqbot_drake.cpg, `Gait.with_flat_top`): the
  # sharpness k per joint type, a number or per leg (LF LR RF RR), e.g. {knee: 3}; each named
  # oscillator's cosine becomes tanh(k cos)/tanh(k), which holds a knee's swing near its top
  # for most of the swing (ours, not the thesis's). Empty: the library gait as it is.
  flat_top: {}
  # Terrain curriculum (Rudin et al. 2021), rough ground only: each env's block heights are
  # the tile's scaled by level / levels (level 0: flat); an episode without a fall that goes
  # at least promote_forward_m forward raises the env's level by one, a fall lowers it by one.
  # The new level takes effect at the env's next tile redraw. ES: one level for the learner,
  # raised when a generation's mean candidate falls in none of its episodes.
  curriculum: {enabled: false, levels: 5, start_level: 0, promote_forward_m: 0.2}
  # The spine task drives roll, pitch, yaw (oscillators 1-3) only (assumed: offsets and
  # amplitudes up to 0.15 rad = 8.6°, inside the spine's ±20° closure workspace; phase shifts
  # up to ±π/2).
  spine_action_scale: {offset: 0.15, amplitude: 0.15, phase: 1.571}
  # Spine task: commanded forward speed [m/s], uniform per episode. SPEC's ranges (0.35-1.5
  # m/s) are 3-10x what the CPG gaits reach on our model. Measured, 20 s on flat ground, mean
  # forward speed with the spine still / with the library's spine motion: walk 0.120 / 0.121,
  # trot 0.038 / 0.096, pace 0.218 / (none), bound 0.195 / (none). Range: from half the
  # still-spine speed to 1.5x the still one, except the trot's: what constant spine motion
  # was measured to reach (a probe of 5° roll-yaw motion, 64 phase cells, 10 s each: 0.006 to
  # 0.124 m/s forward, docs/learning.md; the range of earlier runs, 0.02-0.28, took its top
  # from the roll-yaw sweep's travel distance, which counts sideways wandering too).
  commands:
    walk: [0.06, 0.18]
    trot: [0.03, 0.11]
    pace: [0.11, 0.33]
    bound: [0.10, 0.29]
  tracking_sigma_sq: 0.01       # [m²/s²] exp(-(c - v)²/σ²); thesis 0.25 at ~5x our speeds
  feet_air_time_target: 0.3     # [s] air time beyond this is paid (assumed; legged_gym: 0.5 at
                                # faster gaits than our 1 Hz trot)
  # legged_gym's only_positive_rewards: the per-step sum of every term but termination is
  # clipped at zero (see rl/rewards.py step_reward for why; measured without it: the policy
  # learned to fall early).
  only_positive_rewards: true
  # Reward = dt · Σ weight · term (each term a function in tqbot_drake/rl/rewards.py, logged per
  # episode). Penalties have negative weights. Forms: the standard legged-locomotion ones
  # (SPEC §5; the thesis prints several with garbled signs). Weights: SPEC's for vertical
  # velocity (0.005), joint acceleration (2.5e-7), action rate (0.005) and body collision (1);
  # the others assumed, at legged_gym's scales (velocity 1, yaw rate 0.5, roll/pitch rate 0.05)
  # and 0.5 for the air time.
  rewards:
    feedback:
      forward_velocity: 1.0
      yaw_rate: -0.5
      roll_pitch_rate: -0.05
      vertical_velocity: -0.005
      joint_acceleration: -2.5e-7
      feet_air_time: 0.5
      action_rate: -0.005
      body_collision: -1.0
      termination: -50.0          # dt·50 = 1 per fall (assumed: ~10 s of the trot's progress)
    spine:
      velocity_tracking: 1.0
      yaw_rate: -0.5
      roll_pitch_rate: -0.05
      vertical_velocity: -0.005
      joint_acceleration: -2.5e-7
      feet_air_time: 0.5
      action_rate: -0.005
      body_collision: -1.0
      termination: -50.0
es:                             # the evolution-strategy learner (tqbot train --algorithm es)
  # CMA-ES (pycma) over a linear policy a = W f + b in normalised measured features f, on top
  # of the prior; every candidate of a generation runs the same episodes (tile, starts,
  # headings, commands), so their fitnesses differ by the policy, not by the draw.
  population: 16                # candidates per generation (pycma's popsize; its default for
                                # 120 parameters is 18)
  sigma0: 0.15                  # initial step size [action units per unit feature]
  diagonal: true                # separable CMA (diagonal covariance): learns in O(n) rather
                                # than O(n²) generations (Ros & Hansen 2008)
  episodes_per_candidate: 4     # episodes each candidate runs per generation
  episode_s: 10.0               # [s] per training episode (evaluation keeps env.episode_s)
  # Feature groups of the linear policy, from the actor's observation: joint_positions (16),
  # joint_velocities (16), attitude (roll, pitch: 2), angular_velocity (3), hip_phase (cos,
  # sin of the 4 hips: 8), gait_phase (cos, sin of the LF hip: 2), command (1).
  inputs:
    feedback: [attitude, angular_velocity, gait_phase]
    spine: [command]
  # What a candidate maximises, mean over its episodes: forward = net forward displacement in
  # the start heading [m] - fall_penalty_m per fall; tracking = -|mean speed - command| /
  # (command range) - fall_penalty_m per fall; reward = the env's episode reward (PPO's).
  fitness: {feedback: forward, spine: tracking}
  fall_penalty_m: 1.0           # [m] (assumed: about half the flat trot's 20 s of progress)
ppo:                            # rsl-rl-lib's OnPolicyRunner configuration (SPEC §5 Table 4.4)
  num_steps_per_env: 24         # (thesis)
  save_interval: 10             # keep model_<it>.pt every this many iterations (model_latest.pt
                                # is written atomically after every iteration)
  obs_groups: {actor: [policy], critic: [policy, privileged]}
  actor:
    class_name: MLPModel
    hidden_dims: [512, 256, 128]    # (thesis)
    activation: elu                 # (thesis)
    obs_normalization: true
    # init_std 0.5 (thesis: 1.0): measured, with 1.0 on actions bounded to [-1, 1] the policy's
    # std was still 1.01 after 387 iterations (the exploratory feedback_offset run) — mostly noise.
    # std_range: the learned std is clamped to [low, high] where it is used (rsl-rl's default
    # range, i.e. unbounded; measured: fine-tuning feedback_full on MuJoCo its std
    # grew 0.28 -> 0.64 in 1,200 iterations while the training episodes' falls went 0.18 -> 0.79).
    distribution_cfg: {class_name: GaussianDistribution, init_std: 0.5, std_type: scalar,
                       std_range: [1.0e-6, 1.0e+6]}
  critic:
    class_name: MLPModel
    hidden_dims: [512, 256, 128]
    activation: elu
    obs_normalization: true
  algorithm:
    class_name: PPO
    num_learning_epochs: 5          # (thesis)
    num_mini_batches: 4             # (thesis)
    clip_param: 0.2                 # (thesis)
    gamma: 0.99                     # (thesis)
    lam: 0.95                       # (thesis)
    value_loss_coef: 1.0
    # 0.001 (thesis: 0.01). Measured: with 0.01 the policy's std grew from 0.50 to 0.71 over
    # 272 iterations of feedback-offset while the mean reward stalled at -0.45 from iteration
    # 150 on (the advantages are normalized, so with a weak reward signal the entropy term
    # dominates the update of the std).
    entropy_coef: 0.001
    learning_rate: 0.0003          # (assumed; the thesis's adaptive schedule starts at 1e-3)
    max_grad_norm: 1.0
    use_clipped_value_loss: true
    # fixed (thesis: adaptive). Measured: with batches of 16 envs x 24 steps the adaptive rule
    # drove the rate to its 1e-5 floor on the first iteration and kept it there for all 387
    # iterations of the exploratory run (the KL between rollout and update stays above
    # desired_kl/2 even at 1e-5: the observation normalizer moves between the two).
    schedule: fixed
    desired_kl: 0.01                # (thesis)
