"""Model options and augmentation: the symmetries' geometry and labels, keypoints, local heads."""

import flax.linen as nn
import jax
import jax.numpy as jnp
import numpy as np
import pytest

from poke_jax.configs import default
from poke_jax.data import labels
from poke_jax.data import symmetry
from poke_jax.models import losses
from poke_jax.models import networks
from poke_jax.models import poke_model
from poke_jax.training import augment
from poke_jax.training import trainer


def test_the_squares_symmetries_see_the_moved_table(world):
  """The premise of the augmentations: under the mirror in x (columns reversed), the
  mirror in y (rows reversed) and the swap of x and y (the anti-transpose), a pixel looks
  at the table point that the symmetry moves its own to."""
  origins, dirs = world.renderer.pixel_rays(world.renderer.default_params())
  h, w = world.renderer.height, world.renderer.width
  origins, dirs = np.asarray(origins).reshape(h, w, 3), np.asarray(dirs).reshape(h, w, 3)
  hit = origins + (-origins[..., 2] / dirs[..., 2])[..., None] * dirs
  x, y = hit[..., 0], hit[..., 1]
  np.testing.assert_allclose(x[:, ::-1], -x, atol=1e-5)
  np.testing.assert_allclose(y[:, ::-1], y, atol=1e-5)
  np.testing.assert_allclose(x[::-1], x, atol=1e-5)
  np.testing.assert_allclose(y[::-1], -y, atol=1e-5)
  anti = lambda a: a[::-1, ::-1].T
  np.testing.assert_allclose(anti(x), y, atol=1e-5)
  np.testing.assert_allclose(anti(y), x, atol=1e-5)


def _random_batch(config, n=64, seed=0):
  bins = labels.Bins.from_config(config)
  size = config.render.height
  rng = np.random.default_rng(seed)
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
  return batch, pixel, theta, bins


@pytest.mark.parametrize('kind,count', [('mirror', 2), ('flips', 4), ('dihedral', 8)])
def test_symmetries_move_images_and_labels_together(kind, count):
  """Each augmented pair shows one of the kind's symmetries of its images (found by
  comparing them with all 8), and its bins and poke are those that the same symmetry
  gives the poke's pixel and angle, computed here from the geometry."""
  config = default.get_config('default')
  batch, pixel, theta, bins = _random_batch(config)
  size = config.render.height
  out = jax.tree_util.tree_map(np.asarray, augment.symmetries(
      batch, jax.random.key(0), config, kind))
  x, y, length = batch['poke'][:, 0], batch['poke'][:, 1], batch['poke'][:, 3]
  r, c = pixel[:, 0], pixel[:, 1]
  last = size - 1
  # Symmetry (swap, mirror x, mirror y): image, pixel, poke point and angle, in that order.
  candidates = {}
  for swap in (False, True):
    for fx in (False, True):
      for fy in (False, True):
        im = lambda a, s=swap, fx=fx, fy=fy: (
            (lambda b: b[:, ::-1] if fy else b)(
                (lambda b: b[:, :, ::-1] if fx else b)(
                    np.swapaxes(a[:, ::-1, ::-1], 1, 2) if s else a)))
        pr, pc, px, py, t = (last - c, last - r, y, x, np.pi / 2 - theta) if swap else (
            r, c, x, y, theta)
        if fx:
          pc, px, t = last - pc, -px, np.pi - t
        if fy:
          pr, py, t = last - pr, -py, -t
        candidates[(swap, fx, fy)] = (im, np.stack([pr, pc], -1), px, py, t)
  seen = set()
  for i in range(len(pixel)):
    match = [key for key, (im, *_) in candidates.items()
             if np.array_equal(out['image_before'][i], im(batch['image_before'][i:i + 1])[0])]
    assert len(match) == 1
    im, pix, px, py, t = candidates[match[0]]
    seen.add(match[0])
    np.testing.assert_array_equal(out['image_after'][i], im(batch['image_after'][i:i + 1])[0])
    assert out['location_bin'][i] == labels.location_bin(bins, pix[i], size, size)
    assert out['angle_bin'][i] == labels.angle_bin(bins, t[i])
    np.testing.assert_allclose(out['poke'][i], [px[i], py[i], t[i], length[i]], atol=1e-5)
  assert len(seen) == count
  np.testing.assert_array_equal(out['length_bin'], batch['length_bin'])


