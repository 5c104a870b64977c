"""The paper's joint model: a Siamese AlexNet-style encoder, an inverse and a forward model.

Encoder: the first five convolutions of AlexNet (conv1 96x11x11/4, conv2 256x5x5, conv3-5
384, 384, 256 x 3x3; ReLU; max-pooling after conv1, conv2 and conv5), or the same shape
scaled down for small images (`model.encoder`). Both images of a pair go through one
batched call. An optional dense projection turns conv5 into the feature vector x_t.

Inverse model: [x_t, x_t+1] through dense layers, then the discretized poke predicted in
order: location (grid^2 classes), angle given location, length (length_bins + 1, the last
being 'no poke') given location and angle. The conditioning bins come from the labels
(teacher forcing) in training, and from the model's own decoding at inference.

With `model.local_heads` (the default config) the angle and length heads also read both
images' conv5 maps in a 3 x 3 window of cells around the location; with
`model.split_trunk` (the default config) they read a trunk of dense layers of their own
instead of the location head's; with `model.glimpse` they also read both images' pixels
in a window around the location through a small convolutional net of their own.
`hidden_state` carries the trunks' outputs, the maps and the images in one array `h`,
which callers pass along to the heads.

Forward model: [x_t, u_t], u_t the real-valued poke (normalized), through dense layers to
a prediction of x_t+1.
"""

from __future__ import annotations

import dataclasses
import functools
from typing import Sequence

import flax.linen as nn
import jax
import jax.numpy as jnp
import ml_collections
import numpy as np

from poke_jax.data import labels
from poke_jax.data import symmetry


def scaled_pixels(images: jax.Array, dtype) -> jax.Array:
  """uint8 (or float) pixel values in [0, 255] as `dtype` in [-0.5, 0.5]: what the
  encoder and the glimpse read."""
  return images.astype(dtype) / 255.0 - 0.5


