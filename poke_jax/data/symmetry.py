"""The square arena's symmetries acting on poke pairs: images, label bins and pokes.

The top-down Kinect camera looks straight down on the arena's centre with its image axes
along the world's (image columns along x, rows along -y; square images), and the arena is
a square centred on the origin, so the symmetries of the square map a scene to one the
simulator could have made, seen by the same camera. Three generators:

  'x' (mirror in x):  images left-right,  (x, y, theta, l) -> (-x, y, pi - theta, l),
                      location bin (r, c) -> (r, g-1-c), angle bin a -> A/2 - 1 - a;
  'y' (mirror in y):  images upside down, (x, y, theta, l) -> (x, -y, -theta, l),
                      (r, c) -> (g-1-r, c), a -> A - 1 - a;
  'swap' (x <-> y):   images about their anti-diagonal, (x, y, theta, l) -> (y, x,
                      pi/2 - theta, l), (r, c) -> (g-1-c, g-1-r), a -> A/4 - 1 - a;

(angle bins mod A; the length and 'no poke' are unchanged). Bins map onto bins exactly
because the grid and the 36 angle bins share the square's symmetry. What is not
symmetric is the light (shadows fall another way, in both images alike) and the table's
wood grain (across the swap it runs the other way).

Groups (`train.augment` and `eval.symmetry` name them), as the generators they compose:
  none:     the identity alone;
  mirror:   'x' (2 elements);
  flips:    'x', 'y' (4: the grain keeps its direction);
  dihedral: 'swap', 'x', 'y' (the square's 8 symmetries).
An element is the tuple of generators applied in that order.
"""

from __future__ import annotations

import itertools

import jax.numpy as jnp
import ml_collections
import numpy as np

GROUPS = dict(none=(), mirror=('x',), flips=('x', 'y'), dihedral=('swap', 'x', 'y'))
TOP_DOWN = ('kinect', 'top')       # Cameras that look straight down on the centre.


def check(kind: str, config: ml_collections.ConfigDict, field: str) -> str:
  """`kind` if it names a group that acts on `config`'s views and bins, else ValueError
  naming `field` (the config field that chose it) and the problem."""
  if kind not in GROUPS:
    raise ValueError(f'unknown {field} {kind!r}: choose {", ".join(GROUPS)}')
  generators = GROUPS[kind]
  if ('y' in generators or 'swap' in generators) and config.render.camera not in TOP_DOWN:
    raise ValueError(f'{field}={kind} needs a top-down camera ({" or ".join(TOP_DOWN)}), '
                     f'not render.camera={config.render.camera!r}')
  if 'swap' in generators and config.render.height != config.render.width:
    raise ValueError(f'{field}={kind} needs square images, not '
                     f'{config.render.height} x {config.render.width}')
  multiple = 4 if 'swap' in generators else 2 if generators else 1
  if config.data.angle_bins % multiple:
    raise ValueError(f'{field}={kind} needs data.angle_bins a multiple of {multiple} (bins '
                     f'mapped onto bins), not {config.data.angle_bins}')
  return kind


def elements(kind: str) -> list[tuple[str, ...]]:
  """The group's elements, the identity first: every subset of its generators, in order."""
  generators = GROUPS[kind]
  return [tuple(g for g, on in zip(generators, bits) if on)
          for bits in itertools.product((False, True), repeat=len(generators))]


def images(x, generator: str):
  """Images [B, H, W, C] (numpy or jax) under one generator."""
  if generator == 'x':
    return x[:, :, ::-1]
  if generator == 'y':
    return x[:, ::-1]
  return x[:, ::-1, ::-1].swapaxes(1, 2)


def moved_images(x, element: tuple[str, ...]):
  """Images [B, H, W, C] under a group element (its generators applied in order)."""
  for generator in element:
    x = images(x, generator)
  return x


def location_bins(index, generator: str, grid: int):
  """Row-major location bins under one generator."""
  row, col = index // grid, index % grid
  row, col = dict(x=(row, grid - 1 - col), y=(grid - 1 - row, col),
                  swap=(grid - 1 - col, grid - 1 - row))[generator]
  return row * grid + col


def angle_bins(index, generator: str, num_angles: int):
  """Angle bins under one generator."""
  offset = dict(x=num_angles // 2, y=num_angles, swap=num_angles // 4)[generator]
  return (offset - 1 - index) % num_angles


def pokes(poke, generator: str):
  """Real pokes [B, 4] = (x, y, theta, length) under one generator."""
  x, y, theta, length = (poke[:, i] for i in range(4))
  x, y, theta = dict(x=(-x, y, jnp.pi - theta), y=(x, -y, -theta),
                     swap=(y, x, jnp.pi / 2 - theta))[generator]
  return jnp.stack([x, y, theta, length], -1)


def permutations(kind: str, grid: int, num_angles: int) -> tuple[np.ndarray, np.ndarray]:
  """For each element e of the group (`elements` order): where it sends every location
  bin and every angle bin, [E, grid^2] and [E, num_angles] int32: a distribution p over
  bins of a view moved by e reads p[perm[e]] in the unmoved frame."""
  locations, angles = [], []
  for element in elements(kind):
    loc, ang = np.arange(grid * grid), np.arange(num_angles)
    for generator in element:
      loc, ang = location_bins(loc, generator, grid), angle_bins(ang, generator, num_angles)
    locations.append(loc)
    angles.append(ang)
  return np.stack(locations).astype(np.int32), np.stack(angles).astype(np.int32)
