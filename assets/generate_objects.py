"""Writes the object library (`assets/objects/*.xml`, `objects.json`) and the wood texture.

The committed assets are the output of this script; rerun it after changing a shape:

    python assets/generate_objects.py

Every object is one MJCF body whose frame sits at the centre of its footprint on the
table (z = 0 at its lowest point), so that a scene can drop it at any (x, y, yaw).
Cylinders, cones and other round solids are convex meshes given by their vertices only
(MuJoCo takes the convex hull), because MJX has no box-cylinder collision; every mesh
stays under 40 vertices to keep MJX's convex-convex collisions cheap.
"""

import json
import pathlib

import numpy as np

HERE = pathlib.Path(__file__).resolve().parent


def _polygon(radius, sides, phase=0.0):
  a = phase + 2 * np.pi * np.arange(sides) / sides
  return np.stack([radius * np.cos(a), radius * np.sin(a)], -1)


def _prism(poly, z0, z1):
  return np.concatenate([np.c_[poly, np.full(len(poly), z0)], np.c_[poly, np.full(len(poly), z1)]])


def _frustum(r0, r1, z0, z1, sides):
  return np.concatenate([np.c_[_polygon(r0, sides), np.full(sides, z0)],
                         np.c_[_polygon(r1, sides), np.full(sides, z1)]])


def _fmt(values):
  return ' '.join(f'{v:.5g}' for v in np.ravel(values))


def box(half, pos=(0, 0, 0), euler=(0, 0, 0)):
  return dict(type='box', size=half, pos=pos, euler=euler)


def sphere(r, pos):
  return dict(type='sphere', size=(r,), pos=pos)


def capsule(r, half_len, pos, axis=(1, 0, 0)):
  return dict(type='capsule', size=(r, half_len), pos=pos, zaxis=axis)


def mesh(vertices, pos=(0, 0, 0), euler=(0, 0, 0)):
  return dict(type='mesh', vertices=np.asarray(vertices), pos=pos, euler=euler)


# name: (split, rgba, total mass kg, sliding friction, geoms, description)
OBJECTS = {
    # ---- training objects (16) ----
    'cube': ('train', (0.85, 0.15, 0.12, 1), 0.20, 0.6,
             [box((0.03, 0.03, 0.03), (0, 0, 0.03))], '6 cm cube'),
    'block': ('train', (0.15, 0.3, 0.85, 1), 0.30, 0.5,
              [box((0.065, 0.022, 0.025), (0, 0, 0.025))], 'long rectangular block'),
    'plate': ('train', (0.95, 0.85, 0.2, 1), 0.15, 0.4,
              [box((0.05, 0.04, 0.013), (0, 0, 0.013))], 'flat plate'),
    'ball': ('train', (1.0, 0.5, 0.05, 1), 0.15, 0.7,
             [sphere(0.034, (0, 0, 0.034))], 'ball (rolling friction)'),
    'pill': ('train', (0.2, 0.75, 0.3, 1), 0.18, 0.6,
             [capsule(0.024, 0.04, (0, 0, 0.024))], 'capsule lying on its side'),
    'can': ('train', (0.7, 0.72, 0.75, 1), 0.35, 0.5,
            [mesh(_frustum(0.033, 0.033, 0, 0.09, 12))], 'standing cylinder (can)'),
    'puck': ('train', (0.2, 0.2, 0.22, 1), 0.25, 0.35,
             [mesh(_frustum(0.05, 0.05, 0, 0.03, 14))], 'wide short cylinder'),
    'bottle': ('train', (0.45, 0.25, 0.1, 1), 0.40, 0.5,
               [mesh(_frustum(0.032, 0.032, 0, 0.085, 12)),
                mesh(_frustum(0.03, 0.013, 0.085, 0.125, 10))], 'bottle with a neck'),
    'cup': ('train', (0.9, 0.9, 0.88, 1), 0.22, 0.6,
            [mesh(_frustum(0.028, 0.038, 0, 0.08, 12)),
             box((0.012, 0.006, 0.022), (0.046, 0, 0.045))], 'tapered cup with a handle'),
    'hammer': ('train', (0.55, 0.35, 0.2, 1), 0.45, 0.5,
               [box((0.075, 0.012, 0.012), (-0.02, 0, 0.012)),
                box((0.016, 0.045, 0.02), (0.07, 0, 0.02))], 'hammer lying flat'),
    'ell': ('train', (0.6, 0.2, 0.7, 1), 0.30, 0.5,
            [box((0.06, 0.016, 0.02), (0.0, -0.03, 0.02)),
             box((0.016, 0.046, 0.02), (-0.044, 0.032, 0.02))], 'L shape'),
    'tee': ('train', (0.1, 0.65, 0.65, 1), 0.30, 0.5,
            [box((0.06, 0.016, 0.02), (0.0, 0.04, 0.02)),
             box((0.016, 0.045, 0.02), (0.0, -0.02, 0.02))], 'T shape'),
    'triangle': ('train', (0.95, 0.4, 0.6, 1), 0.20, 0.5,
                 [mesh(_prism(_polygon(0.05, 3, np.pi / 2), 0, 0.04))], 'triangular prism'),
    'hexagon': ('train', (0.4, 0.6, 0.15, 1), 0.25, 0.5,
                [mesh(_prism(_polygon(0.04, 6), 0, 0.04))], 'hexagonal prism'),
    'barbell': ('train', (0.3, 0.3, 0.6, 1), 0.40, 0.5,
                [capsule(0.01, 0.05, (0, 0, 0.025)),
                 box((0.014, 0.03, 0.025), (-0.06, 0, 0.025)),
                 box((0.014, 0.03, 0.025), (0.06, 0, 0.025))], 'bar with two square weights'),
    'wedge': ('train', (0.75, 0.55, 0.35, 1), 0.25, 0.6,
              [mesh([[-0.045, -0.035, 0], [0.045, -0.035, 0], [-0.045, 0.035, 0],
                     [0.045, 0.035, 0], [-0.045, -0.035, 0.045], [-0.045, 0.035, 0.045]])],
              'ramp-shaped wedge'),
    # ---- held-out novel objects (4): shapes unlike any training object ----
    'pyramid': ('novel', (0.9, 0.75, 0.1, 1), 0.20, 0.5,
                [mesh([[-0.045, -0.045, 0], [0.045, -0.045, 0], [-0.045, 0.045, 0],
                       [0.045, 0.045, 0], [0, 0, 0.06]])], 'square pyramid'),
    'cone': ('novel', (0.85, 0.3, 0.1, 1), 0.20, 0.5,
             [mesh(np.concatenate([np.c_[_polygon(0.045, 14), np.zeros(14)], [[0, 0, 0.075]]]))],
             'standing cone'),
    'tripod': ('novel', (0.5, 0.8, 0.9, 1), 0.25, 0.5,
               [capsule(0.014, 0.035, (0.045 * np.cos(a), 0.045 * np.sin(a), 0.014),
                        (np.cos(a), np.sin(a), 0)) for a in (0.0, 2.094, 4.189)],
               'three arms at 120 degrees (Y)'),
    'arc': ('novel', (0.95, 0.9, 0.5, 1), 0.25, 0.5,
            [box((0.02, 0.014, 0.018), (0.07 * np.sin(a), 0.07 * np.cos(a) - 0.055, 0.018),
                 (0, 0, -np.degrees(a))) for a in (-0.9, -0.3, 0.3, 0.9)],
            'curved banana-like arc'),
}


