"""The paper's blob baseline: template matching with OpenCV, pokes along the difference.

The object's template is cut from the first image (its pixels' bounding box, found with
the rendered segmentation, as the paper's blob model is given the object); each step
`cv2.matchTemplate` (normalized squared difference) finds it in the current and goal
images, the two image positions are lifted to the table plane at the object's height, and
the poke starts behind the object and runs along the difference vector, its length set
by the distance plus the object's size (capped by the poke-length range). It stops within
`eval.blob_stop` metres or after `eval.max_pokes`. Host-side: a Python loop over pokes;
the physics runs batched over episodes in two jit(vmap) programs compiled once per world
(scene setup, and poke -> render), and the pixel -> table lifting and the push in a third.
"""

from __future__ import annotations

import cv2
import jax
import jax.numpy as jnp
import numpy as np

from poke_jax.planning import planners
from poke_jax.planning import tasks as tasks_lib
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


_COMPILED: dict = {}


def _programs(world: world_lib.PokeWorld, poke_length: tuple[float, float]) -> dict:
  """The blob planner's jitted, vmapped programs for `world`, built once per process."""
  key = (id(world), poke_length)
  if key in _COMPILED:
    return _COMPILED[key][1]
  r = world.renderer

  def begin(task):
    start, goal_rgb, goal_pos, goal_quat = tasks_lib.start_and_goal(world, task)
    pos, quat = world.object_pose(start)
    return start, dict(frame=world.render(start), goal_rgb=goal_rgb, goal_pos=goal_pos,
                       goal_quat=goal_quat, pos=pos[task.target], quat=quat[task.target])

  def advance(state, action, done, target):
    poked = world.poke(state, action)
    state = world_lib.where(done, state, poked)
    pos, quat = world.object_pose(state)
    return state, dict(frame=world.render(state), pos=pos[target], quat=quat[target])

  def lift(pixel, z):
    return r.unproject(pixel, plane_z=z)[:2]

  def push(pixel, goal_pixel, z, size):
    xy, goal = lift(pixel, z), lift(goal_pixel, z)
    # The template's size stands for both the bounding and the footprint radius.
    action = planners.push_toward(xy, goal, size, size, poke_length,
                                  finger_radius=world.finger_radius)[0]
    return action, jnp.linalg.norm(goal - xy)

  def object_size(pixel, corner, z):
    """Half the template's diagonal on the table at the object's spot, in metres."""
    return jnp.linalg.norm(lift(corner, z) - lift(pixel, z)) / jnp.sqrt(2.0)

  fns = dict(begin=jax.jit(jax.vmap(begin)), advance=jax.jit(jax.vmap(advance)),
             push=jax.jit(jax.vmap(push)), object_size=jax.jit(jax.vmap(object_size)))
  _COMPILED[key] = (world, fns)
  return fns


def release(world: world_lib.PokeWorld) -> None:
  """Drops the compiled programs of `world` (see `episodes.release`)."""
  for key in [k for k in _COMPILED if k[0] == id(world)]:
    del _COMPILED[key]


def run(world: world_lib.PokeWorld, config, tasks: tasks_lib.Task) -> dict:
  """Blob-planner trajectories for a batch of tasks, in the format of `episodes.run`."""
  ev = config.eval
  fns = _programs(world, tuple(float(v) for v in config.sim.poke_length))
  state, first = fns['begin'](tasks)
  first = jax.device_get(first)     # The states stay on the device.
  target = np.asarray(tasks.target)
  b = len(target)
  frame = first['frame']
  templates = [_template(frame.rgb[i], frame.object_id[i], target[i]) for i in range(b)]
  height = first['pos'][:, 2]     # Footprint centre height of each target.
  find = lambda images: np.stack([locate(images[i], templates[i]) for i in range(b)])
  pixel = find(frame.rgb)
  extent = np.array([t.shape[:2] for t in templates], np.float32) / 2
  size = np.asarray(fns['object_size'](pixel, pixel + extent, height))
  goal_pixel = find(first['goal_rgb'])
  done = np.zeros(b, bool)
  images, actions, executed = [], [], []
  pos, quat = first['pos'], first['quat']
  budget = np.asarray(tasks.budget)
  for t in range(ev.max_pokes):
    images.append(frame.rgb)
    action, distance = jax.device_get(fns['push'](find(frame.rgb), goal_pixel, height, size))
    done = done | (distance < ev.blob_stop) | (t >= budget)
    if not done.all():   # Once every episode has stopped, nothing moves any more.
      state, step = fns['advance'](state, action, done, target)
      frame, pos, quat = jax.device_get((step['frame'], step['pos'], step['quat']))
    actions.append(action)
    executed.append(~done)
  images.append(frame.rgb)
  executed = np.stack(executed, 1)
  return dict(images=np.stack(images, 1), actions=np.stack(actions, 1), executed=executed,
              num_pokes=executed.sum(1), start_pos=first['pos'], start_quat=first['quat'],
              final_pos=pos, final_quat=quat, goal_pos=first['goal_pos'],
              goal_quat=first['goal_quat'], goal_rgb=first['goal_rgb'], budget=budget)
