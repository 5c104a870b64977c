"""Physics is right in kind: pokes push along theta, off-centre pokes turn, misses do nothing."""

import jax
import numpy as np
import pytest

from conftest import BATCH
from poke_jax.sim import actions
from poke_jax.sim import cpu_physics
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


def _check_sane(half, qpos, pos, quat, mask):
  assert np.all(np.isfinite(qpos)) and np.all(np.isfinite(quat))
  inside = pos[mask]
  assert np.all(np.abs(inside[:, :2]) < half), inside
  assert np.all(inside[:, 2] > -0.005), inside


def _random_pokes_stay_sane(world, fns, pokes_per_episode, episodes):
  """No NaN, no object outside the arena or below the table, over many random MJX pokes."""
  key = jax.random.key(1)
  for _ in range(episodes):
    key, k_reset = jax.random.split(key)
    state = fns['reset'](jax.random.split(k_reset, BATCH))
    for _ in range(pokes_per_episode):
      key, k_poke = jax.random.split(key)
      state = fns['poke'](state, fns['random_pokes'](state, k_poke))
      pos, quat = (np.asarray(x) for x in fns['pose'](state))
      _check_sane(world.config.arena_half, np.asarray(state.data.qpos), pos, quat,
                  np.asarray(state.object_mask))


def test_random_mjx_pokes_stay_sane(world, fns):
  _random_pokes_stay_sane(world, fns, pokes_per_episode=10, episodes=1)   # 160 pokes.


@pytest.mark.slow
def test_two_thousand_random_mjx_pokes_stay_sane(world, fns):
  _random_pokes_stay_sane(world, fns, pokes_per_episode=25, episodes=5)   # 2,000 pokes.


def test_two_thousand_random_pokes_stay_sane_on_the_c_engine(world):
  """The same MJCF, finger schedule and random pokes on MuJoCo's C engine (data backend)."""
  physics = cpu_physics.CpuPhysics(world)
  sample = jax.jit(jax.vmap(lambda m, p, k: actions.random_poke_on(world, m, p, k)))
  key = jax.random.key(2)
  for _ in range(5):
    key, k_reset = jax.random.split(key)
    state = physics.reset(jax.random.split(k_reset, BATCH))
    mask = np.asarray(state.object_mask)
    for _ in range(25):
      key, k_poke = jax.random.split(key)
      pos, _ = physics.object_pose(state)
      state = physics.poke(state, np.asarray(sample(mask, pos, jax.random.split(k_poke, BATCH))))
      pos, quat = physics.object_pose(state)
      _check_sane(world.config.arena_half, state.qpos, pos, quat, mask)
