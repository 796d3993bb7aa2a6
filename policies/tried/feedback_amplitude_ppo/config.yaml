task: feedback-amplitude
seed: 0
envs: 16
scenario: null
config:
  env:
    policy_rate_hz: 50.0
    episode_s: 20.0
    start_range: 3.0
    heading_range: 3.14159
    terrain_redraw_episodes: 4
    action_scale:
      offset: 0.15
      amplitude: 0.15
      phase: 0.785
    spine_action_scale:
      offset: 0.15
      amplitude: 0.15
      phase: 1.571
    commands:
      walk:
      - 0.06
      - 0.18
      trot:
      - 0.02
      - 0.28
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
