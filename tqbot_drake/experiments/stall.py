"""Why the trot stalls on the blocks (`tqbot stall-analysis`): swing clearance against the
steps between blocks, feet against block faces, slip.

The same held-out rough episodes as `tqbot evaluate` (its tiles, starts and headings) are run
with a constant feedback action (none, or a prior); at every policy step (50 Hz) each foot is
measured:

* **clearance** — the foot sphere's lowest point above the block under its centre; per swing
  (the CPG's stance weight below ½) its maximum, and the **rise** the swing had to clear: the
  highest block top under the foot during the swing minus the top it lifted off from;
* **contacts** — every foot–ground point pair, classified by its normal: a *top* contact
  (normal within 45° of vertical) or a *face* contact (a toe against a block's side), in
  swing or in stance;
* **slip** — the foot's horizontal speed while it touches the ground in stance.

A swing *clears* its rise when its maximum clearance exceeds it. The neighbouring-block step
heights of the tile (|h_i − h_j| of adjacent blocks: triangular on [0, 2·range], mean
2·range/3 = 3.3 cm for ±5 cm) are what a foot meets when it crosses a block edge.
"""

import json
from pathlib import Path

import numpy as np

from tqbot_drake.atomic import write_text_atomic
from tqbot_drake.rl.evaluate import EVAL_TERRAIN_SEED, episode_reset
from tqbot_drake.rl.fast_env import make_env
from tqbot_drake.rl.tasks import load_config
from tqbot_drake.scenario import load_scenario


def _episode(env, reset_seed, options, constant):
    """One episode's per-step foot measurements (``env.foot_probe``: any engine)."""
    env.reset(seed=reset_seed, options=options)
    radius = env.scenario.robot.leg.foot_radius
    rows = []
    while True:
        _, _, terminated, truncated, info = env.step(constant)
        probe = env.foot_probe()
        feet = probe["position"]
        ground = env.terrain.height_at(feet[:, :2])
        rows.append(dict(clearance=feet[:, 2] - radius - ground, ground=ground,
                         stance=env.stance(), top=probe["top"], face=probe["face"],
                         speed=probe["speed"]))
        if terminated or truncated:
            return rows, info["episode"]


def _swings(rows):
    """Per swing of each leg: (max clearance, rise, face contacts during it) [m, m, count]."""
    out = []
    stance = np.array([r["stance"] for r in rows])
    clearance = np.array([r["clearance"] for r in rows])
    ground = np.array([r["ground"] for r in rows])
    face = np.array([r["face"] for r in rows])
    for leg in range(4):
        k = 1
        while k < len(rows):
            if stance[k - 1, leg] and not stance[k, leg]:  # lift-off
                start = k
                while k < len(rows) and not stance[k, leg]:
                    k += 1
                if k < len(rows):  # a whole swing (touch-down seen)
                    lift_ground = ground[start - 1, leg]
                    out.append((float(clearance[start:k, leg].max()),
                                float(ground[start:k + 1, leg].max() - lift_ground),
                                int(face[start:k + 1, leg].sum())))
            k += 1
    return out


def neighbour_steps(heights) -> np.ndarray:
    """|Δh| between every pair of edge-adjacent blocks of a tile [m]."""
    h = np.asarray(heights)
    return np.concatenate([np.abs(np.diff(h, axis=0)).ravel(),
                           np.abs(np.diff(h, axis=1)).ravel()])


