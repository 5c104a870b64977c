"""Every asset loads in MuJoCo and MJX; bad names and paths are errors that name them."""

import json
import shutil

import mujoco
import pytest
from mujoco import mjx

from poke_jax.sim import scene

LIBRARY = scene.object_library()
# MJX's JAX collision table lacks these types' pairs with boxes; the library avoids them.
UNSUPPORTED = {mujoco.mjtGeom.mjGEOM_CYLINDER, mujoco.mjtGeom.mjGEOM_ELLIPSOID}


def test_library_has_enough_objects():
  splits = [o.split for o in LIBRARY.values()]
  assert splits.count('train') >= 16 and splits.count('novel') >= 4
  assert set(scene.resolve_objects('train')).isdisjoint(scene.resolve_objects('novel'))


@pytest.mark.parametrize('name', sorted(LIBRARY))
def test_object_loads(name):
  m = mujoco.MjModel.from_xml_path(str(LIBRARY[name].path))
  assert m.nbody == 2 and m.ngeom >= 1
  assert not set(m.geom_type) & UNSUPPORTED
  assert all(m.mesh_vertnum < 200)  # Small meshes: MJX convex collisions scale with them.


def test_arena_loads():
  m = mujoco.MjModel.from_xml_path(str(scene.ASSETS_DIR / scene.ARENA_FILE))
  for camera in ('kinect', 'overview'):
    assert m.camera(camera).id >= 0
  assert m.nu == 3 and m.nmat >= 1  # Finger servos; mjx.ray needs a material.
  mjx.put_model(m)


def test_full_scene_compiles_for_mjx():
  m = scene.build_model(scene.resolve_objects('all'))
  assert m.nbody >= len(LIBRARY) + 2
  mjx.put_model(m)
  collidable = [g for g in range(m.ngeom) if m.geom_contype[g] or m.geom_conaffinity[g]]
  assert not {m.geom_type[g] for g in collidable} & UNSUPPORTED


def test_unknown_object_is_named():
  with pytest.raises(ValueError, match='unknown object.*teapot'):
    scene.resolve_objects('cube,teapot')
  with pytest.raises(ValueError, match='twice'):
    scene.resolve_objects('cube,cube')


def test_broken_asset_paths_are_named(tmp_path):
  with pytest.raises(FileNotFoundError, match=str(tmp_path / 'objects' / 'objects.json')):
    scene.build_model(['cube'], tmp_path)
  shutil.copytree(scene.ASSETS_DIR, tmp_path / 'assets')
  (tmp_path / 'assets' / 'objects' / 'cube.xml').unlink()
  with pytest.raises(FileNotFoundError, match='cube.xml'):
    scene.build_model(['cube'], tmp_path / 'assets')
  (tmp_path / 'assets' / 'arena.xml').write_text('<mujoco><worldbody><geom type="box"')
  with pytest.raises(ValueError, match='arena.xml'):
    scene.build_model(['block'], tmp_path / 'assets')


def test_manifest_matches_files():
  manifest = json.loads((scene.ASSETS_DIR / 'objects' / 'objects.json').read_text())
  for name in manifest:
    assert (scene.ASSETS_DIR / 'objects' / f'{name}.xml').is_file()


def test_object_pools():
  names = scene.resolve_objects('train')
  pools = scene.object_pools(names, 4)
  assert [len(p) for p in pools] == [4, 4, 4, 4]
  assert sum(pools, ()) == names
  assert scene.object_pools(names, 0) == (names,)
