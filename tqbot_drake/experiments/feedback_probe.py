"""What constant changes of the legs' amplitudes and phases do to the trot on rough ground
(`tqbot feedback-probe`), on top of a stored prior: the probe behind the ``trot_rough_all``
prior.

The constant-offset search (`experiments.learning.constant_offset_search`) moves offsets
(F^x) only; the stall analysis shows the swing foot catching on the block faces, which offsets
cannot change in swing alone. This probe tries the other two families of SPEC eq. 4.17
(θ = x + F^x + (r + F^r) cos(φ + F^v)) on groups of legs: each candidate is the base prior plus
``{group: {family: value [rad]}}``, run as a constant action of the feedback-full task (which
acts on all 45 entries and on the legs' swing offsets and amplitudes, the families
``swing_offset`` and ``swing_amplitude``: added in swing only) on the same rough episodes —
tiles of ``PROBE_TERRAIN_SEED``, which no evaluation or search uses, ``EPISODES_PER_TILE``
episodes per tile.

Reported per candidate: mean net forward displacement in the start heading, falls, the search
score (`experiments.learning.search_score`: forward − 1 m per fall) and the paired difference
of net forward from the base prior with its standard error. Cells are resumable
(``cells/*.json``); ``write`` keeps the best-scoring candidate as a prior file with every trial.
"""

import json
from pathlib import Path

import numpy as np
import yaml

from tqbot_drake.atomic import write_text_atomic
from tqbot_drake.errors import UserError
from tqbot_drake.experiments.learning import _cells_run, constant_action, search_score
from tqbot_drake.rl.tasks import ALL_FAMILIES, full_feedback, load_prior, prior_path

PROBE_TERRAIN_SEED = 5_000_000
PROBE_SEED = 7  # episode seeds 1000·7 + i, as the constant-offset search's
EPISODES_PER_TILE = 2
# Output oscillators (0-based, SPEC's 1..15 less one) of each group: each leg joint type
# on all four legs, or on the front (LF, RF) or rear (LR, RR) pair alone (leg order LF, LR,
# RF, RR within a type). In Drake the trot's front and rear swing feet lift differently
# (docs/learning.md, "Front and rear swing feet"), so a change may need one pair only.
_JOINT_STARTS = {"shoulders": 3, "hips": 7, "knees": 11}
GROUPS = {}
for _name, _start in _JOINT_STARTS.items():
    GROUPS[_name] = tuple(range(_start, _start + 4))
    GROUPS[f"front_{_name}"] = (_start, _start + 2)
    GROUPS[f"rear_{_name}"] = (_start + 1, _start + 3)
GROUPS.update(spine_roll=(0,), spine_pitch=(1,), spine_yaw=(2,))  # the spine's oscillators
FAMILY_KEYS = {family: k for k, family in enumerate(ALL_FAMILIES)}  # blocks of 15 in the 75
# The grid of 2026-12-17 (docs/learning.md): hip and knee amplitudes up and down, knee phases.
DEFAULT_CANDIDATES = {
    "knee_amp+0.075": {"knees": {"amplitude": 0.075}},
    "knee_amp+0.15": {"knees": {"amplitude": 0.15}},
    "hip_amp+0.075": {"hips": {"amplitude": 0.075}},
    "hip_amp+0.15": {"hips": {"amplitude": 0.15}},
    "hip_amp+0.15_knee_amp+0.15": {"hips": {"amplitude": 0.15}, "knees": {"amplitude": 0.15}},
    "knee_phase+pi/4": {"knees": {"phase": 0.785}},
    "knee_phase-pi/4": {"knees": {"phase": -0.785}},
    "knee_phase+pi/8": {"knees": {"phase": 0.39}},
    "hip_amp-0.075": {"hips": {"amplitude": -0.075}},
    "hip_amp-0.15": {"hips": {"amplitude": -0.15}},
    "hip_amp-0.075_knee_phase+pi/4": {"hips": {"amplitude": -0.075}, "knees": {"phase": 0.785}},
    "hip_amp-0.15_knee_phase+pi/4": {"hips": {"amplitude": -0.15}, "knees": {"phase": 0.785}},
}


def candidate_feedback(base, change: dict) -> list[float]:
    """The 75 feedback values [rad] (the 45 of ``feedback``, the 30 of ``swing_feedback``) of
    the base prior plus ``change`` = {group: {family: value}} (added to every oscillator of the
    group); unknown names are refused."""
    feedback = full_feedback(base)
    if not isinstance(change, dict):
        raise UserError(f"feedback-probe: a candidate is {{group: {{family: value}}}}, got "
                        f"{change!r}")
    for group, families in change.items():
        if group not in GROUPS:
            raise UserError(f"feedback-probe: unknown group {group!r} ({', '.join(GROUPS)})")
        for family, value in families.items():
            if family not in FAMILY_KEYS:
                raise UserError(f"feedback-probe: unknown family {family!r} "
                                f"({', '.join(ALL_FAMILIES)})")
            if not np.isfinite(float(value)):
                raise UserError(f"feedback-probe: {group}.{family} = {value!r} is not finite")
            for k in GROUPS[group]:
                feedback[15 * FAMILY_KEYS[family] + k] += float(value)
    return feedback.tolist()