def swing_summary(sw, rows, summaries) -> dict:
    """One arm's swing and contact statistics (module docstring) from its swings ((n, 3):
    max clearance, rise, face contacts), per-step rows and episode summaries."""
    stance = np.array([r["stance"] for r in rows])
    top = np.array([r["top"] for r in rows])
    face = np.array([r["face"] for r in rows])
    speed = np.array([r["speed"] for r in rows])
    touching = (top | face) & stance
    rising = sw[:, 1] > 0.01 if len(sw) else np.zeros(0, bool)
    return dict(
        swings=len(sw),
        clearance_median_m=float(np.median(sw[:, 0])) if len(sw) else None,
        clearance_p90_m=float(np.percentile(sw[:, 0], 90)) if len(sw) else None,
        rise_median_m=float(np.median(sw[:, 1])) if len(sw) else None,
        rise_p90_m=float(np.percentile(sw[:, 1], 90)) if len(sw) else None,
        swings_with_rise_over_1cm=int(rising.sum()),
        swings_clearing_their_rise=float(np.mean(sw[rising, 0] > sw[rising, 1]))
        if rising.any() else None,
        swings_with_face_contact=float(np.mean(sw[:, 2] > 0)) if len(sw) else None,
        face_share_of_contacts_swing=float(face[~stance].sum()
                                           / max((top | face)[~stance].sum(), 1)),
        face_share_of_contacts_stance=float(face[stance].sum()
                                            / max((top | face)[stance].sum(), 1)),
        stance_slip_speed_median_mps=float(np.median(speed[touching]))
        if touching.any() else None,
        stance_slip_speed_p90_mps=float(np.percentile(speed[touching], 90))
        if touching.any() else None,
        falls=int(sum(s["fell"] for s in summaries)),
        mean_forward_m=float(np.mean([s["forward_m"] for s in summaries])),
        mean_distance_m=float(np.mean([s["distance_m"] for s in summaries])))


def run_stall_analysis(out, arms: dict, episodes: int = 10, duration: float = 20.0,
                       seed: int = 0, scenario_yaml: str | None = None) -> dict:
    """The measurements of the module docstring for each arm (name → constant action of the
    feedback-all task, e.g. `prior_constant`; None for none) over the same evaluation episodes;
    writes ``stall.json`` and ``stall.png``."""
    # Deferred: gymnasium (the optional [rl] extras); pydrake (not on the robot's computer).
    config = load_config()
    config["env"]["episode_s"] = float(duration)
    scenario = load_scenario(data=scenario_yaml) if scenario_yaml else None
    env = make_env("feedback-all", scenario, config, terrain_seed=EVAL_TERRAIN_SEED + seed)
    report, samples = dict(episodes=episodes, duration_s=duration, arms={}), {}
    steps = []
    for name, constant in arms.items():
        constant = (np.zeros(env.action_space.shape) if constant is None
                    else np.asarray(constant, float))
        swings, rows_all, summaries = [], [], []
        for i in range(episodes):
            reset_seed, options = episode_reset(seed, i)
            rows, summary = _episode(env, reset_seed, options, constant)
            if name == next(iter(arms)) and i % 10 == 0:
                steps.append(neighbour_steps(env.terrain.heights))
            swings += _swings(rows)
            rows_all += rows
            summaries.append(summary)
        sw = np.array(swings) if swings else np.zeros((0, 3))
        report["arms"][name] = swing_summary(sw, rows_all, summaries)
        samples[name] = sw
    all_steps = np.concatenate(steps)
    report["neighbour_step_median_m"] = float(np.median(all_steps))
    report["neighbour_step_mean_m"] = float(np.mean(all_steps))
    report["neighbour_step_p90_m"] = float(np.percentile(all_steps, 90))
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    write_text_atomic(out / "stall.json", json.dumps(report, indent=2) + "\n")
    _plot(samples, all_steps, out / "stall.png")
    return report


def _plot(samples, steps, path: Path) -> None:
    # Deferred: matplotlib (slow to load, only plots need it).
    import matplotlib
    matplotlib.use("Agg")
    # Deferred: matplotlib (slow to load, only plots need it).
    import matplotlib.pyplot as plt
    fig, axes = plt.subplots(1, 2, figsize=(10, 3.6))
    bins = np.linspace(-0.02, 0.10, 49)
    for name, sw in samples.items():
        axes[0].hist(sw[:, 0], bins, histtype="step", lw=1.5, density=True,
                     label=f"max swing clearance, {name}")
    axes[0].hist(steps, bins, histtype="stepfilled", alpha=0.3, density=True,
                 label="step between neighbouring blocks")
    axes[0].set(xlabel="[m]", ylabel="density", title="swing clearance vs block steps")
    axes[0].legend(fontsize=7)
    for name, sw in samples.items():
        axes[1].scatter(sw[:, 1], sw[:, 0], s=4, alpha=0.4, label=name)
    lim = [-0.1, 0.1]
    axes[1].plot(lim, lim, "k:", lw=1, label="clearance = rise")
    axes[1].set(xlabel="rise under the swinging foot [m]", ylabel="max clearance [m]",
                title="each swing", xlim=lim, ylim=[-0.05, 0.12])
    axes[1].legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)


__all__ = ["run_stall_analysis", "neighbour_steps", "swing_summary"]
