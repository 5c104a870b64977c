"""The model's parameters without training: initialization from a config, for the
trainer, the planners and checkpoint loading alike (none of which needs an optimizer)."""

from __future__ import annotations

import jax
import jax.numpy as jnp
import ml_collections

from poke_jax.models import losses
from poke_jax.models import poke_model


def example_batch(config: ml_collections.ConfigDict, batch_size: int = 2) -> dict[str, jax.Array]:
  """A batch of `batch_size` blank pairs with the dataset's features and shapes."""
  h, w = config.render.height, config.render.width
  return dict(image_before=jnp.zeros((batch_size, h, w, 3), jnp.uint8),
              image_after=jnp.zeros((batch_size, h, w, 3), jnp.uint8),
              location_bin=jnp.zeros(batch_size, jnp.int32),
              angle_bin=jnp.zeros(batch_size, jnp.int32),
              length_bin=jnp.zeros(batch_size, jnp.int32),
              poke=jnp.zeros((batch_size, 4), jnp.float32),
              executed=jnp.ones(batch_size, bool))


def init_params(config: ml_collections.ConfigDict, key: jax.Array) -> dict:
  """Freshly initialized parameters of `config`'s model (encoder, inverse and forward)."""
  b = example_batch(config)
  return poke_model.PokeModel(config).init(
      key, b['image_before'], b['image_after'], b['location_bin'], b['angle_bin'],
      losses.normalize_poke(b['poke'], config))['params']


def abstract_params(config: ml_collections.ConfigDict) -> dict:
  """The shapes and dtypes of `init_params` (a restore target), computing nothing."""
  return jax.eval_shape(lambda key: init_params(config, key), jax.random.PRNGKey(0))