def run_feedback_probe(out="out/feedback_probe", base: str = "constant_offsets",
                       candidates: dict | None = None, episodes: int = 8,
                       duration: float = 20.0, workers: int = 2,
                       scenario_yaml: str | None = None, write: str | Path | None = None,
                       command: str = "", flat_top: dict | None = None) -> dict:
    """Runs the base prior and every candidate on the same episodes; writes ``probe.json``
    (and the prior file ``write``, if given); returns the report (module docstring).
    ``flat_top`` ({joint: k}): every arm walks the trot with flat-topped waveforms
    (``env.flat_top``); a probe with it shares its episodes with one without."""
    out = Path(out)
    candidates = DEFAULT_CANDIDATES if candidates is None else candidates
    if "prior" in candidates:
        raise UserError("feedback-probe: 'prior' names the base prior; call the candidate "
                        "something else")
    base_feedback = [0.0] * 45 if base == "none" else load_prior(base)["feedback_rad"]
    feedback = {"prior": full_feedback(base_feedback).tolist()}
    feedback.update({name: candidate_feedback(base_feedback, change)
                     for name, change in candidates.items()})
    cells = [dict(name=f"probe_{name}", arm=name, task="feedback-full",
                  terrain_seed=PROBE_TERRAIN_SEED, seed=PROBE_SEED,
                  episodes_per_tile=EPISODES_PER_TILE, num_episodes=episodes,
                  duration=duration, scenario=scenario_yaml, flat_top=flat_top or None,
                  constant=constant_action(values, "feedback-full",
                                           f"feedback-probe candidate {name}"))
             for name, values in feedback.items()]
    results = _cells_run(cells, out, workers)
    prior_forward = np.array([e["forward_m"] for e in results["probe_prior"]["episodes"]])
    trials = []
    for name in feedback:
        eps = results[f"probe_{name}"]["episodes"]
        forward = np.array([e["forward_m"] for e in eps])
        d = forward - prior_forward
        trials.append(dict(
            name=name, change=candidates.get(name, {}), score=search_score(eps),
            mean_forward_m=float(forward.mean()), falls=int(sum(e["fell"] for e in eps)),
            episodes=len(eps), forward_minus_prior_m=float(d.mean()),
            forward_minus_prior_se_m=float(d.std(ddof=1) / np.sqrt(len(d))) if len(d) > 1
            else 0.0,
            forward_m=forward.round(4).tolist(), fell=[bool(e["fell"]) for e in eps]))
    best = max(trials, key=lambda t: t["score"])
    report = dict(base=base, episodes=episodes, duration_s=duration, scenario=scenario_yaml,
                  flat_top=flat_top or {},
                  terrain_seed=PROBE_TERRAIN_SEED, seed=PROBE_SEED,
                  episodes_per_tile=EPISODES_PER_TILE, trials=trials, best=best["name"],
                  best_feedback_rad=feedback[best["name"]])
    out.mkdir(parents=True, exist_ok=True)
    write_text_atomic(out / "probe.json", json.dumps(report, indent=2) + "\n")
    if write:
        report["prior"] = str(write_probe_prior(report, write, command))
    return report


def write_probe_prior(report: dict, path, command: str) -> Path:
    """Keeps the probe's best candidate as a prior file (`tqbot_drake.rl.tasks.load_prior`)."""
    best = next(t for t in report["trials"] if t["name"] == report["best"])
    base = next(t for t in report["trials"] if t["name"] == "prior")
    prior = dict(
        kind="feedback", gait="trot", feedback_rad=report["best_feedback_rad"],
        score=best["score"], mean_forward_m=best["mean_forward_m"], falls=best["falls"],
        source=dict(command=command, base=report["base"], candidate=best["name"],
                    change=best["change"], episodes=report["episodes"],
                    duration_s=report["duration_s"], terrain_seed=report["terrain_seed"],
                    seed=report["seed"], episodes_per_tile=report["episodes_per_tile"],
                    scenario=report["scenario"], flat_top=report.get("flat_top", {})),
        trials=report["trials"],
        note=f"the best of {len(report['trials'])} constant candidates of `tqbot feedback-probe` "
             f"(the base prior {report['base']!r} and amplitude and phase changes on top of it, "
             f"all on the same rough episodes), scored by net forward minus 1 m per fall; "
             f"the base scored {base['score']:+.3f} ({base['falls']} falls), this "
             f"{best['score']:+.3f} ({best['falls']} falls). It sets amplitudes and phases (and "
             f"swing terms where its candidate did), which the feedback-offset task does not "
             f"act on: run it under feedback-all/-full, or hold it (env.prior_outside: hold)")
    path = prior_path(str(path))
    path.parent.mkdir(parents=True, exist_ok=True)
    write_text_atomic(path, json.dumps(prior, indent=2) + "\n")
    return path


def load_candidates(path) -> dict:
    """Candidates from a YAML file: ``{name: {group: {family: value [rad]}}}``, checked."""
    try:
        data = yaml.safe_load(Path(path).read_text())
    except OSError as e:
        raise UserError(f"feedback-probe: cannot read candidates {path}: {e.strerror}") from e
    except yaml.YAMLError as e:
        raise UserError(f"feedback-probe: {path} is not valid YAML: {e}") from e
    if not isinstance(data, dict) or not data:
        raise UserError(f"feedback-probe: {path} must map candidate names to changes")
    for name, change in data.items():
        candidate_feedback(np.zeros(45), change)  # refuses unknown groups, families, values
    return data


__all__ = ["run_feedback_probe", "candidate_feedback", "load_candidates", "DEFAULT_CANDIDATES",
           "GROUPS"]
