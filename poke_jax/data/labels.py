"""The paper's discretized poke labels for the inverse model.

Location: the poke point's pixel on a 20 x 20 grid over the image (row-major bin index).
Angle: theta in [0, 2 pi) in 36 bins. Length: 10 bins over `sim.poke_length`, plus an
11th bin, `no_poke`, for pairs whose after-image is the before-image.
"""

from __future__ import annotations

import jax.numpy as jnp
import ml_collections
from flax import struct


@struct.dataclass
class Bins:
  """Bin counts and the length range; static (no array leaves)."""
  location_grid: int = struct.field(pytree_node=False, default=20)
  angle_bins: int = struct.field(pytree_node=False, default=36)
  length_bins: int = struct.field(pytree_node=False, default=10)
  length_range: tuple[float, float] = struct.field(pytree_node=False, default=(0.04, 0.12))

  @property
  def no_poke(self) -> int:
    """The length bin of 'no poke' examples (the last of length_bins + 1)."""
    return self.length_bins

  @classmethod
  def from_config(cls, config: ml_collections.ConfigDict) -> 'Bins':
    return cls(config.data.location_grid, config.data.angle_bins, config.data.length_bins,
               tuple(config.sim.poke_length))


def location_bin(bins: Bins, pixel_rc: jnp.ndarray, height: int, width: int) -> jnp.ndarray:
  """Row-major grid cell of pixel coordinates (row, col) [..., 2]."""
  g = bins.location_grid
  row = jnp.clip(jnp.floor((pixel_rc[..., 0] + 0.5) * g / height), 0, g - 1)
  col = jnp.clip(jnp.floor((pixel_rc[..., 1] + 0.5) * g / width), 0, g - 1)
  return (row * g + col).astype(jnp.int32)


def angle_bin(bins: Bins, theta: jnp.ndarray) -> jnp.ndarray:
  wrapped = jnp.mod(theta, 2 * jnp.pi)
  return jnp.clip(jnp.floor(wrapped / (2 * jnp.pi) * bins.angle_bins), 0,
                  bins.angle_bins - 1).astype(jnp.int32)


def length_bin(bins: Bins, length: jnp.ndarray) -> jnp.ndarray:
  lo, hi = bins.length_range
  return jnp.clip(jnp.floor((length - lo) / (hi - lo) * bins.length_bins), 0,
                  bins.length_bins - 1).astype(jnp.int32)


def location_centre(bins: Bins, index: jnp.ndarray, height: int, width: int) -> jnp.ndarray:
  """Pixel coordinates (row, col) of a location bin's centre, inverse of `location_bin`."""
  g = bins.location_grid
  row, col = jnp.divmod(index, g)
  return jnp.stack([(row + 0.5) * height / g - 0.5, (col + 0.5) * width / g - 0.5], -1)


def angle_centre(bins: Bins, index: jnp.ndarray) -> jnp.ndarray:
  return (index + 0.5) * 2 * jnp.pi / bins.angle_bins


def length_centre(bins: Bins, index: jnp.ndarray) -> jnp.ndarray:
  lo, hi = bins.length_range
  return lo + (index + 0.5) * (hi - lo) / bins.length_bins
