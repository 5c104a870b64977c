"""The paper's goal-reaching metrics, from ground truth, with bootstrap 95% intervals.

relative_location_error: final distance of the object to its goal / initial distance.
pose_error_deg: angle between the object's major axes in the final and goal states:
  headings are compared modulo 180 deg (an axis has no direction) and modulo 90 deg for
  footprints without a long axis (squares; for round objects the figure means little).
initial_pose_error_deg (summarized apart from METRICS): the same angle at the start, before
  any poke: what a planner that never pokes would score, the reference of a pose error
  after one poke (`single`'s goals turn the object by up to 30 deg, so a poke that moves
  the object without turning it as the goal shows can end further off than none).
num_pokes: pokes executed. success: final distance below `eval.success_distance`.
stopped: the planner stopped by itself, before its poke budget ran out.
diverged (counted, not summarized): episodes ended by a poke whose physics diverged (a
  non-finite or runaway state, `world.sound`; undone: `episodes.run`); their metrics are
  those of the state before it.
distance_curve (per episode, not summarized): the target's distance to its goal before
  each poke and at the end, [max_pokes + 1] (the paper's Figure 5c plots its mean).

Relative errors are heavy-tailed (an object pushed away from a near goal can end several
times as far as it began), so every summary gives the median beside the mean, each with
a percentile bootstrap 95% interval over episodes (`bootstrap_ci`, a fixed seed, so the
same episodes give the same interval).
"""

from __future__ import annotations

import gzip
import json
import pathlib
from typing import Sequence

import numpy as np

from poke_jax.sim import rotations

METRICS = ('relative_location_error', 'pose_error_deg', 'num_pokes', 'success_rate',
           'stopped')
POSE_SUITES = ('single', 'poked')   # The one-poke suites, scored by pose error.
BOOTSTRAP_SAMPLES = 2000


def _yaw(quat: np.ndarray) -> np.ndarray:
  return rotations.yaw_from_quat(np.asarray(quat))


def heading_error_deg(quat: np.ndarray, goal_quat: np.ndarray,
                      long_axis: np.ndarray) -> np.ndarray:
  """Angle (deg) between the major axes of poses `quat` and `goal_quat` [B, 4]: modulo
  180 deg, or 90 deg where `long_axis` [B] is False."""
  period = np.where(long_axis, np.pi, np.pi / 2)
  diff = np.mod(_yaw(quat) - _yaw(goal_quat), period)
  return np.degrees(np.minimum(diff, period - diff))


def episode_metrics(traj: dict, long_axis: np.ndarray, success_distance: float) -> dict:
  """Per-episode metric arrays [B] of trajectories (see `episodes.run`); `long_axis` [B]
  says whether each target has a major axis (else headings fold modulo 90 deg). A planner
  that used fewer pokes than its episode's `budget` stopped itself, unless its physics
  diverged."""
  goal = traj['goal_pos'][:, :2]
  initial = np.linalg.norm(traj['start_pos'][:, :2] - goal, axis=-1)
  final = np.linalg.norm(traj['final_pos'][:, :2] - goal, axis=-1)
  pose = heading_error_deg(traj['final_quat'], traj['goal_quat'], long_axis)
  pokes = np.asarray(traj['num_pokes'], np.float64)
  budget = np.asarray(traj['budget'], np.float64)
  diverged = np.asarray(traj.get('diverged', np.zeros(len(pokes), bool)), bool)
  return dict(relative_location_error=final / np.maximum(initial, 1e-6),
              pose_error_deg=pose, num_pokes=pokes,
              success_rate=(final < success_distance).astype(np.float64),
              stopped=((pokes < budget) & ~diverged).astype(np.float64),
              diverged=diverged, final_distance=final, initial_distance=initial,
              **({} if 'start_quat' not in traj else dict(initial_pose_error_deg=
                  heading_error_deg(traj['start_quat'], traj['goal_quat'], long_axis))),
              **({} if 'positions' not in traj else dict(distance_curve=np.linalg.norm(
                  traj['positions'][..., :2] - goal[:, None], axis=-1))))


