"""Model options and augmentation: the mirror's geometry and labels, keypoints, local heads."""

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from poke_jax.configs import default
from poke_jax.data import labels
from poke_jax.models import losses
from poke_jax.models import networks
from poke_jax.models import poke_model
from poke_jax.training import augment
from poke_jax.training import trainer


def test_mirrored_columns_see_the_mirrored_table(world):
  """The premise of the mirror augmentation: pixel (r, c) and (r, W - 1 - c) look at table
  points (x, y) and (-x, y)."""
  origins, dirs = world.renderer.pixel_rays(world.renderer.default_params())
  h, w = world.renderer.height, world.renderer.width
  origins, dirs = np.asarray(origins).reshape(h, w, 3), np.asarray(dirs).reshape(h, w, 3)
  hit = origins + (-origins[..., 2] / dirs[..., 2])[..., None] * dirs
  np.testing.assert_allclose(hit[:, ::-1, 0], -hit[:, :, 0], atol=1e-5)
  np.testing.assert_allclose(hit[:, ::-1, 1], hit[:, :, 1], atol=1e-5)


def test_mirror_flips_images_and_relabels_consistently():
  config = default.get_config('default')
  bins = labels.Bins.from_config(config)
  size = config.render.height
  rng = np.random.default_rng(0)
  n = 64
  pixel = rng.uniform(0, size - 1, (n, 2)).astype(np.float32)
  theta = rng.uniform(0, 2 * np.pi, n).astype(np.float32)
  batch = dict(
      image_before=rng.integers(0, 256, (n, size, size, 3), dtype=np.uint8),
      image_after=rng.integers(0, 256, (n, size, size, 3), dtype=np.uint8),
      location_bin=np.asarray(labels.location_bin(bins, pixel, size, size)),
      angle_bin=np.asarray(labels.angle_bin(bins, theta)),
      length_bin=rng.integers(0, bins.length_bins + 1, n).astype(np.int32),
      poke=np.stack([rng.uniform(-0.3, 0.3, n), rng.uniform(-0.3, 0.3, n), theta,
                     rng.uniform(0.04, 0.12, n)], -1).astype(np.float32))
  out = jax.tree_util.tree_map(np.asarray, augment.mirror(batch, jax.random.key(0), config))
  flipped = np.any(out['image_before'] != batch['image_before'], axis=(1, 2, 3))
  assert 0 < flipped.sum() < n
  f, k = flipped, ~flipped
  for name in batch:
    np.testing.assert_array_equal(out[name][k], batch[name][k])
  np.testing.assert_array_equal(out['image_before'][f], batch['image_before'][f][:, :, ::-1])
  np.testing.assert_array_equal(out['image_after'][f], batch['image_after'][f][:, :, ::-1])
  mirrored_pixel = np.stack([pixel[:, 0], size - 1 - pixel[:, 1]], -1)
  np.testing.assert_array_equal(out['location_bin'][f], np.asarray(
      labels.location_bin(bins, mirrored_pixel, size, size))[f])
  np.testing.assert_array_equal(out['angle_bin'][f], np.asarray(
      labels.angle_bin(bins, np.pi - theta))[f])
  np.testing.assert_allclose(out['poke'][f][:, 0], -batch['poke'][f][:, 0])
  np.testing.assert_array_equal(out['length_bin'], batch['length_bin'])


def test_keypoints_find_a_peak():
  maps = np.zeros((1, 5, 7, 2), np.float32)
  maps[0, 1, 6, 0] = 50.0     # Row 1 of 5 (y = -0.5), column 6 of 7 (x = 1).
  maps[0, 4, 0, 1] = 50.0     # y = 1, x = -1.
  points = np.asarray(poke_model.keypoints(jnp.asarray(maps), jnp.ones(2)))
  np.testing.assert_allclose(points[0], [1.0, -0.5, -1.0, 1.0], atol=1e-3)


def test_local_heads_read_the_cells_around_the_location():
  inverse = poke_model.InverseModel(local_map=(6, 6, 2), hidden=1, grid=20)
  maps = jnp.arange(144.0)[None]     # Two 6 x 6 x 2 maps, flattened after one trunk unit.
  h = jnp.concatenate([jnp.zeros((1, 1)), maps], -1)
  window = np.asarray(inverse._local(h, jnp.array([10 * 20 + 10]))).reshape(2, 3, 3, 2)
  # Bin (10, 10) of 20 x 20 lies in cell (3, 3) of 6 x 6: rows and columns 2..4.
  expected = np.arange(144.0).reshape(2, 6, 6, 2)[:, 2:5, 2:5]
  np.testing.assert_array_equal(window, expected)
  corner = np.asarray(inverse._local(h, jnp.array([19]))).reshape(2, 3, 3, 2)
  np.testing.assert_array_equal(corner[0, 0, :, 0], [8.0, 10.0, 10.0])   # Clamped at edges.


