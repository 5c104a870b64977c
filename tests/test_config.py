"""Config variants exist, are locked, and mistyped fields are errors that name them."""

import pytest

from poke_jax.configs import default


@pytest.mark.parametrize('variant', ['default', 'tiny', 'gpu', 'sim2d', 'sim2d_cpu'])
def test_variants(variant):
  config = default.get_config(variant)
  assert config.variant == variant
  assert 1 <= config.sim.min_objects <= config.sim.num_objects <= 3
  assert 64 >= config.render.height >= 16


def test_unknown_variant():
  with pytest.raises(ValueError, match="unknown config variant 'huge'"):
    default.get_config('huge')


def test_mistyped_field_is_named():
  config = default.get_config('tiny')
  with pytest.raises(AttributeError, match='num_objcts'):
    config.sim.num_objcts = 2