def bootstrap_ci(values: np.ndarray, statistic=np.mean, samples: int = BOOTSTRAP_SAMPLES,
                 seed: int = 0) -> tuple[float, float]:
  """Percentile bootstrap 95% interval of `statistic` over resamples of `values` [n]."""
  values = np.asarray(values, np.float64)
  if len(values) < 2:
    return float('nan'), float('nan')
  idx = np.random.default_rng(seed).integers(0, len(values), (samples, len(values)))
  stats = statistic(values[idx], axis=1)
  lo, hi = np.percentile(stats, [2.5, 97.5])
  return float(lo), float(hi)


def describe(values: np.ndarray) -> dict:
  """Mean and median of `values`, each with its bootstrap 95% interval."""
  values = np.asarray(values, np.float64)
  return dict(mean=float(values.mean()), mean_ci=bootstrap_ci(values, np.mean),
              median=float(np.median(values)), median_ci=bootstrap_ci(values, np.median))


def summarize(per_episode: dict, objects: Sequence[str] | None = None) -> dict:
  """Every metric's `describe`, the episode count, the histogram of pokes used, how often
  the planner stopped by itself among the episodes it solved, the episodes whose physics
  diverged (`diverged`, a count), the start's pose error (`initial_pose_error_deg`,
  where the episodes say it), and (with `objects` [B], each episode's target name) a
  per-object breakdown of means and medians."""
  out = {k: describe(per_episode[k]) for k in METRICS}
  if 'initial_pose_error_deg' in per_episode:
    out['initial_pose_error_deg'] = describe(per_episode['initial_pose_error_deg'])
  n = len(per_episode['num_pokes'])
  out['num_episodes'] = int(n)
  out['diverged'] = int(np.sum(per_episode.get('diverged', 0)))
  pokes = per_episode['num_pokes'].astype(int)
  out['pokes_histogram'] = np.bincount(pokes, minlength=pokes.max(initial=0) + 1).tolist()
  solved = per_episode['success_rate'] > 0
  out['stopped_when_solved'] = dict(
      rate=float(per_episode['stopped'][solved].mean()) if solved.any() else float('nan'),
      solved=int(solved.sum()))
  if objects is not None:
    objects = np.asarray(objects)
    out['per_object'] = {
        name: dict(num_episodes=int((objects == name).sum()),
                   **{k: dict(mean=float(per_episode[k][objects == name].mean()),
                              median=float(np.median(per_episode[k][objects == name])))
                      for k in METRICS})
        for name in sorted(set(objects.tolist()))}
  return out


def paired_ratio(values: np.ndarray, reference: np.ndarray, samples: int = BOOTSTRAP_SAMPLES,
                 seed: int = 0) -> dict:
  """How `values` [n] compare with `reference` [n] on the same n tasks: the ratio of their
  means with a paired percentile bootstrap 95% interval (tasks resampled together, so the
  interval is that of the comparison, not of either planner alone), and the tasks on
  which `values` is the lower."""
  values, reference = np.asarray(values, np.float64), np.asarray(reference, np.float64)
  if values.shape != reference.shape or values.ndim != 1:
    raise ValueError(f'paired values need the same tasks: shapes {values.shape} and '
                     f'{reference.shape}')
  ratio = float(values.mean() / reference.mean())
  if len(values) < 2:
    return dict(ratio=ratio, ratio_ci=(float('nan'), float('nan')), lower=int(
        (values < reference).sum()), tasks=len(values))
  idx = np.random.default_rng(seed).integers(0, len(values), (samples, len(values)))
  ratios = values[idx].mean(1) / reference[idx].mean(1)
  lo, hi = np.percentile(ratios, [2.5, 97.5])
  return dict(ratio=ratio, ratio_ci=(float(lo), float(hi)),
              lower=int((values < reference).sum()), tasks=len(values))


def read_results(path: str | pathlib.Path) -> dict:
  """An evaluation's metrics.json ({suite: {planner: summary}}, `runner.write_outputs`),
  or the gzipped copy (metrics.json.gz) that a results folder keeps."""
  path = pathlib.Path(path)
  if not path.is_file():
    raise FileNotFoundError(f'no evaluation results at {path}')
  if path.suffix == '.gz':
    with gzip.open(path, 'rt') as f:
      return json.load(f)
  return json.loads(path.read_text())
