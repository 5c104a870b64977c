"""The paper's goal-reaching metrics, from ground truth, with 95% confidence intervals.

relative_location_error: final distance of the object to its goal / initial distance.
pose_error_deg: angle between the object's major axes in the final and goal states:
  headings are compared modulo 180 deg (an axis has no direction) and modulo 90 deg for
  footprints without a long axis (squares; for round objects the figure means little).
num_pokes: pokes executed. success: final distance below `eval.success_distance`.
"""

from __future__ import annotations

import numpy as np

from poke_jax.sim import world as world_lib

METRICS = ('relative_location_error', 'pose_error_deg', 'num_pokes', 'success_rate')


def _yaw(quat: np.ndarray) -> np.ndarray:
  return np.asarray(world_lib.yaw_from_quat(np.asarray(quat)))


def episode_metrics(traj: dict, long_axis: np.ndarray, success_distance: float) -> dict:
  """Per-episode metric arrays [B] of trajectories (see `episodes.run`); `long_axis` [B]
  says whether each target has a major axis (else headings fold modulo 90 deg)."""
  goal = traj['goal_pos'][:, :2]
  initial = np.linalg.norm(traj['start_pos'][:, :2] - goal, axis=-1)
  final = np.linalg.norm(traj['final_pos'][:, :2] - goal, axis=-1)
  period = np.where(long_axis, np.pi, np.pi / 2)
  diff = np.mod(_yaw(traj['final_quat']) - _yaw(traj['goal_quat']), period)
  pose = np.degrees(np.minimum(diff, period - diff))
  return dict(relative_location_error=final / np.maximum(initial, 1e-6),
              pose_error_deg=pose, num_pokes=np.asarray(traj['num_pokes'], np.float64),
              success_rate=(final < success_distance).astype(np.float64),
              final_distance=final, initial_distance=initial)


def mean_ci95(values: np.ndarray) -> dict:
  """Mean and the half-width of its normal-approximation 95% confidence interval."""
  values = np.asarray(values, np.float64)
  n = len(values)
  half = 1.96 * values.std(ddof=1) / np.sqrt(n) if n > 1 else float('nan')
  return dict(mean=float(values.mean()), ci95=float(half))


def summarize(per_episode: dict) -> dict:
  out = {k: mean_ci95(per_episode[k]) for k in METRICS}
  out['num_episodes'] = int(len(per_episode['num_pokes']))
  return out
