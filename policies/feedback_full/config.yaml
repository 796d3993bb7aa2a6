task: feedback-full
seed: 0
envs: 16
scenario: "randomization:\n  enabled: true\nphysics:\n  engine: mujoco\n"
algorithm: es
config:
  env:
    policy_rate_hz: 50.0
    episode_s: 20.0
    start_range: 3.0
    heading_range: 3.14159
    terrain_redraw_episodes: 16
    action_scale:
      offset: 0.15
      amplitude: 0.15
      phase: 0.785
      swing_offset: 0.3
      swing_amplitude: 0.3
    prior: trot_rough_all
    prior_feedback:
    - 0.0
    - 0.15
    - 0.0
    - 0.075
    - 0.075
    - 0.075
    - 0.075
    - -0.15
    - 0.0
    - -0.15
    - 0.0
    - 0.15
    - 0.0
    - 0.15
    - 0.0
    - 0.0
    - 0.0
    - 0.0
    - 0.0
    - 0.0
    - 0.0
    - 0.0
    - -0.15
    - -0.15
    - -0.15
    - -0.15
    - 0.0
    - 0.0
    - 0.0
    - 0.0
    - 0.0
    - 0.0
    - 0.0
    - 0.0
    - 0.0
    - 0.0
    - 0.0
    - 0.0
    - 0.0
    - 0.0
    - 0.0
    - 0.785
    - 0.785
    - 0.785
    - 0.785
    prior_outside: refuse
    observation_extras:
    - stance_weight
    - foot_contact
    flat_top: {}
    curriculum:
      enabled: false
      levels: 5
      start_level: 0
      promote_forward_m: 0.2
    spine_action_scale:
      offset: 0.15
      amplitude: 0.15
      phase: 1.571
    commands:
      walk:
      - 0.06
      - 0.18
      trot:
      - 0.03
      - 0.11
      pace:
      - 0.11
      - 0.33
      bound:
      - 0.1
      - 0.29
    tracking_sigma_sq: 0.01
    feet_air_time_target: 0.3
    only_positive_rewards: true
    rewards:
      feedback:
        forward_velocity: 1.0
        yaw_rate: -0.5
        roll_pitch_rate: -0.05
        vertical_velocity: -0.005
        joint_acceleration: -2.5e-07
        feet_air_time: 0.5
        action_rate: -0.005
        body_collision: -1.0
        termination: -50.0
      spine:
        velocity_tracking: 1.0
        yaw_rate: -0.5
        roll_pitch_rate: -0.05
        vertical_velocity: -0.005
        joint_acceleration: -2.5e-07
        feet_air_time: 0.5
        action_rate: -0.005
        body_collision: -1.0
        termination: -50.0
  es:
    population: 16
    sigma0: 0.04
    diagonal: true
    episodes_per_candidate: 16
    episode_s: 10.0
    inputs:
      feedback:
      - foot_contact
      - attitude
      - angular_velocity
      spine:
      - command
    fitness:
      feedback: forward
      spine: tracking
    fall_penalty_m: 8.0
  ppo:
    num_steps_per_env: 24
    save_interval: 10
    obs_groups:
      actor:
      - policy
      critic:
      - policy
      - privileged
    actor:
      class_name: MLPModel
      hidden_dims:
      - 512
      - 256
      - 128
      activation: elu
      obs_normalization: true
      distribution_cfg:
        class_name: GaussianDistribution
        init_std: 0.5
        std_type: scalar
        std_range:
        - 1.0e-06
        - 1000000.0
    critic:
      class_name: MLPModel
      hidden_dims:
      - 512
      - 256
      - 128
      activation: elu
      obs_normalization: true
    algorithm:
      class_name: PPO
      num_learning_epochs: 5
      num_mini_batches: 4
      clip_param: 0.2
      gamma: 0.99
      lam: 0.95
      value_loss_coef: 1.0
      entropy_coef: 0.001
      learning_rate: 0.0003
      max_grad_norm: 1.0
      use_clipped_value_loss: true
      schedule: fixed
      desired_kl: 0.01
init_from:
  checkpoint: policies/tried/feedback_full_es_mujoco
  task: feedback-full
  iteration: 81
  env_steps: 10610339
