"""Physics is right in kind: pokes push along theta, off-centre pokes turn, misses do nothing."""

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from conftest import BATCH
from poke_jax.sim import world as world_lib

CUBE, BLOCK, CAN, HAMMER = range(4)  # Slots of the tiny config's pool.


def _scene(world, slot_per_world, xy_per_world, yaw_per_world):
  """Batched `place` arguments: one object per world at the given pose."""
  n = world.num_slots
  mask = np.zeros((BATCH, n), bool)
  xy = np.zeros((BATCH, n, 2), np.float32)
  yaw = np.zeros((BATCH, n), np.float32)
  for b, slot in enumerate(slot_per_world):
    mask[b, slot] = True
    xy[b, slot] = xy_per_world[b]
    yaw[b, slot] = yaw_per_world[b]
  return jnp.asarray(mask), jnp.asarray(xy), jnp.asarray(yaw)


def _poses(fns, state, slots):
  pos, quat = fns['pose'](state)
  idx = np.arange(BATCH)
  return np.asarray(pos[idx, slots]), np.asarray(world_lib.yaw_from_quat(quat[idx, slots]))


@pytest.fixture(scope='module')
def rng():
  return np.random.default_rng(0)


def test_central_poke_moves_object_along_theta(world, fns, rng):
  slots = np.array([CUBE] * (BATCH // 2) + [CAN] * (BATCH - BATCH // 2))
  state = fns['place'](*_scene(world, slots, rng.uniform(-0.1, 0.1, (BATCH, 2)),
                               rng.uniform(-np.pi, np.pi, BATCH)))
  before, _ = _poses(fns, state, slots)
  theta = rng.uniform(0, 2 * np.pi, BATCH)
  action = np.concatenate([before[:, :2], theta[:, None], np.full((BATCH, 1), 0.1)], 1)
  after, _ = _poses(fns, fns['poke'](state, jnp.asarray(action, jnp.float32)), slots)
  motion = after[:, :2] - before[:, :2]
  assert np.all(np.linalg.norm(motion, axis=1) > 0.01), np.linalg.norm(motion, axis=1)
  error = np.angle(np.exp(1j * (np.arctan2(motion[:, 1], motion[:, 0]) - theta)))
  assert np.degrees(np.abs(error)).mean() < 30, np.degrees(error)


def test_off_centre_pokes_rotate_more_than_central_ones(world, fns, rng):
  slots = np.full(BATCH, BLOCK)
  state = fns['place'](*_scene(world, slots, rng.uniform(-0.08, 0.08, (BATCH, 2)),
                               rng.uniform(-np.pi, np.pi, BATCH)))
  before, yaw = _poses(fns, state, slots)
  axis = np.stack([np.cos(yaw), np.sin(yaw)], 1)          # The block's long axis.
  offset = np.where(np.arange(BATCH) < BATCH // 2, 0.0, 0.045)
  side = rng.choice([-1.0, 1.0], BATCH)
  theta = yaw + side * np.pi / 2                           # Push across the long axis.
  p = before[:, :2] + offset[:, None] * axis
  action = np.concatenate([p, theta[:, None], np.full((BATCH, 1), 0.08)], 1)
  _, yaw_after = _poses(fns, fns['poke'](state, jnp.asarray(action, jnp.float32)), slots)
  turn = np.abs(np.angle(np.exp(1j * (yaw_after - yaw))))
  central, off = turn[offset == 0], turn[offset > 0]
  assert off.mean() > 2 * central.mean(), (central, off)


def test_poke_that_misses_moves_nothing(world, fns, rng):
  n = world.num_slots
  mask = jnp.zeros((BATCH, n), bool).at[:, CUBE].set(True).at[:, HAMMER].set(True)
  xy = np.zeros((BATCH, n, 2), np.float32)
  xy[:, CUBE] = (-0.15, -0.05)
  xy[:, HAMMER] = (0.12, -0.05)
  yaw = rng.uniform(-np.pi, np.pi, (BATCH, n)).astype(np.float32)
  state = fns['place'](mask, jnp.asarray(xy), jnp.asarray(yaw))
  theta = rng.uniform(-0.3, 0.3, BATCH)
  action = np.stack([rng.uniform(-0.05, 0.05, BATCH), np.full(BATCH, 0.2), theta,
                     np.full(BATCH, 0.1)], 1)
  after = fns['poke'](state, jnp.asarray(action, jnp.float32))
  (p0, q0), (p1, q1) = fns['pose'](state), fns['pose'](after)
  present = np.asarray(mask)
  shift = np.linalg.norm(np.asarray(p1 - p0), axis=-1)[present]
  turn = np.abs(np.angle(np.exp(1j * np.asarray(
      world_lib.yaw_from_quat(q1) - world_lib.yaw_from_quat(q0)))))[present]
  assert shift.max() < 1e-3 and turn.max() < 1e-2, (shift.max(), turn.max())


def test_two_thousand_random_pokes_stay_sane(world, fns):
  """No NaN, no object outside the arena or below the table, over 2,000 random pokes."""
  pokes_per_episode, episodes = 25, 5
  assert BATCH * pokes_per_episode * episodes >= 2000
  half = world.config.arena_half
  key = jax.random.key(1)
  for _ in range(episodes):
    key, k_reset = jax.random.split(key)
    state = fns['reset'](jax.random.split(k_reset, BATCH))
    for _ in range(pokes_per_episode):
      key, k_poke = jax.random.split(key)
      state = fns['poke'](state, fns['random_pokes'](state, k_poke))
      pos, quat = (np.asarray(x) for x in fns['pose'](state))
      mask = np.asarray(state.object_mask)
      assert np.all(np.isfinite(np.asarray(state.data.qpos)))
      assert np.all(np.isfinite(quat))
      inside = pos[mask]
      assert np.all(np.abs(inside[:, :2]) < half), inside
      assert np.all(inside[:, 2] > -0.005), inside
