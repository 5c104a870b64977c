"""Physics probes: controlled pokes whose outcome physics fixes in kind.

Used by the tests (with thresholds) and by `experiments/measure_world.py` (which reports
the figures). Each probe places one batch of scenes, pokes once and returns per-world
measurements as numpy arrays.
"""

from __future__ import annotations

import jax.numpy as jnp
import mujoco
import numpy as np

from poke_jax.sim import render as render_lib
from poke_jax.sim import rotations


def _single_object_scenes(world, slots, xy, yaw):
  batch, n = len(slots), world.num_slots
  mask = np.zeros((batch, n), bool)
  pos = np.zeros((batch, n, 2), np.float32)
  heading = np.zeros((batch, n), np.float32)
  idx = np.arange(batch)
  mask[idx, slots], pos[idx, slots], heading[idx, slots] = True, xy, yaw
  return jnp.asarray(mask), jnp.asarray(pos), jnp.asarray(heading)


def _pose_of(fns, state, slots):
  pos, quat = fns['pose'](state)
  idx = np.arange(len(slots))
  return np.asarray(pos[idx, slots]), np.asarray(rotations.yaw_from_quat(quat[idx, slots]))


def _wrap(angle):
  return np.angle(np.exp(1j * angle))


def _poke(fns, state, p, theta, length):
  action = np.concatenate([p, theta[:, None], np.broadcast_to(length, theta.shape)[:, None]], 1)
  return fns['poke'](state, jnp.asarray(action, jnp.float32))


def central_pokes(world, fns, slots, rng: np.random.Generator, length: float = 0.1):
  """Pokes through the centre of single objects, random theta.

  Returns:
    (direction_error_deg, displacement_m): per world, the angle between the object's
    motion and theta, and how far it moved.
  """
  slots = np.asarray(slots)
  batch = len(slots)
  state = fns['place'](*_single_object_scenes(world, slots, rng.uniform(-0.1, 0.1, (batch, 2)),
                                              rng.uniform(-np.pi, np.pi, batch)))
  before, _ = _pose_of(fns, state, slots)
  theta = rng.uniform(0, 2 * np.pi, batch)
  after, _ = _pose_of(fns, _poke(fns, state, before[:, :2], theta, length), slots)
  motion = after[:, :2] - before[:, :2]
  error = _wrap(np.arctan2(motion[:, 1], motion[:, 0]) - theta)
  return np.degrees(np.abs(error)), np.linalg.norm(motion, axis=1)


def off_centre_pokes(world, fns, slot: int, batch: int, offset: float,
                     rng: np.random.Generator, length: float = 0.08):
  """Pokes across an elongated object's long axis (its body x), centrally in the first
  half of the batch and `offset` metres along the axis in the second.

  Returns:
    (turn_central, turn_off_centre): absolute yaw change (rad) per world of each half.
  """
  slots = np.full(batch, slot)
  state = fns['place'](*_single_object_scenes(world, slots, rng.uniform(-0.08, 0.08, (batch, 2)),
                                              rng.uniform(-np.pi, np.pi, batch)))
  before, yaw = _pose_of(fns, state, slots)
  axis = np.stack([np.cos(yaw), np.sin(yaw)], 1)
  shift = np.where(np.arange(batch) < batch // 2, 0.0, offset)
  theta = yaw + rng.choice([-1.0, 1.0], batch) * np.pi / 2
  _, yaw_after = _pose_of(fns, _poke(fns, state, before[:, :2] + shift[:, None] * axis, theta,
                                     length), slots)
  turn = np.abs(_wrap(yaw_after - yaw))
  return turn[shift == 0], turn[shift > 0]


def missing_pokes(world, fns, slots, batch: int, rng: np.random.Generator):
  """Two objects at (-0.15, -0.05) and (0.12, -0.05); 10 cm pokes along y = 0.2, far away.

  Returns:
    (shift_m, turn_rad): the largest displacement and yaw change of any object, per world.
  """
  n = world.num_slots
  mask = np.zeros((batch, n), bool)
  mask[:, list(slots)] = True
  xy = np.zeros((batch, n, 2), np.float32)
  xy[:, slots[0]], xy[:, slots[1]] = (-0.15, -0.05), (0.12, -0.05)
  yaw = rng.uniform(-np.pi, np.pi, (batch, n)).astype(np.float32)
  state = fns['place'](jnp.asarray(mask), jnp.asarray(xy), jnp.asarray(yaw))
  p = np.stack([rng.uniform(-0.05, 0.05, batch), np.full(batch, 0.2)], 1)
  after = _poke(fns, state, p, rng.uniform(-0.3, 0.3, batch), 0.1)
  (p0, q0), (p1, q1) = fns['pose'](state), fns['pose'](after)
  shift = np.where(mask, np.linalg.norm(np.asarray(p1 - p0), axis=-1), 0)
  turn = np.where(mask, np.abs(_wrap(np.asarray(rotations.yaw_from_quat(q1)
                                                - rotations.yaw_from_quat(q0)))), 0)
  return shift.max(1), turn.max(1)


def renderer_vs_mj_ray(world, renderer: render_lib.Renderer, qpos, render=None):
  """Our renderer and MuJoCo's C `mj_multiRay` on the same pixel rays of one scene.

  Both see the geom poses of MuJoCo C kinematics for `qpos`, so only ray casting is
  compared. `render` is a jitted `renderer` to reuse across calls.

  Returns:
    (our geom ids, our distances, mj geom ids, mj distances), each [H * W].
  """
  m = world.mj_model
  d = mujoco.MjData(m)
  d.qpos[:] = np.asarray(qpos, np.float64)
  mujoco.mj_forward(m, d)
  frame = (render or renderer)(jnp.asarray(d.geom_xpos, jnp.float32),
                               jnp.asarray(d.geom_xmat.reshape(-1, 3, 3), jnp.float32))
  origins, dirs = (np.asarray(x, np.float64) for x in renderer.pixel_rays(renderer.default_params()))
  groups = np.zeros(6, np.uint8)
  groups[list(renderer.groups)] = 1
  geom = np.zeros(len(dirs), np.int32)
  dist = np.zeros(len(dirs))
  mujoco.mj_multiRay(m, d, origins[0], dirs.reshape(-1), groups, 1, -1, geom, dist, None,
                     len(dirs), 1e3)
  return (np.asarray(frame.geom_id).reshape(-1), np.asarray(frame.distance).reshape(-1),
          geom, dist)