def test_augmentations_that_need_a_top_down_square_view_refuse_others():
  config = default.get_config('default')
  with config.unlocked():
    config.train.augment = 'flips'
    config.render.camera = 'kinect_oblique'
  with pytest.raises(ValueError, match='top-down camera'):
    augment.check(config)
  with config.unlocked():
    config.train.augment = 'dihedral'
    config.render.camera = 'kinect'
    config.render.width = 96
  with pytest.raises(ValueError, match='square images'):
    augment.check(config)
  with config.unlocked():
    config.train.augment = 'rotate'
  with pytest.raises(ValueError, match="unknown train.augment 'rotate'"):
    augment.check(config)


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
  # Jitted: a program for all bins allowed (any stop threshold), one for some.
  decode = jax.jit(lambda allowed, t: model.apply(
      {'params': state.params}, batch['image_before'], batch['image_after'], allowed=allowed,
      stop_probability=t, method=poke_model.PokeModel.decode))
  (loc, ang, length), probs = decode(None, 0.5)
  assert loc.shape == ang.shape == length.shape == (4,)
  np.testing.assert_allclose(np.asarray(probs[1]).sum(-1), 1.0, rtol=1e-5)
  # `allowed` leaves out the bins it excludes; none allowed means all are.
  allowed = np.ones(probs[0].shape, bool)
  allowed[np.arange(4), np.asarray(loc)] = False
  allowed[3] = False
  (loc2, _, _), probs2 = decode(allowed, 0.5)
  masked = np.where(allowed[:3], np.asarray(probs[0][:3]), -1)
  np.testing.assert_array_equal(np.asarray(loc2[:3]), masked.argmax(-1))
  assert int(loc2[3]) == int(loc[3])
  np.testing.assert_array_equal(probs2[0], probs[0])
  # 'No poke' wherever its probability reaches `stop_probability`.
  p_stop = np.asarray(probs[2])[:, -1]
  for t in (np.sort(p_stop)[1:3].mean(), 1.0):   # Between two of them: no rounding ties.
    (_, _, length3), _ = decode(None, float(t))
    np.testing.assert_array_equal(np.asarray(length3) == config.data.length_bins, p_stop >= t)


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


