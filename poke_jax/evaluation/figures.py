"""Evaluation pictures: bar charts in the style of the paper's Figure 5, filmstrips, videos."""

from __future__ import annotations

import pathlib
from typing import Sequence

import cv2
import numpy as np

from poke_jax import viz

PALETTE = ((60, 110, 200), (230, 130, 40), (70, 170, 90), (200, 60, 60), (140, 100, 190),
           (120, 120, 120))


def bar_chart(results: dict, metric: str, title: str, height: int = 320,
              width: int = 720) -> np.ndarray:
  """Grouped bars of `results[suite][planner][metric]` means with whiskers over their
  bootstrap 95% intervals, and a tick at each median."""
  suites = list(results)
  planners = list(dict.fromkeys(p for s in suites for p in results[s]))
  missing = {'mean': np.nan, 'mean_ci': (np.nan, np.nan), 'median': np.nan}
  values = [[results[s].get(p, {}).get(metric, missing) for p in planners] for s in suites]
  top_value = np.nanmax([np.nanmax([v['mean'], v['mean_ci'][1], v['median']])
                         for row in values for v in row] + [1e-9])
  out = np.full((height, width, 3), 255, np.uint8)
  top, bottom, left, right = 40, height - 40, 50, width - 10
  cv2.putText(out, title, (left, 22), cv2.FONT_HERSHEY_SIMPLEX, 0.55, (0, 0, 0), 1, cv2.LINE_AA)
  y = lambda v: int(bottom - (bottom - top) * v / top_value)
  cv2.line(out, (left, bottom), (right, bottom), (0, 0, 0), 1)
  for tick in np.linspace(0, top_value, 5):
    cv2.putText(out, f'{tick:.2g}', (5, y(tick) + 4), cv2.FONT_HERSHEY_SIMPLEX, 0.35,
                (80, 80, 80), 1, cv2.LINE_AA)
  group = (right - left) / max(len(suites), 1)
  bar = group * 0.8 / max(len(planners), 1)
  for i, (suite, row) in enumerate(zip(suites, values)):
    x_group = left + i * group + group * 0.1
    for j, v in enumerate(row):
      if not np.isfinite(v['mean']):
        continue
      x0 = int(x_group + j * bar)
      x1 = int(x_group + (j + 1) * bar) - 2
      cv2.rectangle(out, (x0, y(v['mean'])), (x1, bottom), PALETTE[j % len(PALETTE)], -1)
      xc = (x0 + x1) // 2
      if np.all(np.isfinite(v['mean_ci'])):
        cv2.line(out, (xc, y(v['mean_ci'][0])), (xc, y(v['mean_ci'][1])), (0, 0, 0), 1)
      if np.isfinite(v['median']):
        cv2.line(out, (x0, y(v['median'])), (x1, y(v['median'])), (0, 0, 0), 2)
    cv2.putText(out, suite, (int(x_group), bottom + 16), cv2.FONT_HERSHEY_SIMPLEX, 0.4,
                (0, 0, 0), 1, cv2.LINE_AA)
  for j, planner in enumerate(planners):  # Legend.
    x = left + 10 + j * 110
    cv2.rectangle(out, (x, height - 16), (x + 10, height - 6), PALETTE[j % len(PALETTE)], -1)
    cv2.putText(out, planner, (x + 14, height - 6), cv2.FONT_HERSHEY_SIMPLEX, 0.4, (0, 0, 0),
                1, cv2.LINE_AA)
  return out


def _frames(traj: dict, index: int, project, scale: int) -> list[np.ndarray]:
  """Upscaled images of one episode with each executed poke drawn on the image before it."""
  out = []
  images, actions, executed = traj['images'][index], traj['actions'][index], traj['executed'][index]
  for t, image in enumerate(images):
    big = viz.upscale(image, scale)
    if t < len(actions) and executed[t]:
      p, theta, length = actions[t][:2], actions[t][2], actions[t][3]
      u = np.array([np.cos(theta), np.sin(theta)])
      ends = [np.append(p - 0.5 * length * u, 0.0), np.append(p + 0.5 * length * u, 0.0)]
      start, end = (np.asarray(project(e)) for e in ends)
      big = viz.draw_arrow(big, start, end, scale)
    out.append(viz.caption(big, [f'step {t}']))
  return out


def filmstrip(traj: dict, index: int, project, scale: int = 3) -> np.ndarray:
  """One row: every image of an episode (pokes drawn), then the goal image."""
  frames = _frames(traj, index, project, scale)
  goal = viz.caption(viz.upscale(traj['goal_rgb'][index], scale), ['goal'], (255, 230, 120))
  keep = [f for t, f in enumerate(frames) if t == 0 or t == len(frames) - 1
          or traj['executed'][index][t - 1]]
  return viz.grid(keep + [goal], columns=len(keep) + 1)


def write_video(path: str | pathlib.Path, traj: dict, index: int, project, scale: int = 4,
                fps: float = 2.0) -> pathlib.Path:
  """An MP4 of one episode, each frame shown beside the goal image."""
  goal = viz.upscale(traj['goal_rgb'][index], scale)
  frames = [np.concatenate([f, goal], 1) for f in _frames(traj, index, project, scale)]
  path = pathlib.Path(path)
  h, w = frames[0].shape[:2]
  writer = cv2.VideoWriter(str(path), cv2.VideoWriter_fourcc(*'mp4v'), fps, (w, h))
  if not writer.isOpened():
    raise OSError(f'could not open a video writer for {path}')
  for f in frames:
    writer.write(cv2.cvtColor(f, cv2.COLOR_RGB2BGR))
  writer.release()
  return path


def table(results: dict, metrics: Sequence[str]) -> str:
  """A text table: one row per (suite, planner), per metric the mean [its bootstrap 95%
  interval] and the median."""
  head = f'{"suite":<12}{"planner":<16}' + ''.join(f'{m:>32}' for m in metrics)
  rows = [head, f'{"":<28}' + ''.join(f'{"mean [95% CI]   median":>32}' for _ in metrics)]
  for suite, by_planner in results.items():
    for planner, r in by_planner.items():
      cells = ''.join(f'{r[m]["mean"]:>9.3f} [{r[m]["mean_ci"][0]:.3f},{r[m]["mean_ci"][1]:6.3f}]'
                      f'{r[m]["median"]:>8.3f}' for m in metrics)
      rows.append(f'{suite:<12}{planner:<16}{cells}')
  return '\n'.join(rows)
