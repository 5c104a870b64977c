"""The JAX renderer agrees with MuJoCo's C ray caster and behaves as configured."""

import jax
import numpy as np
import pytest

from conftest import BATCH
from poke_jax.sim import batched
from poke_jax.sim import probes
from poke_jax.sim import render as render_lib


@pytest.fixture(scope='module')
def scenes(fns):
  state = fns['reset'](jax.random.split(jax.random.key(5), BATCH))
  state = fns['poke'](state, fns['random_pokes'](state, jax.random.key(6)))
  return state


@pytest.mark.parametrize('size', [32, 64])
def test_agrees_with_mj_ray(world, scenes, size):
  renderer = render_lib.Renderer(world.mj_model, 'kinect', size, size,
                                 geom_object=world.geom_object)
  render = jax.jit(renderer)
  same, total, depth_errors = 0, 0, []
  for b in range(3):
    ours, ours_dist, geom, dist = probes.renderer_vs_mj_ray(world, renderer,
                                                            scenes.data.qpos[b], render)
    same += np.sum(ours == geom)
    total += len(geom)
    both = (ours == geom) & (geom >= 0)
    depth_errors.append(np.abs(ours_dist[both] - dist[both]))
  errors = np.concatenate(depth_errors)
  assert same / total >= 0.99, same / total
  assert np.quantile(errors, 0.999) < 1e-3 and np.median(errors) < 1e-4, errors.max()


def test_depth_and_ids_are_consistent(world, fns, scenes):
  frame = fns['render'](scenes)
  hit = np.asarray(frame.geom_id) >= 0
  depth = np.asarray(frame.depth)
  assert np.all(depth[hit] > 0) and np.all(depth[~hit] == 0)
  objects = np.asarray(frame.object_id)
  geom_object = world.geom_object[np.maximum(np.asarray(frame.geom_id), 0)]
  np.testing.assert_array_equal(objects, np.where(hit, geom_object, -1))


def test_finger_is_out_of_view_after_poke(world, fns, scenes):
  finger_geoms = [g for g in range(world.mj_model.ngeom)
                  if world.mj_model.geom_bodyid[g] == world.mj_model.body('finger').id]
  assert finger_geoms
  frame = fns['render'](scenes)
  assert not np.isin(np.asarray(frame.geom_id), finger_geoms).any()
  # So datasets render without it: the same images, up to float rounding.
  scene = jax.jit(jax.vmap(world.scene_renderer))(scenes.data.geom_xpos, scenes.data.geom_xmat)
  np.testing.assert_array_equal(scene.geom_id, frame.geom_id)
  assert np.abs(np.asarray(scene.rgb, int) - np.asarray(frame.rgb, int)).max() <= 1


def test_randomization_off_is_identity_and_on_changes_image(world, scenes):
  one = batched.world_at(scenes, 0)
  assert world.randomized_render_params(jax.random.key(0)) is None   # Off: the defaults.
  default = world.render_params()
  render = jax.jit(world.render)
  # The defaults' fast path (static scenery cast once) draws what explicit defaults do.
  fast, full = render(one), render(one, default)
  np.testing.assert_array_equal(fast.geom_id, full.geom_id)
  np.testing.assert_allclose(fast.depth, full.depth, atol=1e-6)
  assert np.abs(np.asarray(fast.rgb, int) - np.asarray(full.rgb, int)).max() <= 1
  config = render_lib.RandomizationConfig(light_angle=0.3, light_gain=0.3, color=0.2,
                                          camera_pos=0.01, camera_angle=0.02)
  jittered = render_lib.randomize_params(default, jax.random.key(0), config)
  base, changed = full, render(one, jittered)
  assert np.mean(np.asarray(base.rgb) != np.asarray(changed.rgb)) > 0.2


def test_sensor_noise(world, scenes):
  one = batched.world_at(scenes, 0)
  noisy = jax.jit(render_lib.Renderer(world.mj_model, 'kinect', 32, 32, noise_std=4.0))
  a = noisy(one.data.geom_xpos, one.data.geom_xmat, key=jax.random.key(0))
  b = noisy(one.data.geom_xpos, one.data.geom_xmat, key=jax.random.key(1))
  clean = noisy(one.data.geom_xpos, one.data.geom_xmat)
  diff = np.asarray(a.rgb, np.float32) - np.asarray(clean.rgb, np.float32)
  assert 2.0 < diff.std() < 6.0
  assert np.any(np.asarray(a.rgb) != np.asarray(b.rgb))


def test_projection_inverts_pixel_rays(world):
  renderer = world.renderer
  origins, dirs = renderer.pixel_rays(renderer.default_params())
  rc = np.asarray(renderer.project(origins + 0.7 * dirs))
  rows, cols = np.divmod(np.arange(len(dirs)), renderer.width)
  np.testing.assert_allclose(rc, np.stack([rows, cols], 1), atol=1e-3)


@pytest.mark.parametrize('size', [(8, 64), (64, 2048)])
def test_bad_image_size(world, size):
  with pytest.raises(ValueError, match='image size'):
    render_lib.Renderer(world.mj_model, 'kinect', *size)


def test_unknown_camera(world):
  with pytest.raises(ValueError, match="unknown camera 'webcam'"):
    render_lib.Renderer(world.mj_model, 'webcam')