def object_xml(name, spec):
  split, rgba, mass, friction, geoms, description = spec
  assets = [f'    <material name="{name}" rgba="{_fmt(rgba)}" specular="0.3" shininess="0.3"/>']
  body = []
  geom_mass = mass / len(geoms)
  rolling = len(geoms) == 1 and geoms[0]['type'] in ('sphere', 'capsule')
  # Round bodies roll for ever without rolling friction; condim 6 makes them stop.
  contact = 'condim="6" friction="{:.3g} 0.005 0.002"'.format(friction) if rolling else (
      'condim="3" friction="{:.3g} 0.005 0.0001"'.format(friction))
  for i, g in enumerate(geoms):
    common = (f'name="{name}_{i}" material="{name}" mass="{geom_mass:.4g}" {contact} '
              f'pos="{_fmt(g["pos"])}"')
    if 'euler' in g and any(g['euler']):
      common += f' euler="{_fmt(g["euler"])}"'
    if 'zaxis' in g:
      common += f' zaxis="{_fmt(g["zaxis"])}"'
    if g['type'] == 'mesh':
      assets.append(f'    <mesh name="{name}_{i}" vertex="{_fmt(g["vertices"])}"/>')
      body.append(f'      <geom type="mesh" mesh="{name}_{i}" {common}/>')
    else:
      body.append(f'      <geom type="{g["type"]}" size="{_fmt(g["size"])}" {common}/>')
  return '\n'.join([
      f'<!-- {description}; {split} object. Written by assets/generate_objects.py. -->',
      f'<mujoco model="{name}">',
      '  <compiler angle="degree"/>',
      '  <asset>', *assets, '  </asset>',
      '  <worldbody>', f'    <body name="{name}">', *body, '    </body>', '  </worldbody>',
      '</mujoco>', ''])


def wood_texture(size=256, seed=0):
  """A procedural wood grain: rings bent by low-frequency noise, plus fine streaks."""
  rng = np.random.default_rng(seed)
  y, x = np.mgrid[0:size, 0:size] / size
  noise = sum(np.sin(2 * np.pi * (f * x * rng.uniform(0.5, 1.5) + f * y * rng.uniform(-.3, .3)
                                  + rng.uniform())) / f for f in (1, 2, 3, 5))
  rings = 0.5 + 0.5 * np.sin(2 * np.pi * (9 * y + 0.35 * noise))
  streaks = rng.normal(size=(1, size)).repeat(size, 0) * 0.04
  t = np.clip(0.55 * rings ** 3 + 0.45 + streaks, 0, 1)[..., None]
  light, dark = np.array([0.80, 0.62, 0.42]), np.array([0.52, 0.34, 0.18])
  return (255 * (dark + (light - dark) * t)).astype(np.uint8)


def main():
  out = HERE / 'objects'
  out.mkdir(exist_ok=True)
  manifest = {}
  for name, spec in OBJECTS.items():
    (out / f'{name}.xml').write_text(object_xml(name, spec))
    manifest[name] = dict(split=spec[0], description=spec[5], mass=spec[2], friction=spec[3])
  (out / 'objects.json').write_text(json.dumps(manifest, indent=1) + '\n')
  import cv2  # Only needed to write the PNG.
  (HERE / 'textures').mkdir(exist_ok=True)
  cv2.imwrite(str(HERE / 'textures' / 'wood.png'), wood_texture()[..., ::-1])
  print(f'wrote {len(manifest)} objects and the wood texture under {HERE}')


if __name__ == '__main__':
  main()
