"""Scene assembly: the arena MJCF plus a pool of objects from the library, as one MjModel.

A compiled scene holds every object of its pool in its own slot (a free body named
`obj{i}/{name}`). `reset` decides per world which of them stand in the arena; the others
are parked, floating far above the camera, so that one compiled MJX model serves scenes of
1 to `num_objects` objects with different objects in every world of a batch.

Each world (`sim.world`) has its own assets folder: `assets/` for the arena, `assets/plane/`
for the 2-D study's plane, whose objects carry their own planar joints and stand at the
origin of their slot instead of a free joint and a parking spot.
"""

from __future__ import annotations

import dataclasses
import json
import pathlib
from typing import Sequence

import mujoco
import numpy as np

ASSETS_DIR = pathlib.Path(__file__).resolve().parents[2] / 'assets'
ARENA_FILE = 'arena.xml'
# The assets folder of each world kind (`sim.world`), where `sim.assets_dir` is ''.
WORLD_ASSETS = {'arena': ASSETS_DIR, 'plane': ASSETS_DIR / 'plane'}
OBJECT_GROUP = 1
OBJECT_CONTYPE, OBJECT_CONAFFINITY = 1, 3
# Parked objects float at (0, 0, PARK_Z0 + i * PARK_DZ): above the camera, inside the
# half-spaces of the wall planes, and far enough apart never to touch.
PARK_Z0, PARK_DZ = 2.0, 0.4


@dataclasses.dataclass(frozen=True)
class ObjectInfo:
  name: str
  split: str  # 'train' or 'novel'.
  description: str
  path: pathlib.Path


def world_kind(sim) -> str:
  """`sim.world` ('arena' where a stored config predates the field), checked."""
  kind = sim.get('world', 'arena')
  if kind not in WORLD_ASSETS:
    raise ValueError(f'unknown sim.world {kind!r}: choose one of {", ".join(WORLD_ASSETS)}')
  return kind


def assets_path(sim) -> pathlib.Path:
  """The assets folder of a sim config: `sim.assets_dir`, or its world's folder."""
  return pathlib.Path(sim.assets_dir) if sim.assets_dir else WORLD_ASSETS[world_kind(sim)]


def object_library(assets_dir: str | pathlib.Path = ASSETS_DIR) -> dict[str, ObjectInfo]:
  """Returns the object library described by `assets/objects/objects.json`."""
  manifest = pathlib.Path(assets_dir) / 'objects' / 'objects.json'
  if not manifest.is_file():
    raise FileNotFoundError(f'object manifest not found: {manifest}')
  entries = json.loads(manifest.read_text())
  return {name: ObjectInfo(name, e['split'], e['description'], manifest.parent / f'{name}.xml')
          for name, e in entries.items()}


def resolve_objects(objects: str | Sequence[str],
                    assets_dir: str | pathlib.Path = ASSETS_DIR) -> tuple[str, ...]:
  """Turns 'train', 'novel', 'all' or a comma-separated list / sequence into object names.

  Raises:
    ValueError: naming every unknown object and the known ones.
  """
  library = object_library(assets_dir)
  if isinstance(objects, str):
    if objects in ('train', 'novel'):
      return tuple(n for n, o in library.items() if o.split == objects)
    if objects == 'all':
      return tuple(library)
    objects = [s.strip() for s in objects.split(',') if s.strip()]
  names = tuple(objects)
  unknown = [n for n in names if n not in library]
  if unknown:
    raise ValueError(f'unknown object(s) {", ".join(unknown)}; known objects: '
                     f'{", ".join(library)} (or train, novel, all)')
  if not names:
    raise ValueError('the object pool is empty')
  if len(set(names)) != len(names):
    raise ValueError(f'object pool lists an object twice: {", ".join(names)}')
  return names


def object_pools(names: Sequence[str], pool_size: int) -> tuple[tuple[str, ...], ...]:
  """Splits an object set into the pools that one compiled world each holds.

  MJX runs a separate narrow-phase kernel for every pair of distinct meshes and has no
  dynamic broad phase, so a world's cost grows with the square of its pool, whether the
  objects stand in the arena or are parked. Large object sets are therefore split into
  consecutive chunks of `pool_size` (the last may be shorter); `pool_size <= 0` keeps one
  pool of everything.
  """
  names = tuple(names)
  if pool_size <= 0 or pool_size >= len(names):
    return (names,)
  return tuple(names[i:i + pool_size] for i in range(0, len(names), pool_size))


def _load_spec(path: pathlib.Path) -> mujoco.MjSpec:
  if not path.is_file():
    raise FileNotFoundError(f'asset not found: {path}')
  try:
    return mujoco.MjSpec.from_file(str(path))
  except ValueError as e:
    raise ValueError(f'could not load asset {path}: {e}') from e


def park_position(slot: int) -> np.ndarray:
  return np.array([0.0, 0.0, PARK_Z0 + PARK_DZ * slot])


def build_model(objects: Sequence[str], assets_dir: str | pathlib.Path = ASSETS_DIR,
                max_geom_pairs: int = -1) -> mujoco.MjModel:
  """Compiles the arena with one free-body slot per object of `objects`.

  Args:
    objects: object names (see `resolve_objects`); slot i holds objects[i].
    assets_dir: folder with `arena.xml` and `objects/`.
    max_geom_pairs: MJX broad-phase cap per collision-function group (-1: no cap).

  Returns:
    The compiled model; objects start parked. An object whose body carries joints of its
    own (the plane world's) keeps them and starts at its slot's origin instead.
  """
  assets_dir = pathlib.Path(assets_dir)
  library = object_library(assets_dir)
  objects = resolve_objects(list(objects), assets_dir)
  spec = _load_spec(assets_dir / ARENA_FILE)
  for slot, name in enumerate(objects):
    child = _load_spec(library[name].path)
    own_joints = bool(child.body(name).joints)
    frame = spec.worldbody.add_frame(pos=np.zeros(3) if own_joints else park_position(slot))
    body = frame.attach_body(child.body(name), f'obj{slot}/', '')
    if not own_joints:
      body.add_freejoint(name=f'obj{slot}/joint')
    for geom in body.geoms:
      geom.group = OBJECT_GROUP
      geom.contype, geom.conaffinity = OBJECT_CONTYPE, OBJECT_CONAFFINITY
  if max_geom_pairs >= 0:
    spec.add_numeric(name='max_geom_pairs', data=[max_geom_pairs])
  try:
    return spec.compile()
  except ValueError as e:
    raise ValueError(f'could not compile the scene with objects {objects}: {e}') from e
