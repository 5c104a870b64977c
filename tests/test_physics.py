"""Physics is right in kind: pokes push along theta, off-centre pokes turn, misses do nothing."""

import jax
import numpy as np
import pytest

from conftest import BATCH
from poke_jax.sim import probes

CUBE, BLOCK, CAN, HAMMER = range(4)  # Slots of the tiny config's pool.


@pytest.fixture
def rng():
  return np.random.default_rng(0)


def test_central_poke_moves_object_along_theta(world, fns, rng):
  slots = [CUBE] * (BATCH // 2) + [CAN] * (BATCH - BATCH // 2)
  error_deg, displacement = probes.central_pokes(world, fns, slots, rng)
  assert np.all(displacement > 0.01), displacement
  assert error_deg.mean() < 30, error_deg


def test_off_centre_pokes_rotate_more_than_central_ones(world, fns, rng):
  central, off = probes.off_centre_pokes(world, fns, BLOCK, BATCH, 0.045, rng)
  assert off.mean() > 2 * central.mean(), (central, off)


def test_poke_that_misses_moves_nothing(world, fns, rng):
  shift, turn = probes.missing_pokes(world, fns, (CUBE, HAMMER), BATCH, rng)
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
