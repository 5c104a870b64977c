"""Label-consistent data augmentation for poke pairs, applied inside the jitted train step.

`train.augment` names a group of the square arena's symmetries (`poke_jax.data.symmetry`:
'none', 'mirror', 'flips' or 'dihedral'); each of the group's generators moves a pair
(both images, its location and angle bins and its real poke) with probability 1/2, drawn
per pair from the step's key, so that every element of the group is equally likely. A
moved pair shows a scene the simulator could have made, seen by the same camera, except
for the light's and the wood grain's direction.
"""

from __future__ import annotations

import jax
import jax.numpy as jnp
import ml_collections

from poke_jax.data import symmetry

KINDS = tuple(symmetry.GROUPS)


def _moved(batch: dict, generator: str, config: ml_collections.ConfigDict) -> dict:
  """The pair fields of `batch` under one generator of the square's symmetries."""
  return dict(image_before=symmetry.images(batch['image_before'], generator),
              image_after=symmetry.images(batch['image_after'], generator),
              location_bin=symmetry.location_bins(batch['location_bin'], generator,
                                                  config.data.location_grid),
              angle_bin=symmetry.angle_bins(batch['angle_bin'], generator,
                                            config.data.angle_bins),
              poke=symmetry.pokes(batch['poke'], generator))


def symmetries(batch: dict, key: jax.Array, config: ml_collections.ConfigDict,
               kind: str) -> dict:
  """`batch` with each pair moved by a random element of the group `kind`: each of its
  generators (applied in the group's order) taken with probability 1/2, per pair."""
  out = dict(batch)
  generators = symmetry.GROUPS[kind]
  for generator, k in zip(generators, jax.random.split(key, max(len(generators), 1))):
    pick = jax.random.bernoulli(k, 0.5, batch['location_bin'].shape)
    for name, value in _moved(out, generator, config).items():
      where = pick.reshape(pick.shape + (1,) * (value.ndim - 1))
      out[name] = jnp.where(where, value, out[name]).astype(batch[name].dtype)
  return out


def check(config: ml_collections.ConfigDict) -> str:
  """`train.augment`, or ValueError naming the problem if it is not one of KINDS or needs a
  view that the config's camera, image size or angle bins do not give."""
  return symmetry.check(config.train.get('augment', 'none'), config, 'train.augment')


def apply(batch: dict, key: jax.Array, config: ml_collections.ConfigDict) -> dict:
  """The augmentation `train.augment` names (one of KINDS)."""
  kind = check(config)
  return batch if kind == 'none' else symmetries(batch, key, config, kind)