class SpaceToDepthConv(nn.Module):
  """A VALID k x k convolution of stride s computed as a ceil(k/s) x ceil(k/s)
  convolution of stride 1 over the image's s x s blocks of pixels, each block's pixels
  stacked as channels (s^2 C of them; the kernel zero-padded to a multiple of s).

  The same function and the same parameters as `nn.Conv(features, (k, k), (s, s),
  'VALID')` (`kernel` [k, k, C, F], `bias` [F], the same initializers), so checkpoints
  serve either. A first convolution of 3 channels and a large stride keeps few input
  channels per multiply; as blocks it has s^2 times more (AlexNet's conv1: 48 against 3).
  """
  features: int
  kernel_size: int
  stride: int
  dtype: jnp.dtype = jnp.float32

  @nn.compact
  def __call__(self, x: jax.Array) -> jax.Array:
    k, s, f = self.kernel_size, self.stride, self.features
    b, h, w, c = x.shape
    kernel = self.param('kernel', nn.initializers.lecun_normal(), (k, k, c, f), jnp.float32)
    bias = self.param('bias', nn.initializers.zeros_init(), (f,), jnp.float32)
    x, kernel, bias = nn.dtypes.promote_dtype(x, kernel, bias, dtype=self.dtype)
    m = -(-k // s)                                   # Blocks one kernel spans.
    rows, cols = (h - k) // s + m, (w - k) // s + m  # Blocks the outputs read.
    # Pixels past the image only meet the kernel's zero padding; pixels past the last
    # block are read by no output.
    x = jnp.pad(x, ((0, 0), (0, max(rows * s - h, 0)), (0, max(cols * s - w, 0)), (0, 0)))
    x = x[:, :rows * s, :cols * s]
    x = x.reshape(b, rows, s, cols, s, c).transpose(0, 1, 3, 2, 4, 5)
    x = x.reshape(b, rows, cols, s * s * c)
    kernel = jnp.pad(kernel, ((0, m * s - k), (0, m * s - k), (0, 0), (0, 0)))
    kernel = kernel.reshape(m, s, m, s, c, f).transpose(0, 2, 1, 3, 4, 5)
    kernel = kernel.reshape(m, m, s * s * c, f)
    y = jax.lax.conv_general_dilated(x, kernel, (1, 1), 'VALID',
                                     dimension_numbers=('NHWC', 'HWIO', 'NHWC'))
    return y + bias


class Encoder(nn.Module):
  """AlexNet's five convolutions (scaled by the config) and an optional projection."""
  features: Sequence[int] = (96, 256, 384, 384, 256)
  conv1_kernel: int = 11
  conv1_stride: int = 4
  conv2_kernel: int = 5
  pools: Sequence[int] = (1, 2, 5)  # Convolutions followed by 3x3/2 max-pooling, as AlexNet.
  feature_dim: int = 0          # 0: no projection; x_t is the flattened conv5 output.
  keypoints: int = 0            # k > 0: append conv k's spatial soft-argmax (`keypoints`).
  dtype: jnp.dtype = jnp.float32
  pool: str = 'slices'          # `max_pool`'s implementation.
  conv1: str = 'direct'         # conv1 as one strided convolution or `SpaceToDepthConv`.

  @nn.compact
  def __call__(self, images: jax.Array) -> jax.Array:
    """uint8 or float images [B, H, W, 3] -> features [B, D]."""
    x = scaled_pixels(images, self.dtype)
    kernels = (self.conv1_kernel, self.conv2_kernel, 3, 3, 3)
    strides = (self.conv1_stride, 1, 1, 1, 1)
    for i, (f, k, s) in enumerate(zip(self.features, kernels, strides)):
      if i == 0 and self.conv1 == 'space_to_depth':
        conv = SpaceToDepthConv(f, k, s, dtype=self.dtype, name='conv1')
      else:
        conv = nn.Conv(f, (k, k), (s, s), padding='VALID' if i == 0 else 'SAME',
                       dtype=self.dtype, name=f'conv{i + 1}')
      x = nn.relu(conv(x))
      if i + 1 == self.keypoints:
        scale = self.param('keypoint_scale', nn.initializers.ones, (f,))
        points = keypoints(x, scale).astype(self.dtype)
      if i + 1 in self.pools and min(x.shape[1:3]) >= 3:  # Tiny images skip late pools.
        x = max_pool(x, self.pool)
    x = x.reshape(x.shape[0], -1)
    if self.keypoints:
      x = jnp.concatenate([x, points], -1)
    if self.feature_dim:
      x = nn.relu(nn.Dense(self.feature_dim, dtype=self.dtype, name='project')(x))
    return x


POOLS = ('slices', 'window')   # `max_pool`'s implementations (model.pool).
CONV1 = ('direct', 'space_to_depth')   # conv1's implementations (model.conv1).


def max_pool(x: jax.Array, impl: str = 'slices', window: int = 3, stride: int = 2):
  """AlexNet's overlapping max-pooling (3 x 3, stride 2, VALID) of [B, H, W, C] maps.

  'slices' takes the maximum of strided slices, rows then columns: the same values as
  'window' (`nn.max_pool`, XLA's reduce_window), but its gradient is elementwise selects
  and pads that fuse, where reduce_window's is a select-and-scatter (2-3x slower on the
  CPU in a train step's pools). Where a window holds several equal maxima 'slices'
  shares the gradient among them and 'window' gives it to the first: both are gradients.
  """
  if impl not in POOLS:
    raise ValueError(f'model.pool={impl!r}: choose one of {POOLS}')
  if impl == 'window':
    return nn.max_pool(x, (window, window), (stride, stride))
  for axis in (1, 2):
    n = (x.shape[axis] - window) // stride + 1
    parts = [jax.lax.slice_in_dim(x, k, k + stride * (n - 1) + 1, stride, axis)
             for k in range(window)]
    x = functools.reduce(jnp.maximum, parts)
  return x


def keypoints(maps: jax.Array, scale: jax.Array) -> jax.Array:
  """Spatial soft-argmax (Levine et al. 2016): [B, H, W, C] -> [B, 2C] expected (x, y)
  in [-1, 1] of each channel under a softmax over positions, sharpened by `scale` [C].

  Sub-cell precise coordinates of what each channel responds to: their change between the
  two images is the motion the inverse model's angle head must read, which the 6 x 6
  conv5 grid of the 64 x 64 model has cells of about 10 cm for.
  """
  b, h, w, c = maps.shape
  logits = (maps.astype(jnp.float32) * scale).reshape(b, h * w, c)
  weights = jax.nn.softmax(logits, axis=1)
  ys, xs = jnp.meshgrid(jnp.linspace(-1, 1, h), jnp.linspace(-1, 1, w), indexing='ij')
  grid = jnp.stack([xs.ravel(), ys.ravel()], -1)             # [H*W, 2]
  return jnp.einsum('bpc,pk->bck', weights, grid).reshape(b, 2 * c)


def _per_location(fn, rows: jax.Array, *per_location: jax.Array) -> jax.Array:
  """fn(row, *args) for each location's arguments [B, ...]: `rows` [B, ...] pairs with
  them one to one, or its one row [1, ...] serves all B (candidate locations of one
  image pair, read without repeating the row)."""
  if rows.shape[0] == 1 and per_location[0].shape[0] != 1:
    return jax.vmap(fn, in_axes=(None,) + (0,) * len(per_location))(rows[0], *per_location)
  return jax.vmap(fn)(rows, *per_location)


def _around(index: jax.Array, size: int) -> jax.Array:
  """The indices [B, 3] of a map's cells index - 1, index and index + 1 along an axis of
  `size` cells, for indices [B], clipped into the map (the edge cell repeats)."""
  return jnp.clip(index[:, None] + jnp.arange(-1, 2), 0, size - 1)


class InverseModel(nn.Module):
  """Predicts (location, angle, length) bin logits from two feature vectors."""
  num_locations: int = 400
  num_angles: int = 36
  num_lengths: int = 11
  hidden: int = 512
  dtype: jnp.dtype = jnp.float32
  dropout: float = 0.0      # On the trunk's hidden units, in training only.
  # (H, W, C) of the feature map whose flattening leads x_t, and the location grid: the
  # angle and length heads then also read both maps around the poke location (3 x 3
  # cells), which `hidden_state` appends to the trunk's output. () turns this off.
  local_map: Sequence[int] = ()
  grid: int = 20
  # The angle and length heads read a trunk of their own beside the location head's: on
  # one shared trunk the 400-way location head takes the capacity the length head needs.
  split_trunk: bool = False
  # The location logits also get a map of logits over the `local_map` cells, computed by
  # convolutions over both images' maps stacked cell by cell (needs `local_map`): local
  # evidence ("an object stood here before and is gone after") that holds whatever the
  # distance the object moved, where the dense trunk sees only pairs as far apart as one
  # poke moves an object.
  location_map: bool = False
  # The angle and length heads also read the offset from the location bin to the
  # soft-argmax of a learned map over the `local_map` cells (convolutions over both maps,
  # as `location_map`'s): where the goal shows what is to move, at any distance.
  goal_offset: bool = False
  # g > 0: the angle and length heads also read both images' pixels in a g x g window
  # centred on the location bin, through convolutions of their own: a poke's direction
  # and length are a few pixels of motion, which conv5's cells (10 pixels at 64 x 64)
  # after two poolings blur. `hidden_state` then needs the images, of size `image_size`.
  glimpse: int = 0
  image_size: Sequence[int] = ()
  # c > 0: the location logits also get a map of logits at half the image's resolution,
  # from convolutions (c channels) over both images' pixels and their difference: the
  # place where the finger met the object is a matter of millimetres (a stroke 2 cm to
  # one side turns the object as a pose-blind push does,
  # experiments/results/poke_resolution.md), which the location bins resolve to 3.3 cm
  # and conv5's cells to about 11 cm. `hidden_state` then needs the images.
  pixel_map: int = 0
  # With `pixel_map`: the angle and length heads also read the map's c hidden channels,
  # resized to the location grid, in the 3 x 3 bins around the location: the
  # pixels' motion there, on a path of their own. Without it the heads read only what the
  # trunk learns, and with the location learnt by the pixel map the trunk can stay blind
  # to it: in the `paper` variant one seed of two kept its angle and length heads at
  # chance for 5,000 steps (experiments/results/pixel_map.md).
  pixel_local: bool = False

  def setup(self):
    self.trunk = [nn.Dense(self.hidden, dtype=self.dtype), nn.Dense(self.hidden, dtype=self.dtype)]
    if self.split_trunk:
      self.head_trunk = [nn.Dense(self.hidden, dtype=self.dtype),
                         nn.Dense(self.hidden, dtype=self.dtype)]
    self.drop = nn.Dropout(self.dropout)
    self.location_head = nn.Dense(self.num_locations, dtype=self.dtype)
    if self.location_map:
      if not self.local_map:
        raise ValueError('model.location_map needs model.local_heads (the maps it reads)')
      self.map_head = [nn.Conv(self.hidden // 8, (3, 3), padding='SAME', dtype=self.dtype),
                       nn.Conv(1, (1, 1), dtype=self.dtype)]
    if self.goal_offset:
      if not self.local_map:
        raise ValueError('model.goal_offset needs model.local_heads (the maps it reads)')
      self.goal_head = [nn.Conv(self.hidden // 8, (3, 3), padding='SAME', dtype=self.dtype),
                        nn.Conv(1, (1, 1), dtype=self.dtype)]
    if self.glimpse:
      if len(self.image_size) != 2:
        raise ValueError('model.glimpse needs the image size (height, width)')
      self.glimpse_net = [nn.Conv(32, (3, 3), padding='SAME', dtype=self.dtype),
                          nn.Conv(32, (3, 3), (2, 2), padding='SAME', dtype=self.dtype),
                          nn.Conv(64, (3, 3), (2, 2), padding='SAME', dtype=self.dtype),
                          nn.Dense(self.hidden // 2, dtype=self.dtype)]
    if self.pixel_map:
      if len(self.image_size) != 2:
        raise ValueError('model.pixel_map needs the image size (height, width)')
      c = self.pixel_map
      self.pixel_head = [nn.Conv(c, (5, 5), (2, 2), padding='SAME', dtype=self.dtype),
                         nn.Conv(c, (3, 3), padding='SAME', dtype=self.dtype),
                         nn.Conv(1, (1, 1), dtype=self.dtype)]
    self.angle_head = [nn.Dense(self.hidden // 2, dtype=self.dtype),
                       nn.Dense(self.num_angles, dtype=self.dtype)]
    self.length_head = [nn.Dense(self.hidden // 2, dtype=self.dtype),
                        nn.Dense(self.num_lengths, dtype=self.dtype)]

  def _mlp(self, layers, x):
    return layers[1](nn.relu(layers[0](x)))

  @property
  def _trunks_width(self) -> int:
    return self.hidden * (2 if self.split_trunk else 1)

  @property
  def _maps_width(self) -> int:
    return 2 * int(np.prod(self.local_map)) if self.local_map else 0

  def hidden_state(self, x_t, x_next, train: bool = False, before=None, after=None):
    """The trunk's output [B, hidden] (then, with `split_trunk`, the heads' trunk's
    [B, hidden]; then, with `local_map`, both flattened maps; then, with `glimpse` or
    `pixel_map`, both images [B, H, W, 3] `before` and `after` flattened, scaled as the
    encoder's input; then, with `pixel_map`, its logit per location bin and, with
    `pixel_local`, its channels per bin: `_pixel_parts`)."""
    pair = jnp.concatenate([x_t, x_next], -1)
    outputs = []
    for trunk in [self.trunk] + ([self.head_trunk] if self.split_trunk else []):
      h = pair
      for layer in trunk:
        h = self.drop(nn.relu(layer(h)), deterministic=not train or self.dropout == 0)
      outputs.append(h)
    h = jnp.concatenate(outputs, -1)
    if self.local_map:
      n = int(np.prod(self.local_map))
      h = jnp.concatenate([h, x_t[:, :n].astype(h.dtype), x_next[:, :n].astype(h.dtype)], -1)
    if self.glimpse or self.pixel_map:
      if before is None or after is None:
        raise ValueError('model.glimpse and model.pixel_map: hidden_state needs the images '
                         'before and after')
      pixels = lambda images: scaled_pixels(images, h.dtype).reshape(h.shape[0], -1)
      h = jnp.concatenate([h, pixels(before), pixels(after)], -1)
    if self.pixel_map:
      h = jnp.concatenate([h, self._pixel_parts(self._images(h)).astype(h.dtype)], -1)
    return h

  def _maps(self, h):
    """Both images' maps from `h`: [B, 2, H, W, C]."""
    mh, mw, c = self.local_map
    start = self._trunks_width
    return h[:, start:start + self._maps_width].reshape(-1, 2, mh, mw, c)

  @property
  def _pixels_start(self) -> int:
    """Where `pixel_map`'s parts start in `h`: after the trunks, the maps and the images."""
    height, width = self.image_size
    return self._trunks_width + self._maps_width + 2 * height * width * 3

  def _images(self, h):
    """Both images from `h` (with `glimpse` or `pixel_map`): [B, 2, H, W, 3]."""
    height, width = self.image_size
    start = self._trunks_width + self._maps_width
    return h[:, start:self._pixels_start].reshape(-1, 2, height, width, 3)

  def _pixel_parts(self, images):
    """From both images [B, 2, H, W, 3]: `pixel_map`'s map at half their resolution, read
    at the cell of each location bin's centre pixel, [B, grid^2]; then, with
    `pixel_local`, the map's hidden channels resized to the grid (linear and
    antialiased: where the map is the larger, each bin's value is a weighted mean of the
    cells within about a bin of its centre), [B, grid^2 c]; flattened side by side."""
    x = jnp.concatenate([images[:, 0], images[:, 1], images[:, 1] - images[:, 0]], -1)
    for layer in self.pixel_head[:-1]:
      x = nn.relu(layer(x))
    cells = self.pixel_head[-1](x)[..., 0]                       # [B, H / 2, W / 2]
    rows, cols = self._cells(cells.shape[1:])
    parts = [cells[:, rows][:, :, cols].reshape(cells.shape[0], -1)]
    if self.pixel_local:
      b, g = x.shape[0], self.grid
      per_bin = jax.image.resize(x.astype(jnp.float32), (b, g, g, x.shape[-1]), 'linear',
                                 antialias=True)
      parts.append(per_bin.reshape(b, -1).astype(x.dtype))
    return jnp.concatenate(parts, -1)

  def _pixel_logits(self, h):
    """Per location bin [B, grid^2], the logit of `pixel_map`'s map (`_pixel_parts`)."""
    start = self._pixels_start
    return h[:, start:start + self.grid ** 2]

  def _pixel_window(self, h, location):
    """`pixel_local`'s channels of the 3 x 3 bins around each location bin (clipped at the
    grid's edges), flattened: [B, 9 c] (`h` has B rows or one for all B locations)."""
    g, c = self.grid, self.pixel_map
    start = self._pixels_start + g ** 2
    per_bin = h[:, start:start + g * g * c].reshape(-1, g, g, c)
    row, col = jnp.divmod(location, g)
    window = _per_location(lambda m, r, k: m[r][:, k], per_bin, _around(row, g), _around(col, g))
    return window.reshape(window.shape[0], -1)

  def _window(self, h, location):
    """Both images' g x g pixels [B, 2, g, g, 3] centred on each location bin's centre
    (moved inside the image at its edges); `h` has B rows or one for all B locations."""
    height, width = self.image_size
    g = self.glimpse
    images = self._images(h)
    centre = labels.location_centre(labels.Bins(location_grid=self.grid), location,
                                    height, width)
    corner = jnp.round(centre - (g - 1) / 2).astype(jnp.int32)
    corner = jnp.clip(corner, 0, jnp.array([height - g, width - g]))
    return _per_location(lambda im, c: jax.lax.dynamic_slice(
        im, (0, c[0], c[1], 0), (2, g, g, 3)), images, corner)

  def _glimpse(self, h, location):
    """Features [B, hidden / 2] of both images' window around the location (`_window`)
    and of their difference."""
    window = self._window(h, location)
    x = jnp.concatenate([window[:, 0], window[:, 1], window[:, 1] - window[:, 0]], -1)
    for layer in self.glimpse_net[:-1]:
      x = nn.relu(layer(x))
    return nn.relu(self.glimpse_net[-1](x.reshape(x.shape[0], -1)))

  def _cells(self, shape=None):
    """The row and column [grid] of each location grid row and column in a map of
    `shape` (height, width; default the `local_map`): the cell of the bin's centre."""
    mh, mw = self.local_map[:2] if shape is None else shape
    index = jnp.arange(self.grid)
    return (index * 2 + 1) * mh // (2 * self.grid), (index * 2 + 1) * mw // (2 * self.grid)

  def _local(self, h, location):
    """Both maps' 3 x 3 cells around each location bin's cell, flattened: [B, 18 C] (`h`
    has B rows or one for all B locations)."""
    mh, mw, _ = self.local_map
    row, col = jnp.divmod(location, self.grid)
    cell_rows, cell_cols = self._cells()
    rows, cols = _around(cell_rows[row], mh), _around(cell_cols[col], mw)
    window = _per_location(lambda m, r, k: m[:, r][:, :, k], self._maps(h), rows, cols)
    return window.reshape(window.shape[0], -1)

  def _cell_logits(self, layers, h):
    """A map of logits [B, H, W] from convolutions over both images' maps, stacked."""
    maps = self._maps(h)
    x = jnp.concatenate([maps[:, 0], maps[:, 1]], -1)    # [B, H, W, 2C]
    return layers[1](nn.relu(layers[0](x)))[..., 0]

  def _goal_offset(self, h, location):
    """[B, 5]: the offset (rows, columns; in map heights) from the location bin's centre
    to the soft-argmax of the goal map, its unit vector and its length."""
    mh, mw, _ = self.local_map
    weights = jax.nn.softmax(self._cell_logits(self.goal_head, h).astype(jnp.float32)
                             .reshape(-1, mh * mw), -1).reshape(-1, mh, mw)
    target = jnp.stack([jnp.einsum('bhw,h->b', weights, jnp.arange(mh, dtype=jnp.float32)),
                        jnp.einsum('bhw,w->b', weights, jnp.arange(mw, dtype=jnp.float32))], -1)
    here = labels.location_centre(labels.Bins(location_grid=self.grid), location, mh, mw)
    offset = (target - here) / mh
    size = jnp.linalg.norm(offset, axis=-1, keepdims=True)
    return jnp.concatenate([offset, offset / jnp.maximum(size, 1e-3), size], -1)

  def location_features(self, h, location):
    """What the angle and length heads read about the location bins [B] besides the trunk
    and the bins: with `local_map` both maps around each location, with `goal_offset` the
    offset to the goal map's soft-argmax, with `glimpse` the window's features, with
    `pixel_local` the pixel map's channels around it; [B, F]
    (F = 0 without them). `h` has B rows, or one row for B candidate locations of one
    pair (it is not repeated). Both heads read the same features of one location:
    computed once, they can be passed to `angle_logits` and `length_logits`."""
    parts = [self._local(h, location)] if self.local_map else []
    if self.goal_offset:
      parts.append(self._goal_offset(h, location).astype(h.dtype))
    if self.glimpse:
      parts.append(self._glimpse(h, location))
    if self.pixel_local:
      parts.append(self._pixel_window(h, location))
    if not parts:
      return jnp.zeros((location.shape[0], 0), h.dtype)
    return jnp.concatenate(parts, -1)

  def _head_input(self, h, location, onehot, features):
    """What the angle and length heads read: their trunk's output, the conditioning bins
    (one-hot) and the location's features (`location_features`, computed here when
    None)."""
    if features is None:
      features = self.location_features(h, location)
    trunk = h[:, self._trunks_width - self.hidden:self._trunks_width]
    trunk = jnp.broadcast_to(trunk, (onehot.shape[0], self.hidden))
    return jnp.concatenate([trunk, onehot, features.astype(trunk.dtype)], -1)

  def location_logits(self, h):
    logits = self.location_head(h[:, :self.hidden])   # The trunk's part of h.
    if self.location_map:
      cell_logits = self._cell_logits(self.map_head, h)
      rows, cols = self._cells()
      per_bin = cell_logits[:, rows][:, :, cols]         # [B, grid, grid]
      logits = logits + per_bin.reshape(per_bin.shape[0], -1).astype(logits.dtype)
    if self.pixel_map:
      logits = logits + self._pixel_logits(h).astype(logits.dtype)
    return logits

  def angle_logits(self, h, location, features=None):
    """Angle logits [B, angles] given location bins [B] (`h`: B rows or one)."""
    onehot = jax.nn.one_hot(location, self.num_locations, dtype=h.dtype)
    return self._mlp(self.angle_head, self._head_input(h, location, onehot, features))

  def length_logits(self, h, location, angle, features=None):
    """Length logits [B, lengths + 1] given location and angle bins [B] (`h`: B rows or
    one)."""
    onehot = jnp.concatenate([jax.nn.one_hot(location, self.num_locations, dtype=h.dtype),
                              jax.nn.one_hot(angle, self.num_angles, dtype=h.dtype)], -1)
    return self._mlp(self.length_head, self._head_input(h, location, onehot, features))

  def __call__(self, x_t, x_next, location, angle, train: bool = False, before=None,
               after=None):
    """Teacher-forced logits given the true location and angle bins [B] (the images
    `before` and `after` are read with `glimpse` only)."""
    h = self.hidden_state(x_t, x_next, train, before, after)
    features = self.location_features(h, location)
    return (self.location_logits(h), self.angle_logits(h, location, features),
            self.length_logits(h, location, angle, features))


class ForwardModel(nn.Module):
  """Predicts x_t+1 (same size as x_t) from x_t and the real-valued, normalized poke u_t.

  `residual`: the MLP predicts the change, x_t+1 = x_t + f(x_t, u_t). A poke changes a
  few pixels, so most features stay as they are; the paper's MLP, which writes every
  feature from scratch, predicts them farther from the after-image's than x_t itself
  does (`forward_unchanged` in `losses.joint_loss`'s metrics). The skip is held fixed
  (stop-gradient), as L_fwd's target is: the encoder learns through f's input alone, as
  without the skip, and is not pulled to make the features of before and after alike.
  Off by default: on the main job's data, under L1, f learns no change at all
  (experiments/results/design_choices.md).
  """
  hidden: int = 1024
  dtype: jnp.dtype = jnp.float32
  residual: bool = False

  @nn.compact
  def __call__(self, x_t, u_t):
    h = jnp.concatenate([x_t, u_t.astype(x_t.dtype)], -1)
    h = nn.relu(nn.Dense(self.hidden, dtype=self.dtype)(h))
    h = nn.relu(nn.Dense(self.hidden, dtype=self.dtype)(h))
    out = nn.Dense(x_t.shape[-1], dtype=self.dtype)(h)
    return jax.lax.stop_gradient(x_t).astype(out.dtype) + out if self.residual else out


@dataclasses.dataclass(frozen=True)
class ModelSpec:
  """Everything the model reads: its own shape, the label bins, the image size and the
  poke ranges that normalize u_t. A frozen, hashable value (a Flax module field and a
  jit-static argument), so that the model depends on these fields alone, not on the
  config they come from (`from_config`)."""
  image_size: tuple[int, int]           # (H, W) of the camera images.
  location_grid: int                    # Location bins per side (grid^2 classes).
  angle_bins: int
  length_bins: int                      # Executable lengths; one more class is 'no poke'.
  arena_half: float                     # Poke x and y are scaled by it to [-1, 1].
  poke_length: tuple[float, float]      # (shortest, longest) poke in metres.
  features: tuple[int, ...]             # The encoder's five convolutions' channels.
  conv1_kernel: int
  conv1_stride: int
  conv2_kernel: int
  pools: tuple[int, ...]                # Convolutions followed by 3x3/2 max-pooling.
  feature_dim: int                      # 0: x_t is the flattened conv5 map.
  inverse_hidden: int
  forward_hidden: int
  dtype: str                            # Compute dtype (parameters stay float32).
  keypoints: int = 0                    # k > 0: x_t also holds conv k's soft-argmax.
  local_heads: bool = False             # Angle and length heads read conv5 around p.
  dropout: float = 0.0                  # On the inverse trunk's hidden units, in training.
  pool: str = 'slices'                  # `max_pool`'s implementation.
  split_trunk: bool = False             # Angle and length heads on a trunk of their own.
  location_map: bool = False            # Location logits also from convolutions of the maps.
  goal_offset: bool = False             # Angle and length heads read the offset to a goal map.
  glimpse: int = 0                      # Angle and length heads read g x g pixels around p.
  pixel_map: int = 0                    # Location logits also from convolutions of the pixels.
  pixel_local: bool = False             # Angle and length heads read the pixel map around p.
  forward_residual: bool = False        # The forward model predicts x_t+1 - x_t.
  conv1: str = 'direct'                 # conv1's implementation (`CONV1`).

  def __post_init__(self):
    if self.local_heads and self.feature_dim:
      raise ValueError('model.local_heads needs model.feature_dim=0 (the heads read the '
                       'flattened conv5 map that x_t then is)')
    if self.location_map and not self.local_heads:
      raise ValueError('model.location_map needs model.local_heads (it reads the same maps)')
    if self.goal_offset and not self.local_heads:
      raise ValueError('model.goal_offset needs model.local_heads (it reads the same maps)')
    if self.pool not in POOLS:
      raise ValueError(f'model.pool={self.pool!r}: choose one of {POOLS}')
    if self.conv1 not in CONV1:
      raise ValueError(f'model.conv1={self.conv1!r}: choose one of {CONV1}')
    if self.pixel_map < 0:
      raise ValueError(f'model.pixel_map={self.pixel_map}: channels, 0 (off) or more')
    if self.pixel_local and not self.pixel_map:
      raise ValueError('model.pixel_local needs model.pixel_map (the map it reads)')
    if not 0 <= self.glimpse <= min(self.image_size):
      raise ValueError(f'model.glimpse={self.glimpse}: a window of 0 (off) to '
                       f'{min(self.image_size)} pixels (the image size)')

  @classmethod
  def from_config(cls, config: ml_collections.ConfigDict) -> 'ModelSpec':
    """The spec of `config`'s model (its `model`, `data` bins, `render` size and `sim`
    ranges); the optional fields keep their defaults where a run's config lacks them."""
    m, e = config.model, config.model.encoder
    optional = {k: m[k] for k in ('keypoints', 'local_heads', 'dropout', 'pool', 'split_trunk',
                                  'location_map', 'goal_offset', 'glimpse', 'pixel_map',
                                  'pixel_local', 'forward_residual',
                                  'conv1')
                if k in m}
    return cls(image_size=(int(config.render.height), int(config.render.width)),
               location_grid=int(config.data.location_grid),
               angle_bins=int(config.data.angle_bins), length_bins=int(config.data.length_bins),
               arena_half=float(config.sim.arena_half),
               poke_length=tuple(float(v) for v in config.sim.poke_length),
               features=tuple(int(f) for f in e.features), conv1_kernel=int(e.conv1_kernel),
               conv1_stride=int(e.conv1_stride), conv2_kernel=int(e.conv2_kernel),
               pools=tuple(int(p) for p in e.pools), feature_dim=int(m.feature_dim),
               inverse_hidden=int(m.inverse_hidden), forward_hidden=int(m.forward_hidden),
               dtype=str(m.dtype), **optional)

  @property
  def feature_map_shape(self) -> tuple[int, int, int]:
    """(H, W, C) of the encoder's last feature map for the spec's image size."""
    h, w = self.image_size
    k, s = self.conv1_kernel, self.conv1_stride
    h, w = (h - k) // s + 1, (w - k) // s + 1
    for i in range(1, 6):   # As Encoder: 'SAME' convolutions, then 3x3/2 max-pools.
      if i in self.pools and min(h, w) >= 3:
        h, w = (h - 3) // 2 + 1, (w - 3) // 2 + 1
    return h, w, self.features[-1]


def check_config(config: ml_collections.ConfigDict) -> None:
  """Raises ValueError naming a model setting that cannot work."""
  ModelSpec.from_config(config)


def most_likely_length(logits: jax.Array, stop_probability: float = 0.5) -> jax.Array:
  """Length bins [B] of length logits [B, L + 1] (the last 'no poke'): 'no poke' where its
  probability is at least `stop_probability` (1/2: the more likely of poke and no poke),
  else the most likely of the L executable lengths."""
  stop = jax.nn.softmax(logits.astype(jnp.float32), -1)[:, -1] >= stop_probability
  return jnp.where(stop, logits.shape[-1] - 1, jnp.argmax(logits[:, :-1], -1))


class PokeModel(nn.Module):
  """The joint model. `__call__` runs everything training needs in one pass."""
  spec: ModelSpec

  def setup(self):
    c = self.spec
    dtype = jnp.dtype(c.dtype)
    self.encoder = Encoder(c.features, c.conv1_kernel, c.conv1_stride, c.conv2_kernel,
                           c.pools, c.feature_dim, c.keypoints, dtype, c.pool, c.conv1)
    self.inverse = InverseModel(c.location_grid ** 2, c.angle_bins, c.length_bins + 1,
                                c.inverse_hidden, dtype, c.dropout,
                                c.feature_map_shape if c.local_heads else (), c.location_grid,
                                c.split_trunk, c.location_map, c.goal_offset, c.glimpse,
                                c.image_size, c.pixel_map, c.pixel_local)
    self.forward_model = ForwardModel(c.forward_hidden, dtype, c.forward_residual)

  def encode_pair(self, before, after):
    """One batched encoder call for both images: features [B, D] each."""
    x = self.encoder(jnp.concatenate([before, after], 0))
    return jnp.split(x, 2, axis=0)

  def __call__(self, before, after, location, angle, u, train: bool = False):
    """Returns (features x_t, x_t+1, predicted x_t+1, (location, angle, length) logits);
    `train` turns dropout on (`model.dropout`; it needs a 'dropout' rng)."""
    x_t, x_next = self.encode_pair(before, after)
    logits = self.inverse(x_t, x_next, location, angle, train, before, after)
    return x_t, x_next, self.forward_model(x_t, u), logits

  def decode(self, before, goal, key=None, temperature: float = 1.0, views: str = 'none',
             allowed=None, stop_probability: float = 0.5):
    """Inverse-model inference: bins decoded in order, and their distributions.

    Most likely bins where `key` is None, else sampled at `temperature`. The most likely
    length is 'no poke' when its probability is at least `stop_probability` (default
    1/2), else the most likely of the executable lengths: whether to poke is a yes-or-no
    question, which an argmax over all 11 classes would answer 'no' whenever the poke's
    length is uncertain (ten lengths of 8% each lose to a no-poke of 20%).

    `views` names a group of the arena's symmetries (`poke_jax.data.symmetry`; 'none':
    the images as they are): the pair is also seen moved by each of the group's elements,
    all views in one batch, and each head's distribution is the mean over the views of
    theirs, mapped back onto the unmoved bins; a head is conditioned in every view on
    the bins decoded before it, moved into that view. `allowed` [B, L] bool (None: all)
    restricts the location to those bins (all of them where none is allowed); the
    returned probabilities are the model's, unrestricted. Returns ((location, angle, length)
    bins [B], (location, angle, length) probabilities).
    """
    elements = symmetry.elements(views)
    n, b = len(elements), before.shape[0]
    c = self.spec
    loc_perm, ang_perm = (jnp.asarray(p) for p in symmetry.permutations(
        views, c.location_grid, c.angle_bins))
    moved = lambda images: jnp.concatenate(
        [symmetry.moved_images(images, element) for element in elements], 0)

    before, goal = moved(before), moved(goal)
    x_t, x_next = self.encode_pair(before, goal)
    h = self.inverse.hidden_state(x_t, x_next, before=before, after=goal)
    keys = (None,) * 3 if key is None else tuple(jax.random.split(key, 3))

    def mean_probs(logits, perm=None):
      """Mean over the views of softmax(logits) [n B, K], in the unmoved bins: [B, K]."""
      p = jax.nn.softmax(logits.astype(jnp.float32), -1).reshape(n, b, -1)
      if perm is not None and n > 1:          # One view: the identity, nothing to map.
        p = jnp.take_along_axis(p, jnp.broadcast_to(perm[:, None], p.shape), -1)
      return jnp.mean(p, 0)

    def pick(probs, k):
      if k is None:
        return jnp.argmax(probs, -1)
      return jax.random.categorical(k, jnp.log(probs) / temperature)

    in_views = lambda bins, perm: bins if n == 1 else perm[:, bins].reshape(-1)  # [n B]
    loc_probs = mean_probs(self.inverse.location_logits(h), loc_perm)
    if allowed is None:
      loc = pick(loc_probs, keys[0])
    else:
      allowed = allowed | ~jnp.any(allowed, -1, keepdims=True)
      loc = pick(jnp.where(allowed, loc_probs, 0.0), keys[0])
    loc_views = in_views(loc, loc_perm)
    features = self.inverse.location_features(h, loc_views)
    ang_probs = mean_probs(self.inverse.angle_logits(h, loc_views, features), ang_perm)
    ang = pick(ang_probs, keys[1])
    len_probs = mean_probs(self.inverse.length_logits(
        h, loc_views, in_views(ang, ang_perm), features))
    length = (most_likely_length(jnp.log(len_probs), stop_probability) if keys[2] is None
              else pick(len_probs, keys[2]))
    return (loc, ang, length), (loc_probs, ang_probs, len_probs)

  # Pieces for planners (`model.apply(variables, ..., method=PokeModel.encode)` etc.).

  def encode(self, images):
    """Features x [B, D] of images [B, H, W, 3]."""
    return self.encoder(images)

  def inverse_hidden(self, x_t, x_goal, before=None, goal=None):
    """The inverse model's `h` of features (and, with `model.glimpse`, the images)."""
    return self.inverse.hidden_state(x_t, x_goal, before=before, after=goal)

  def location_logits(self, h):
    return self.inverse.location_logits(h)

  def location_features(self, h, location):
    return self.inverse.location_features(h, location)

  def angle_logits(self, h, location, features=None):
    return self.inverse.angle_logits(h, location, features)

  def length_logits(self, h, location, angle, features=None):
    return self.inverse.length_logits(h, location, angle, features)

  def forward(self, x_t, u):
    """Forward model on features: predicted x_t+1 for normalized pokes u."""
    return self.forward_model(x_t, u)

  def predict_next(self, before, u):
    """Forward-model inference: predicted features of the image after poke u."""
    return self.forward_model(self.encoder(before), u)