@pytest.mark.parametrize('kernel,stride,size', [(11, 4, (35, 38)), (5, 2, (16, 17))])
def test_space_to_depth_conv1_is_the_strided_convolution(kernel, stride, size):
  """`SpaceToDepthConv` has nn.Conv's parameters, initialized alike, and computes its
  VALID strided convolution, values and gradients, on image sizes that do and do not fill
  the last block (AlexNet's 11/4 and the default model's 5/2); `model.conv1` names one of
  the two."""
  x = jax.random.normal(jax.random.key(0), (2, *size, 3))
  direct = nn.Conv(8, (kernel, kernel), (stride, stride), padding='VALID')
  blocks = poke_model.SpaceToDepthConv(8, kernel, stride)
  params = direct.init(jax.random.key(1), x)
  same = blocks.init(jax.random.key(1), x)
  jax.tree_util.tree_map(np.testing.assert_array_equal, params, same)
  params = jax.tree_util.tree_map(   # A bias that is not zero.
      lambda p: p + jax.random.normal(jax.random.key(2), p.shape), params)
  a, b = direct.apply(params, x), blocks.apply(params, x)
  assert a.shape == (2, (size[0] - kernel) // stride + 1, (size[1] - kernel) // stride + 1, 8)
  np.testing.assert_allclose(a, b, rtol=1e-5, atol=1e-5)
  w = jax.random.normal(jax.random.key(3), a.shape)
  grads = [jax.grad(lambda p, x: jnp.sum(m.apply(p, x) * w), argnums=(0, 1))(params, x)
           for m in (direct, blocks)]
  jax.tree_util.tree_map(lambda u, v: np.testing.assert_allclose(u, v, rtol=1e-4, atol=1e-4),
                         *grads)
  config = default.get_config('tiny')
  config.model.conv1 = 'blocks'
  with pytest.raises(ValueError, match="model.conv1='blocks'"):
    poke_model.check_config(config)


def test_forward_loss_is_the_l1_distance_over_features():
  """L_fwd sums |predicted - encoded| over the feature vector, averages over the batch and
  measures it in units of the encoded features' mean length (and `forward_unchanged` the
  same for x_t as the prediction); lambda weighs it into the loss, and lambda = 0 is the
  inverse-only loss."""
  config = default.get_config('tiny')
  state = trainer.create_train_state(config, jax.random.PRNGKey(0))
  rng = np.random.default_rng(0)
  model = networks.make_model(config)
  batch = networks.example_batch(model.spec, 4)
  batch['image_before'] = jnp.asarray(rng.integers(0, 256, batch['image_before'].shape), jnp.uint8)
  batch['image_after'] = jnp.asarray(rng.integers(0, 256, batch['image_after'].shape), jnp.uint8)
  loss_metrics = jax.jit(lambda weight: losses.joint_loss(state.params, model, batch, weight)[1])
  metrics = loss_metrics(config.model.fwd_weight)
  u = losses.normalize_poke(batch['poke'], model.spec)
  x_t, x_next, x_pred, _ = jax.jit(model.apply)({'params': state.params}, batch['image_before'],
                                                batch['image_after'], batch['location_bin'],
                                                batch['angle_bin'], u)
  x_t, x_pred, x_next = (np.asarray(x, np.float64) for x in (x_t, x_pred, x_next))
  unit = np.mean(np.linalg.norm(x_next, axis=-1))
  expected = np.mean(np.sum(np.abs(x_pred - x_next), -1)) / unit
  np.testing.assert_allclose(float(metrics['forward_loss']), expected, rtol=1e-5)
  np.testing.assert_allclose(float(metrics['forward_unchanged']),
                             np.mean(np.sum(np.abs(x_t - x_next), -1)) / unit, rtol=1e-5)
  np.testing.assert_allclose(float(metrics['forward_term']),
                             config.model.fwd_weight * expected, rtol=1e-5)
  np.testing.assert_allclose(float(metrics['loss']),
                             float(metrics['inverse_loss'] + metrics['forward_term']), rtol=1e-6)
  inverse_only = loss_metrics(0.0)
  assert float(inverse_only['loss']) == float(inverse_only['inverse_loss'])


def test_residual_forward_model_adds_the_change_to_held_features():
  """model.forward_residual: the forward model's output is x_t plus what the same MLP
  predicts without the skip, and the skip passes no gradient to x_t (the encoder learns
  through the MLP's input alone, as without it)."""
  x = jax.random.normal(jax.random.key(0), (3, 8))
  u = jax.random.normal(jax.random.key(1), (3, 5))
  plain, residual = (poke_model.ForwardModel(16, residual=r) for r in (False, True))
  params = plain.init(jax.random.key(2), x, u)
  np.testing.assert_allclose(residual.apply(params, x, u), plain.apply(params, x, u) + x,
                             rtol=1e-6, atol=1e-6)
  w = jax.random.normal(jax.random.key(3), (3, 8))
  grads = [jax.grad(lambda x: jnp.sum(m.apply(params, x, u) * w))(x) for m in (plain, residual)]
  np.testing.assert_allclose(grads[1], grads[0], rtol=1e-6, atol=1e-6)
  config = default.get_config('tiny')
  config.model.forward_residual = True
  assert poke_model.ModelSpec.from_config(config).forward_residual
  with config.unlocked():   # A run's config from before the field: no skip.
    del config.model['forward_residual']
  assert not poke_model.ModelSpec.from_config(config).forward_residual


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


def test_decoding_over_the_dihedral_views_is_equivariant():
  """Greedy decoding with `views='dihedral'` averages each head over the 8 moved views, so
  that moving the pair by a symmetry moves its decoded distributions with it exactly;
  `views='none'` is the plain decoding (the location head's softmax)."""
  config = default.get_config('tiny')
  with config.unlocked():
    config.model.feature_dim = 0
    config.model.local_heads = True
    config.model.glimpse = 8           # Its windows move with the views too,
    config.model.pixel_map = 4         # and the pixel map with them,
    config.model.pixel_local = True    # its channels around the location too.
  model = networks.make_model(config)
  params = networks.init_params(model, jax.random.PRNGKey(3))
  rng = np.random.default_rng(0)     # Random images: no symmetric ties between bins.
  size = config.render.height
  before, after = (rng.integers(0, 256, (3, size, size, 3), dtype=np.uint8) for _ in range(2))
  decode = jax.jit(lambda a, b, views: model.apply({'params': params}, a, b, views=views,
                                                   method=poke_model.PokeModel.decode),
                   static_argnums=2)
  _, (plain, _, _) = decode(before, after, 'none')
  apply = _jitted_apply(model, params)
  h = apply(poke_model.PokeModel.inverse_hidden,
            *apply(poke_model.PokeModel.encode_pair, before, after), before, after)
  np.testing.assert_allclose(plain, jax.nn.softmax(apply(poke_model.PokeModel.location_logits, h)),
                             rtol=1e-5)
  (loc, ang, length), probs = decode(before, after, 'dihedral')
  g, a = config.data.location_grid, config.data.angle_bins
  loc_perm, ang_perm = symmetry.permutations('dihedral', g, a)
  for e, element in enumerate(symmetry.elements('dihedral')):
    moved_before, moved_after = before, after
    for generator in element:
      moved_before = symmetry.images(moved_before, generator)
      moved_after = symmetry.images(moved_after, generator)
    (m_loc, m_ang, m_len), m_probs = decode(moved_before, moved_after, 'dihedral')
    np.testing.assert_allclose(np.asarray(m_probs[0])[:, loc_perm[e]], probs[0],
                               rtol=1e-4, atol=1e-7)
    np.testing.assert_array_equal(m_loc, loc_perm[e][loc])
    np.testing.assert_allclose(np.asarray(m_probs[1])[:, ang_perm[e]], probs[1],
                               rtol=1e-4, atol=1e-7)
    np.testing.assert_array_equal(m_ang, ang_perm[e][ang])
    np.testing.assert_allclose(m_probs[2], probs[2], rtol=1e-4, atol=1e-7)
    np.testing.assert_array_equal(m_len, length)


def _tiny_with_local_heads(**fields):
  """The tiny config with the local heads (and `fields` of `model` set), its model and
  freshly initialized parameters."""
  config = default.get_config('tiny')
  with config.unlocked():
    config.model.feature_dim = 0
    config.model.local_heads = True
    for name, value in fields.items():
      config.model[name] = value
  model = networks.make_model(config)
  return config, model, networks.init_params(model, jax.random.PRNGKey(0))


def _jitted_apply(model, params):
  """`apply(method, *args)`: `model.apply` of `method` with `params`, jitted (a program per
  method and argument shapes, not one per operation)."""
  fn = jax.jit(lambda p, *args, method: model.apply({'params': p}, *args, method=method),
               static_argnames='method')
  return lambda method, *args: fn(params, *args, method=method)


def test_location_map_adds_a_cell_logit_to_every_bin_of_its_cell():
  """`model.location_map`: the location logits are the dense head's plus one logit per
  conv5 cell, the same for every bin whose centre lies in that cell; and it needs the
  local heads' maps."""
  config, model, params = _tiny_with_local_heads(location_map=True)
  batch = networks.example_batch(poke_model.ModelSpec.from_config(config), 2)
  rng = np.random.default_rng(0)
  before = rng.integers(0, 256, batch['image_before'].shape, dtype=np.uint8)
  after = rng.integers(0, 256, batch['image_after'].shape, dtype=np.uint8)
  apply = _jitted_apply(model, params)
  h = apply(poke_model.PokeModel.inverse_hidden,
            *apply(poke_model.PokeModel.encode_pair, before, after))
  logits = np.asarray(apply(poke_model.PokeModel.location_logits, h))
  dense_only = jax.tree_util.tree_map(lambda x: x, params)
  for name in list(dense_only['inverse']):
    if name.startswith('map_head'):
      dense_only['inverse'][name] = jax.tree_util.tree_map(jnp.zeros_like,
                                                           dense_only['inverse'][name])
  dense = np.asarray(model.apply({'params': dense_only}, h,
                                 method=poke_model.PokeModel.location_logits))
  extra = (logits - dense).reshape(2, 20, 20)
  mh = poke_model.ModelSpec.from_config(config).feature_map_shape[0]
  cell = (np.arange(20) * 2 + 1) * mh // 40
  for r in range(20):
    for c in range(20):
      same = (cell == cell[r])[:, None] & (cell == cell[c])[None, :]
      np.testing.assert_allclose(extra[:, same] - extra[:, r, c][:, None], 0.0, atol=1e-6)
  assert np.ptp(extra) > 0
  with config.unlocked():
    config.model.local_heads = False
  with pytest.raises(ValueError, match='location_map needs model.local_heads'):
    poke_model.ModelSpec.from_config(config)


def test_goal_offset_points_from_the_location_to_the_goal_maps_soft_argmax():
  """`model.goal_offset`: with the goal map's last convolution zeroed its soft-argmax is
  the map's centre, so the heads read the offset from the location bin's centre to it
  (in map heights), its unit vector and its length."""
  config, model, params = _tiny_with_local_heads(goal_offset=True)
  params['inverse']['goal_head_1'] = jax.tree_util.tree_map(
      jnp.zeros_like, params['inverse']['goal_head_1'])
  rng = np.random.default_rng(0)
  size = config.render.height
  before, after = (rng.integers(0, 256, (2, size, size, 3), dtype=np.uint8) for _ in range(2))
  apply = _jitted_apply(model, params)
  h = apply(poke_model.PokeModel.inverse_hidden,
            *apply(poke_model.PokeModel.encode_pair, before, after))
  location = jnp.array([0, 20 * 13 + 7])      # Bins (0, 0) and (13, 7) of 20 x 20.
  offset = np.asarray(model.apply({'params': params}, h, location,
                                  method=lambda m, h, l: m.inverse._goal_offset(h, l)))
  mh, mw, _ = poke_model.ModelSpec.from_config(config).feature_map_shape
  for i, (r, c) in enumerate([(0, 0), (13, 7)]):
    here = np.array([(r + 0.5) * mh / 20 - 0.5, (c + 0.5) * mw / 20 - 0.5])
    expected = (np.array([(mh - 1) / 2, (mw - 1) / 2]) - here) / mh
    np.testing.assert_allclose(offset[i, :2], expected, atol=1e-5)
    np.testing.assert_allclose(offset[i, 4], np.linalg.norm(expected), atol=1e-5)
    np.testing.assert_allclose(offset[i, 2:4], expected / np.linalg.norm(expected), atol=1e-4)
  angle = apply(poke_model.PokeModel.angle_logits, h, location)
  assert angle.shape == (2, config.data.angle_bins) and np.all(np.isfinite(angle))


def test_one_hidden_state_serves_many_candidate_locations():
  """The angle and length heads read one pair's `h` (one row) for B candidate locations
  as they read B repeated rows, and the location features computed once (passed to both
  heads) are those each head computes alone."""
  config, model, params = _tiny_with_local_heads(glimpse=8, goal_offset=True, pixel_map=4,
                                                 pixel_local=True)
  rng = np.random.default_rng(1)
  size = config.render.height
  before, after = (rng.integers(0, 256, (1, size, size, 3), dtype=np.uint8) for _ in range(2))
  apply = _jitted_apply(model, params)
  h = apply(poke_model.PokeModel.inverse_hidden,
            *apply(poke_model.PokeModel.encode_pair, before, after), before, after)
  location = jnp.array([0, 19, 20 * 10 + 5, 399])
  angle = jnp.array([0, 3, 17, 35]) % config.data.angle_bins
  h_rows = jnp.repeat(h, 4, 0)
  features = apply(poke_model.PokeModel.location_features, h, location)
  np.testing.assert_allclose(
      features, apply(poke_model.PokeModel.location_features, h_rows, location), atol=1e-6)
  for method, args in ((poke_model.PokeModel.angle_logits, (location,)),
                       (poke_model.PokeModel.length_logits, (location, angle))):
    repeated = apply(method, h_rows, *args)
    assert repeated.shape[0] == 4 and np.all(np.isfinite(repeated))
    np.testing.assert_allclose(apply(method, h, *args), repeated, atol=1e-5)
    np.testing.assert_allclose(apply(method, h, *args, features), repeated, atol=1e-5)
  assert not np.allclose(features[0], features[1])   # The features do depend on the location.


def _with_a_changed_corner(seed, **fields):
  """`_tiny_with_local_heads(**fields)` and random images before and after [1, H, W, 3],
  with the after-image again with its top-left 4 x 4 pixels inverted."""
  config, model, params = _tiny_with_local_heads(**fields)
  rng = np.random.default_rng(seed)
  size = config.render.height
  before, after = (rng.integers(0, 256, (1, size, size, 3), dtype=np.uint8) for _ in range(2))
  changed = after.copy()
  changed[:, :4, :4] = 255 - changed[:, :4, :4]
  return config, model, params, (before, after, changed)


def test_pixel_map_scores_each_bin_from_the_pixels_around_its_centre():
  """`model.pixel_map`: each location bin's logit gains the value of a half-resolution map
  of convolutions over both images at the bin centre's cell, so that changing pixels in
  one corner moves the logits of the bins there and of no bin across the image."""
  config, model, params, (before, after, changed) = _with_a_changed_corner(2, pixel_map=4)
  size = config.render.height
  apply = _jitted_apply(model, params)
  pixel_logits = lambda b, a: np.asarray(model.apply(
      {'params': params}, apply(poke_model.PokeModel.inverse_hidden,
                                *apply(poke_model.PokeModel.encode_pair, b, a), b, a),
      method=lambda m, h: m.inverse._pixel_logits(h))).reshape(20, 20)
  base, moved = pixel_logits(before, after), pixel_logits(before, changed)
  assert not np.allclose(base[0, 0], moved[0, 0])
  np.testing.assert_array_equal(base[10:, :], moved[10:, :])   # Over 8 pixels away.
  np.testing.assert_array_equal(base[:, 10:], moved[:, 10:])
  # The location logits are the dense head's plus the map's.
  h = apply(poke_model.PokeModel.inverse_hidden,
            *apply(poke_model.PokeModel.encode_pair, before, after), before, after)
  with config.unlocked():
    config.model.pixel_map = 0
  without = networks.make_model(config)
  dense_and_map = model.apply({'params': params}, h, method=poke_model.PokeModel.location_logits)
  dense_params = {k: v for k, v in params.items()}
  dense_params['inverse'] = {k: v for k, v in params['inverse'].items()
                             if not k.startswith('pixel_head')}
  dense_width = h.shape[1] - 2 * size * size * 3 - config.data.location_grid ** 2
  dense = without.apply({'params': dense_params}, h[:, :dense_width],
                        method=poke_model.PokeModel.location_logits)
  np.testing.assert_allclose(dense_and_map, dense + base.reshape(1, -1), rtol=1e-5, atol=1e-5)
  with config.unlocked():
    config.model.pixel_map = -1
  with pytest.raises(ValueError, match='model.pixel_map=-1'):
    poke_model.ModelSpec.from_config(config)


def test_pixel_local_gives_the_angle_and_length_heads_the_pixel_map_around_the_location():
  """`model.pixel_local`: the angle and length heads also read the pixel map's hidden
  channels resized to the location grid, in the 3 x 3 bins around the location (clipped
  at the grid's edges): the window holds exactly those values, pixels changed in one
  corner move it there and not across the image, the heads' logits depend on it, and the
  option needs the pixel map."""
  config, model, params, (before, after, changed) = _with_a_changed_corner(
      3, pixel_map=4, pixel_local=True)
  g, c = config.data.location_grid, 4
  apply = _jitted_apply(model, params)
  hidden = lambda b, a: apply(poke_model.PokeModel.inverse_hidden,
                              *apply(poke_model.PokeModel.encode_pair, b, a), b, a)
  window = lambda h, location: np.asarray(model.apply(
      {'params': params}, h, location, method=lambda m, h, l: m.inverse._pixel_window(h, l)))

  def per_bin(b, a):
    """The pixel map's hidden channels on the grid, [g, g, c], from its own layers."""
    def fn(m, b, a):
      scaled = lambda images: poke_model.scaled_pixels(images, jnp.float32)
      x = jnp.concatenate([scaled(b), scaled(a), scaled(a) - scaled(b)], -1)
      for layer in m.inverse.pixel_head[:-1]:
        x = nn.relu(layer(x))
      return jax.image.resize(x, (1, g, g, c), 'linear', antialias=True)[0]
    return np.asarray(model.apply({'params': params}, b, a, method=fn))

  corner, middle, far = jnp.array([0]), jnp.array([g * 10 + 5]), jnp.array([g * 15 + 15])
  h, h_changed = hidden(before, after), hidden(before, changed)
  expected = per_bin(before, after)
  np.testing.assert_allclose(window(h, middle).reshape(3, 3, c), expected[9:12, 4:7],
                             rtol=1e-5, atol=1e-6)
  np.testing.assert_allclose(window(h, corner).reshape(3, 3, c),
                             expected[[0, 0, 1]][:, [0, 0, 1]], rtol=1e-5, atol=1e-6)
  assert not np.allclose(window(h, corner), window(h_changed, corner))
  np.testing.assert_array_equal(window(h, far), window(h_changed, far))
  # The location's features end with the window, and the heads read it: the same
  # features but for those 9 c columns, taken from the changed pair, change both heads'
  # logits.
  features = apply(poke_model.PokeModel.location_features, h, corner)
  np.testing.assert_allclose(features[:, -9 * c:], window(h, corner), rtol=1e-6)
  moved = np.asarray(features).copy()
  moved[:, -9 * c:] = window(h_changed, corner)
  for method, args in ((poke_model.PokeModel.angle_logits, (corner,)),
                       (poke_model.PokeModel.length_logits, (corner, jnp.array([3])))):
    assert not np.allclose(apply(method, h, *args, features),
                           apply(method, h, *args, jnp.asarray(moved)))
  with config.unlocked():
    config.model.pixel_map = 0
  with pytest.raises(ValueError, match='pixel_local needs model.pixel_map'):
    poke_model.ModelSpec.from_config(config)


def test_glimpse_reads_both_images_pixels_around_the_location():
  """`model.glimpse`: the angle and length heads read both images' g x g pixels centred on
  the location bin's centre, moved inside the image at its edges; `h` needs the images."""
  config, model, params = _tiny_with_local_heads(glimpse=8)
  rng = np.random.default_rng(0)
  size = config.render.height                     # 32: bins of 1.6 pixels.
  before, after = (rng.integers(0, 256, (2, size, size, 3), dtype=np.uint8) for _ in range(2))
  apply = _jitted_apply(model, params)
  features = apply(poke_model.PokeModel.encode_pair, before, after)
  h = apply(poke_model.PokeModel.inverse_hidden, *features, before, after)
  location = jnp.array([20 * 10 + 5, 19])         # Bins (10, 5) and (0, 19) of 20 x 20.
  window = np.asarray(model.apply({'params': params}, h, location,
                                  method=lambda m, h, l: m.inverse._window(h, l)))
  scaled = lambda images: images / 255.0 - 0.5
  # Bin (10, 5)'s centre is pixel (16.3, 8.3): the window's corner (12.8, 4.8) rounds to
  # (13, 5). Bin (0, 19)'s (0.3, 30.7) puts its corner at (-3, 27), moved to (0, 24).
  for i, (r, c) in enumerate([(13, 5), (0, 24)]):
    for k, images in enumerate((before, after)):
      np.testing.assert_allclose(window[i, k], scaled(images[i, r:r + 8, c:c + 8]), atol=1e-6)
  angle = apply(poke_model.PokeModel.angle_logits, h, location)
  assert angle.shape == (2, config.data.angle_bins) and np.all(np.isfinite(angle))
  with pytest.raises(ValueError, match='hidden_state needs the images'):
    apply(poke_model.PokeModel.inverse_hidden, *features)
  with config.unlocked():
    config.model.glimpse = size + 1
  with pytest.raises(ValueError, match='model.glimpse=33'):
    poke_model.ModelSpec.from_config(config)
