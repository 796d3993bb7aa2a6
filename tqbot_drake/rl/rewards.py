"""Reward terms (SPEC §5): one small function each, weighted in the configuration.

Each term takes a `StepData` (what the environment measured over one policy step, world
quantities in the episode's heading frame) and returns a float; the environment adds
``dt · weight · term`` per step and logs each term's episode sum. Penalties are positive
quantities with negative weights. Forms are the standard legged-locomotion ones (legged_gym),
which SPEC §5 names; the thesis prints several with garbled signs and symbols.
"""

import dataclasses

import numpy as np


@dataclasses.dataclass
class StepData:
    """One policy step's measurements (privileged: the simulation's truth)."""

    base_velocity: np.ndarray  # (3,) middle segment's velocity in the heading frame [m/s]
    base_angular_velocity: np.ndarray  # (3,) in the middle segment's frame [rad/s]
    joint_velocity: np.ndarray  # (12,) leg joints now [rad/s]
    previous_joint_velocity: np.ndarray  # (12,) one policy step earlier [rad/s]
    action: np.ndarray  # this step's action
    previous_action: np.ndarray
    first_contact: np.ndarray  # (4,) bool: the foot touched down during this step
    air_time: np.ndarray  # (4,) [s] the swing that just ended (valid where first_contact)
    body_contact: bool  # a trunk segment touches the ground
    fell: bool  # the step ends the episode by the fall rule
    command: float  # commanded forward speed [m/s] (spine task)
    dt: float  # [s] policy period
    tracking_sigma_sq: float
    air_time_target: float


def forward_velocity(d: StepData) -> float:
    """v_x: speed along the episode's start heading [m/s]."""
    return float(d.base_velocity[0])


def velocity_tracking(d: StepData) -> float:
    """exp(−(c − v_x)²/σ²) (SPEC §5, σ² from the configuration)."""
    return float(np.exp(-(d.command - d.base_velocity[0]) ** 2 / d.tracking_sigma_sq))


def yaw_rate(d: StepData) -> float:
    """ω_z² [rad²/s²]: turning away from the heading."""
    return float(d.base_angular_velocity[2] ** 2)


def roll_pitch_rate(d: StepData) -> float:
    """ω_x² + ω_y²: rocking of the middle segment."""
    return float(d.base_angular_velocity[0] ** 2 + d.base_angular_velocity[1] ** 2)


def vertical_velocity(d: StepData) -> float:
    """v_z²: bouncing."""
    return float(d.base_velocity[2] ** 2)


def joint_acceleration(d: StepData) -> float:
    """Σ q̈² over the leg joints, q̈ by finite difference over the policy step."""
    return float(np.sum(((d.joint_velocity - d.previous_joint_velocity) / d.dt) ** 2))


def feet_air_time(d: StepData) -> float:
    """Σ over feet touching down this step of (air time − target) [s] (legged_gym)."""
    return float(np.sum((d.air_time - d.air_time_target) * d.first_contact))


def action_rate(d: StepData) -> float:
    """Σ (a − a_prev)²."""
    return float(np.sum((d.action - d.previous_action) ** 2))


def body_collision(d: StepData) -> float:
    """1 while a trunk segment touches the ground."""
    return 1.0 if d.body_contact else 0.0


def termination(d: StepData) -> float:
    """1 on the step that ends the episode with a fall (legged_gym's termination term; added
    after the ``only_positive_rewards`` clipping, so it is never clipped away)."""
    return 1.0 if d.fell else 0.0


TERMS = {f.__name__: f for f in (forward_velocity, velocity_tracking, yaw_rate, roll_pitch_rate,
                                 vertical_velocity, joint_acceleration, feet_air_time,
                                 action_rate, body_collision, termination)}


def step_reward(weights: dict, d: StepData, only_positive: bool) -> tuple[float, dict]:
    """(reward, {term: dt·weight·term}) of one step. With `only_positive` the sum of every term
    but ``termination`` is clipped at zero first (legged_gym's ``only_positive_rewards``: with
    penalties outweighing the progress terms, a negative per-step reward makes falling early
    the best policy — measured without it, feedback-offset on 16 envs: the mean episode
    length rose to 250 steps (5.0 s) by iteration 50, then fell to 56-68 steps (1.1-1.4 s)
    over iterations 225-271 as the return rose: it learned to fall)."""
    values = {name: d.dt * weight * TERMS[name](d) for name, weight in weights.items()}
    total = sum(v for name, v in values.items() if name != "termination")
    if only_positive:
        total = max(total, 0.0)
    return total + values.get("termination", 0.0), values

__all__ = ["StepData", "TERMS", "step_reward", *TERMS]
