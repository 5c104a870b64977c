"""The model boundary: the model of a config and its parameters without training, for the
trainer, the planners and checkpoint loading alike (none of which needs an optimizer).

Below this module the model sees a `poke_model.ModelSpec` only; the config stops here.
"""

from __future__ import annotations

import jax
import jax.numpy as jnp
import ml_collections

from poke_jax.models import losses
from poke_jax.models import poke_model


def make_model(config: ml_collections.ConfigDict) -> poke_model.PokeModel:
  """The joint model of `config` (its `ModelSpec`); raises ValueError on a bad setting."""
  return poke_model.PokeModel(poke_model.ModelSpec.from_config(config))


def example_batch(spec: poke_model.ModelSpec, batch_size: int = 2) -> dict[str, jax.Array]:
  """A batch of `batch_size` blank pairs with the dataset's features and shapes."""
  h, w = spec.image_size
  return dict(image_before=jnp.zeros((batch_size, h, w, 3), jnp.uint8),
              image_after=jnp.zeros((batch_size, h, w, 3), jnp.uint8),
              location_bin=jnp.zeros(batch_size, jnp.int32),
              angle_bin=jnp.zeros(batch_size, jnp.int32),
              length_bin=jnp.zeros(batch_size, jnp.int32),
              poke=jnp.zeros((batch_size, 4), jnp.float32),
              executed=jnp.ones(batch_size, bool))


# Initializing runs once: XLA's backend optimizations would take most of its compile time.
_INIT_OPTIONS = {'xla_backend_optimization_level': 0, 'xla_llvm_disable_expensive_passes': True}


def init_params(model: poke_model.PokeModel, key: jax.Array) -> dict:
  """Freshly initialized parameters of `model` (encoder, inverse and forward), as one
  jitted program (op by op, each initializer's shape compiles apart, in every process)."""
  return jax.jit(_init, static_argnums=0, compiler_options=_INIT_OPTIONS)(model, key)


def _init(model: poke_model.PokeModel, key: jax.Array) -> dict:
  b = example_batch(model.spec)
  return model.init(key, b['image_before'], b['image_after'], b['location_bin'],
                    b['angle_bin'], losses.normalize_poke(b['poke'], model.spec))['params']


def abstract_params(model: poke_model.PokeModel) -> dict:
  """The shapes and dtypes of `init_params` (a restore target), computing nothing."""
  return jax.eval_shape(lambda key: _init(model, key), jax.random.PRNGKey(0))
