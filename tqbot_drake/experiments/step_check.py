"""Which plant step keeps the rough-ground evaluation episodes' outcomes (`tqbot step-check`).

Training can run at a coarser plant step than evaluation only if the coarser step does not
change what the episodes measure. This check runs the same held-out rough-ground episodes
(the evaluation tiles, starts and headings of `tqbot evaluate`) at each plant step — for the
trot without feedback and for a constant feedback action (the prior) — and compares every
episode with the 1 ms run: the fall outcome, the travel distance and the net forward
displacement. A 1 ms run started ``shift`` metres away is the yardstick: what an episode's own
sensitivity to its start changes, a coarser step may change too without being at fault.

Plant steps that divide the 1/300 s control period (1/600 s, 1/300 s) let the simulator stop
only at the plant's steps; 2 ms (1/500 s) does not.
"""

import json
from pathlib import Path

import numpy as np

from tqbot_drake.atomic import write_text_atomic
from tqbot_drake.cells import run_study
from tqbot_drake.experiments.learning import run_episodes
from tqbot_drake.rl.evaluate import EVAL_TERRAIN_SEED

DEFAULT_STEPS = (1 / 1000, 1 / 600, 1 / 500, 1 / 300)


def step_label(step: float) -> str:
    """'1/600 s' for a step that is 1/n of a second, else '2 ms'-style."""
    n = 1.0 / step
    if abs(n - round(n)) < 1e-6:
        return f"1/{round(n)} s"
    return f"{step * 1000:g} ms"


def step_cells(arms: dict, steps, episodes: int, duration: float, shift: float,
               seed: int = 0, base_scenario: str | None = None) -> list[dict]:
    """One evaluation cell per (arm, step), plus each arm at the first step shifted by
    ``shift`` [m] in x. ``arms``: name → constant action of the feedback-all task (None: no
    feedback; a stored prior through `prior_constant`, so amplitude and phase priors run too);
    ``base_scenario``: YAML the plant step is layered onto (without ``rates``)."""
    base_yaml = (base_scenario.strip() + "\n") if base_scenario else ""
    cells = []
    for arm, constant in arms.items():
        base = dict(task="feedback-all", terrain_seed=EVAL_TERRAIN_SEED, seed=seed,
                    num_episodes=episodes, duration=duration, arm=arm,
                    constant=None if constant is None else [float(x) for x in constant])
        for k, step in enumerate(steps):
            cells.append(dict(base, name=f"{arm}_step{k}", step=float(step), scenario=base_yaml
                              + f"rates: {{plant_time_step: {float(step)!r}}}"))
        cells.append(dict(base, name=f"{arm}_shifted", step=float(steps[0]), shifted=True,
                          start_shift=[float(shift), 0.0], scenario=base_yaml
                          + f"rates: {{plant_time_step: {float(steps[0])!r}}}"))
    return cells


def compare_episodes(reference, other) -> dict:
    """Episode-by-episode agreement of two runs of the same episodes."""
    if len(reference) != len(other):
        raise ValueError(f"{len(reference)} reference episodes, {len(other)} others")
    fell_r = np.array([e["fell"] for e in reference])
    fell_o = np.array([e["fell"] for e in other])
    d_r = np.array([e["distance_m"] for e in reference])
    d_o = np.array([e["distance_m"] for e in other])
    f_r = np.array([e["forward_m"] for e in reference])
    f_o = np.array([e["forward_m"] for e in other])
    rel = np.abs(d_o - d_r) / np.maximum(d_r, 0.05)
    corr = float(np.corrcoef(d_r, d_o)[0, 1]) if d_r.std() > 0 and d_o.std() > 0 else None
    return dict(episodes=len(reference), falls=int(fell_o.sum()),
                reference_falls=int(fell_r.sum()),
                fall_flips=int((fell_r != fell_o).sum()),
                distance_rel_error_median=float(np.median(rel)),
                distance_rel_error_p90=float(np.percentile(rel, 90)),
                distance_correlation=corr,
                mean_distance_m=float(d_o.mean()), reference_mean_distance_m=float(d_r.mean()),
                mean_forward_m=float(f_o.mean()), reference_mean_forward_m=float(f_r.mean()),
                forward_abs_diff_median_m=float(np.median(np.abs(f_o - f_r))))


def run_step_check(out, arms: dict, steps=DEFAULT_STEPS, episodes: int = 20,
                   duration: float = 20.0, shift: float = 0.001, workers: int = 2,
                   progress: bool = True, base_scenario: str | None = None) -> dict:
    """Runs the check (module docstring); writes ``step_check.json`` in ``out`` (cells kept
    under ``out/cells``: a killed check resumes). Returns the report."""
    out = Path(out)
    steps = [float(s) for s in steps]
    cells = step_cells(arms, steps, episodes, duration, shift, base_scenario=base_scenario)
    rows, _, _ = run_study(out, cells, run_episodes, key="name", workers=workers,
                           progress=progress, desc="step check")
    by_name = {row["name"]: row for row in rows}
    report = dict(episodes=episodes, duration_s=duration, shift_m=shift,
                  reference_step_s=steps[0], arms={})
    for arm in arms:
        reference = by_name[f"{arm}_step0"]
        entries = []
        for k, step in enumerate(steps):
            row = by_name[f"{arm}_step{k}"]
            entry = dict(step_s=step, label=step_label(step),
                         wall_per_episode_s=row["wall_s"] / episodes)
            if k:
                entry.update(compare_episodes(reference["episodes"], row["episodes"]))
            else:
                entry.update(falls=int(sum(e["fell"] for e in row["episodes"])),
                             mean_distance_m=float(np.mean([e["distance_m"]
                                                            for e in row["episodes"]])),
                             mean_forward_m=float(np.mean([e["forward_m"]
                                                           for e in row["episodes"]])))
            entries.append(entry)
        shifted = by_name[f"{arm}_shifted"]
        report["arms"][arm] = dict(
            steps=entries,
            shifted=dict(compare_episodes(reference["episodes"], shifted["episodes"]),
                         label=f"{step_label(steps[0])}, started {shift * 1000:g} mm away",
                         wall_per_episode_s=shifted["wall_s"] / episodes))
    out.mkdir(parents=True, exist_ok=True)
    write_text_atomic(out / "step_check.json", json.dumps(report, indent=2) + "\n")
    return report


__all__ = ["run_step_check", "step_cells", "compare_episodes", "step_label", "DEFAULT_STEPS"]
