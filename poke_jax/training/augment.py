"""Label-consistent data augmentation for poke pairs, applied inside the jitted train step.

Mirror: the Kinect camera sits on the arena's plane of symmetry x = 0 and its image x-axis
is the world's x-axis, so flipping both images left-right shows the world mirrored in x.
The poke mirrors with it: (x, y, theta, l) -> (-x, y, pi - theta, l), its location bin's
column c -> grid - 1 - c, its angle bin that of pi - theta; the length (and 'no poke')
is unchanged. A mirrored scene is one the simulator could have made, except that the sun
then shines from the other side (shadows fall the other way), which both images share.
Each pair is mirrored with probability 1/2, by the step's key.
"""

from __future__ import annotations

import jax
import jax.numpy as jnp
import ml_collections

from poke_jax.data import labels


def mirror(batch: dict, key: jax.Array, config: ml_collections.ConfigDict) -> dict:
  """Mirrors a random half of `batch`'s pairs in x (images, bins and the real poke)."""
  flip = jax.random.bernoulli(key, 0.5, batch['location_bin'].shape)
  bins = labels.Bins.from_config(config)
  g = bins.location_grid
  row, col = jnp.divmod(batch['location_bin'], g)
  poke = batch['poke']
  mirrored_poke = jnp.stack([-poke[:, 0], poke[:, 1], jnp.pi - poke[:, 2], poke[:, 3]], -1)
  mirrored = dict(
      image_before=batch['image_before'][:, :, ::-1],
      image_after=batch['image_after'][:, :, ::-1],
      location_bin=row * g + (g - 1 - col),
      angle_bin=labels.angle_bin(bins, jnp.pi - poke[:, 2]),
      poke=mirrored_poke)
  out = dict(batch)
  for name, value in mirrored.items():
    pick = flip.reshape(flip.shape + (1,) * (value.ndim - 1))
    out[name] = jnp.where(pick, value, batch[name]).astype(batch[name].dtype)
  return out


KINDS = ('none', 'mirror')


def check(config: ml_collections.ConfigDict) -> str:
  """`train.augment`, or ValueError naming it if it is not one of KINDS."""
  kind = config.train.get('augment', 'none')
  if kind not in KINDS:
    raise ValueError(f'unknown train.augment {kind!r}: choose {" or ".join(KINDS)}')
  return kind


def apply(batch: dict, key: jax.Array, config: ml_collections.ConfigDict) -> dict:
  """The augmentation `train.augment` names (one of KINDS)."""
  return mirror(batch, key, config) if check(config) == 'mirror' else batch