def test_split_trunk_gives_the_angle_and_length_heads_their_own_trunk():
  """With `split_trunk` the location head's trunk feeds the location head alone; without
  it (runs whose config lacks the field) all three heads read one trunk."""
  key = jax.random.PRNGKey(0)
  x, y = jax.random.normal(key, (2, 2, 6))
  location, angle = jnp.array([0, 3]), jnp.array([1, 2])
  for split in (True, False):
    inverse = poke_model.InverseModel(num_locations=4, num_angles=3, num_lengths=2, hidden=8,
                                      grid=2, split_trunk=split)
    params = inverse.init(key, x, y, location, angle)['params']
    assert ('head_trunk_0' in params) == split
    zeroed = {k: jax.tree_util.tree_map(jnp.zeros_like, v) if k.startswith('trunk_') else v
              for k, v in params.items()}
    before = inverse.apply({'params': params}, x, y, location, angle)
    after = inverse.apply({'params': zeroed}, x, y, location, angle)
    assert not np.allclose(before[0], after[0])         # The location head reads the trunk.
    for head in (1, 2):                                 # The others: only if they share it.
      assert np.allclose(before[head], after[head]) == split
  config = default.get_config('tiny')
  assert poke_model.ModelSpec.from_config(config).split_trunk
  with config.unlocked():
    del config.model['split_trunk']
  assert not poke_model.ModelSpec.from_config(config).split_trunk


def test_model_options_train_and_decode():
  config = default.get_config('tiny')
  with config.unlocked():
    config.model.feature_dim = 0
    config.model.local_heads = True
    config.model.keypoints = 2
    config.train.augment = 'mirror'
  state = trainer.create_train_state(config, jax.random.PRNGKey(0))
  batch = networks.example_batch(poke_model.ModelSpec.from_config(config), 4)
  state, metrics = jax.jit(lambda s, b: trainer.train_step(config, s, b))(state, batch)
  assert np.isfinite(float(metrics['loss']))
  model = networks.make_model(config)
  (loc, ang, length), probs = model.apply({'params': state.params}, batch['image_before'],
                                          batch['image_after'],
                                          method=poke_model.PokeModel.decode)
  assert loc.shape == ang.shape == length.shape == (4,)
  np.testing.assert_allclose(np.asarray(probs[1]).sum(-1), 1.0, rtol=1e-5)


def test_slices_pool_matches_reduce_window():
  """`max_pool`'s strided slices: the values of nn.max_pool and, without ties, its gradient."""
  x = jax.random.normal(jax.random.key(0), (2, 13, 15, 4))   # Odd sizes: VALID windows.
  a, b = (poke_model.max_pool(x, impl) for impl in ('window', 'slices'))
  assert a.shape == (2, 6, 7, 4)
  np.testing.assert_array_equal(a, b)
  w = jax.random.normal(jax.random.key(1), a.shape)
  grads = [jax.grad(lambda x: jnp.sum(poke_model.max_pool(x, impl) * w))(x)
           for impl in ('window', 'slices')]
  np.testing.assert_allclose(grads[0], grads[1], rtol=1e-6, atol=1e-6)


def test_forward_loss_is_the_l1_distance_over_features():
  """L_fwd sums |predicted - encoded| over the feature vector, averages over the batch and
  measures it in units of the encoded features' mean length; lambda weighs it into the
  loss, and lambda = 0 is the inverse-only loss."""
  config = default.get_config('tiny')
  state = trainer.create_train_state(config, jax.random.PRNGKey(0))
  rng = np.random.default_rng(0)
  model = networks.make_model(config)
  batch = networks.example_batch(model.spec, 4)
  batch['image_before'] = jnp.asarray(rng.integers(0, 256, batch['image_before'].shape), jnp.uint8)
  batch['image_after'] = jnp.asarray(rng.integers(0, 256, batch['image_after'].shape), jnp.uint8)
  _, metrics = losses.joint_loss(state.params, model, batch, config.model.fwd_weight)
  u = losses.normalize_poke(batch['poke'], model.spec)
  _, x_next, x_pred, _ = model.apply({'params': state.params}, batch['image_before'],
                                     batch['image_after'], batch['location_bin'],
                                     batch['angle_bin'], u)
  x_pred, x_next = np.asarray(x_pred, np.float64), np.asarray(x_next, np.float64)
  expected = (np.mean(np.sum(np.abs(x_pred - x_next), -1))
              / np.mean(np.linalg.norm(x_next, axis=-1)))
  np.testing.assert_allclose(float(metrics['forward_loss']), expected, rtol=1e-5)
  np.testing.assert_allclose(float(metrics['forward_term']),
                             config.model.fwd_weight * expected, rtol=1e-5)
  np.testing.assert_allclose(float(metrics['loss']),
                             float(metrics['inverse_loss'] + metrics['forward_term']), rtol=1e-6)
  _, inverse_only = losses.joint_loss(state.params, model, batch, 0.0)
  assert float(inverse_only['loss']) == float(inverse_only['inverse_loss'])


def test_model_spec_holds_what_the_model_reads():
  """The model depends on its spec alone: fields outside it leave the spec (and so the
  compiled model) unchanged, a run's config without the optional fields gets their
  defaults, and bad settings fail when the spec is made."""
  config = default.get_config('tiny')
  spec = poke_model.ModelSpec.from_config(config)
  other = config.copy_and_resolve_references()
  with other.unlocked():
    other.eval.num_episodes += 1
    other.train.learning_rate *= 2
    other.model.fwd_weight = 0.0
    for field in ('keypoints', 'local_heads', 'dropout', 'pool'):
      del other.model[field]
  assert poke_model.ModelSpec.from_config(other) == spec and hash(spec) == hash(spec)
  assert networks.make_model(config).spec.image_size == (config.render.height, config.render.width)
  with config.unlocked():
    config.model.local_heads, config.model.feature_dim = True, 8
  with pytest.raises(ValueError, match='local_heads needs model.feature_dim=0'):
    networks.make_model(config)
