"""The paper's blob baseline: template matching with OpenCV, pokes along the difference.

The object's template is cut from the first image (its pixels' bounding box, found with
the rendered segmentation, as the paper's blob model is given the object); each step
`cv2.matchTemplate` (normalized squared difference) finds it in the current and goal
images, the two image positions are lifted to the table plane at the object's height, and
the poke starts behind the object and runs along the difference vector, its length set
by the distance plus the object's size (capped by the poke-length range). It stops within
`eval.blob_stop` metres or after `eval.max_pokes`. Host-side: a Python loop over pokes,
each poke and render batched over episodes with jit(vmap).
"""

from __future__ import annotations

import cv2
import jax
import jax.numpy as jnp
import numpy as np

from poke_jax.data import collect
from poke_jax.planning import episodes
from poke_jax.planning import planners
from poke_jax.planning import tasks as tasks_lib
from poke_jax.sim import probes
from poke_jax.sim import world as world_lib


def _template(rgb: np.ndarray, object_id: np.ndarray, slot: int) -> np.ndarray:
  rows, cols = np.nonzero(object_id == slot)
  if not len(rows):
    return rgb[:3, :3]
  r0, r1 = max(rows.min() - 1, 0), min(rows.max() + 2, rgb.shape[0])
  c0, c1 = max(cols.min() - 1, 0), min(cols.max() + 2, rgb.shape[1])
  return rgb[r0:r1, c0:c1]


def locate(rgb: np.ndarray, template: np.ndarray) -> np.ndarray:
  """Pixel (row, col) of the template's centre at its best match in `rgb`."""
  scores = cv2.matchTemplate(rgb.astype(np.float32), template.astype(np.float32),
                             cv2.TM_SQDIFF_NORMED)
  _, _, (c, r), _ = cv2.minMaxLoc(scores)
  return np.array([r + (template.shape[0] - 1) / 2, c + (template.shape[1] - 1) / 2])


class _Lift:
  """Pixel (row, col) -> table-plane point at height z, through the camera's pinhole."""

  def __init__(self, world: world_lib.PokeWorld):
    r = world.renderer
    origins, dirs = (np.asarray(a) for a in r.pixel_rays(r.default_params()))
    self.origin, self.dirs, self.width, self.height = origins[0], dirs, r.width, r.height

  def __call__(self, pixel: np.ndarray, z: float) -> np.ndarray:
    row = int(np.clip(round(pixel[0]), 0, self.height - 1))
    col = int(np.clip(round(pixel[1]), 0, self.width - 1))
    d = self.dirs[row * self.width + col]
    t = (z - self.origin[2]) / min(d[2], -1e-6)
    return (self.origin + t * d)[:2]


def run(world: world_lib.PokeWorld, config, tasks: tasks_lib.Task) -> dict:
  """Blob-planner trajectories for a batch of tasks, in the format of `episodes.run`."""
  ev = config.eval
  fns = probes.batched(world)
  start, goal_rgb, goal_pos, goal_quat = jax.jit(jax.vmap(
      lambda t: episodes.start_and_goal(world, t)))(tasks)
  target = np.asarray(tasks.target)
  b = len(target)
  frame = jax.device_get(fns['render'](start))
  goal_rgb = np.asarray(goal_rgb)
  templates = [_template(frame.rgb[i], frame.object_id[i], target[i]) for i in range(b)]
  lift = _Lift(world)
  pos, _ = (np.asarray(x) for x in fns['pose'](start))
  height = pos[np.arange(b), target, 2]     # Footprint centre height of each target.
  # Object size from its template: half the template's diagonal, in metres at its spot.
  size = []
  for i in range(b):
    c = locate(frame.rgb[i], templates[i])
    h, w = templates[i].shape[:2]
    corner = lift(c + np.array([h / 2, w / 2]), height[i])
    size.append(np.linalg.norm(corner - lift(c, height[i])) / np.sqrt(2))
  goal_xy = np.stack([lift(locate(goal_rgb[i], templates[i]), height[i]) for i in range(b)])
  lo, hi = (float(v) for v in config.sim.poke_length)
  # The template's size stands for both the bounding and the footprint radius.
  push = jax.jit(jax.vmap(lambda xy, g, r: planners.push_toward(xy, g, r, r, (lo, hi))))
  state, done = start, np.zeros(b, bool)
  images, actions, executed = [], [], []
  pos0, quat0 = (np.asarray(x)[np.arange(b), target] for x in fns['pose'](start))
  for _ in range(ev.max_pokes):
    images.append(frame.rgb)
    xy = np.stack([lift(locate(frame.rgb[i], templates[i]), height[i]) for i in range(b)])
    done = done | (np.linalg.norm(goal_xy - xy, axis=-1) < ev.blob_stop)
    action = np.asarray(push(jnp.asarray(xy), jnp.asarray(goal_xy), jnp.asarray(size)))
    state = collect.keep_where(jnp.asarray(done), state, fns['poke'](state, jnp.asarray(action)))
    actions.append(action)
    executed.append(~done)
    frame = jax.device_get(fns['render'](state))
  images.append(frame.rgb)
  pos, quat = (np.asarray(x)[np.arange(b), target] for x in fns['pose'](state))
  executed = np.stack(executed, 1)
  return dict(images=np.stack(images, 1), actions=np.stack(actions, 1), executed=executed,
              num_pokes=executed.sum(1), start_pos=pos0, start_quat=quat0, final_pos=pos,
              final_quat=quat, goal_pos=np.asarray(goal_pos), goal_quat=np.asarray(goal_quat),
              goal_rgb=goal_rgb)
