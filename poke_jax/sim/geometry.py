"""Object geometry read from the MuJoCo model: footprints, elongation, friction, contact.

Planning and task sampling need to know what an object looks like from above (the
outline a finger first touches, whether it has a long axis) and how it slides once let
go; all of it follows from the MJCF geoms of `PokeWorld.mj_model`, computed here once per
world on the host (numpy), apart from `first_touch`, which is traced into planners.
"""

from __future__ import annotations

import jax
import jax.numpy as jnp
import mujoco
import numpy as np

from poke_jax.sim import world as world_lib


def elongation(world: world_lib.PokeWorld) -> np.ndarray:
  """Per slot, the ratio of the larger to the smaller in-plane inertia moment of its
  geoms about the body origin: 1 for round and square footprints, > 1 with a long axis."""
  m = world.mj_model
  out = np.ones(world.num_slots)
  for i, b in enumerate(world.body_ids):
    cov = np.zeros((2, 2))
    for g in np.nonzero(m.geom_bodyid == b)[0]:
      d = mujoco_geom_extent(m, g)
      cov += np.diag(d ** 2) + np.outer(m.geom_pos[g, :2], m.geom_pos[g, :2])
    w = np.linalg.eigvalsh(cov)
    out[i] = w[-1] / max(w[0], 1e-9)
  return out


def _geom_points(m, g, arc: int = 64) -> np.ndarray:
  """Points [P, 3] in the body frame whose convex hull is geom `g` (round parts sampled)."""
  size = m.geom_size[g]
  ring = np.linspace(0, 2 * np.pi, arc, endpoint=False)
  circle = np.stack([np.cos(ring), np.sin(ring), 0 * ring], -1)
  shell = np.concatenate([circle, np.roll(circle, 1, -1), np.roll(circle, 2, -1)])  # Unit sphere.
  kind, geom = int(m.geom_type[g]), mujoco.mjtGeom
  if kind == geom.mjGEOM_BOX:
    local = np.array(np.meshgrid(*[[-1, 1]] * 3)).reshape(3, -1).T * size
  elif kind == geom.mjGEOM_SPHERE:
    local = size[0] * shell
  elif kind in (geom.mjGEOM_CAPSULE, geom.mjGEOM_CYLINDER):
    # Capsule: spheres at both ends of the axis; cylinder: its two cap circles.
    ends = np.array([[0, 0, -size[1]], [0, 0, size[1]]])
    ball = size[0] * (shell if kind == geom.mjGEOM_CAPSULE else circle)
    local = (ends[:, None] + ball[None]).reshape(-1, 3)
  elif kind == geom.mjGEOM_ELLIPSOID:
    local = shell * size
  elif kind == geom.mjGEOM_MESH:
    mesh = m.geom_dataid[g]
    start = m.mesh_vertadr[mesh]
    local = m.mesh_vert[start:start + m.mesh_vertnum[mesh]]
  else:
    raise ValueError(f'geom {g} of an object has an unsupported type {kind}')
  rot = np.zeros(9)
  mujoco.mju_quat2Mat(rot, m.geom_quat[g])
  return local @ rot.reshape(3, 3).T + m.geom_pos[g]


def _turn(o, a, b) -> float:
  """z of the cross product (a - o) x (b - o) of 2-D points: > 0 for a left turn."""
  return (a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0])


def _convex_hull(points: np.ndarray) -> np.ndarray:
  """Counter-clockwise convex hull [H, 2] of 2-D points (Andrew's monotone chain)."""
  pts = sorted(set(map(tuple, np.round(points, 6))))
  def half(seq):
    out = []
    for p in seq:
      while len(out) >= 2 and _turn(out[-2], out[-1], p) <= 0:
        out.pop()
      out.append(p)
    return out[:-1]
  return np.array(half(pts) + half(pts[::-1]))


def footprint_outline(world: world_lib.PokeWorld, spacing: float = 0.002) -> np.ndarray:
  """Per slot [N, P, 2]: points at most `spacing` apart along the outline of the object's
  footprint (its geoms seen from above), in the body frame about the centre of mass
  (`PokeWorld.object_pose`'s position); padded by repeats. The outline of each geom (a
  convex piece) is its convex hull, so a compound object's outline follows its
  concavities (a hammer's between head and handle) where one hull of all would span them."""
  m = world.mj_model
  outlines = []
  for b in world.body_ids:
    points = []
    for g in np.nonzero(m.geom_bodyid == b)[0]:
      hull = _convex_hull(_geom_points(m, g)[:, :2] - m.body_ipos[b, :2])
      edges = np.roll(hull, -1, 0) - hull
      pieces = np.maximum(np.ceil(np.linalg.norm(edges, axis=-1) / spacing), 1).astype(int)
      points += [hull[i] + np.arange(n)[:, None] / n * edges[i] for i, n in enumerate(pieces)]
    outlines.append(np.concatenate(points))
  size = max(len(o) for o in outlines)
  return np.stack([np.concatenate([o, np.repeat(o[:1], size - len(o), 0)]) for o in outlines])


def slide_on_decel(world: world_lib.PokeWorld) -> np.ndarray:
  """Per slot [N], how fast (m/s^2) the object slows down on the table once let go:
  a ball with rolling friction (condim 6) rolls, 5/7 g mu_roll / R; anything else slides,
  g mu (MuJoCo takes the larger coefficient of the two geoms in contact)."""
  m = world.mj_model
  table = m.geom('table').id
  out = np.zeros(world.num_slots)
  for i, b in enumerate(world.body_ids):
    geoms = np.nonzero(m.geom_bodyid == b)[0]
    friction = np.maximum(m.geom_friction[geoms].max(0), m.geom_friction[table])
    g = geoms[0]
    rolls = (len(geoms) == 1 and int(m.geom_type[g]) == mujoco.mjtGeom.mjGEOM_SPHERE
             and max(m.geom_condim[g], m.geom_condim[table]) >= 6)
    out[i] = (5 / 7 * world_lib.GRAVITY * friction[2] / m.geom_size[g, 0] if rolls
              else world_lib.GRAVITY * friction[0])
  return out


def first_touch(outline: jax.Array, yaw: jax.Array, u: jax.Array, radius: float) -> jax.Array:
  """How far behind the centre a disc of `radius` moving along unit `u` (through the
  centre) first touches a footprint `outline` [P, 2] turned by `yaw`: the finger centre's
  distance at contact. Where nothing lies in the disc's path, the outline's extent."""
  c, s = jnp.cos(yaw), jnp.sin(yaw)
  world_pts = outline @ jnp.array([[c, s], [-s, c]])
  behind = world_pts @ -u
  side = world_pts @ jnp.stack([-u[1], u[0]])
  in_path = jnp.abs(side) < radius
  reach = behind + jnp.sqrt(jnp.maximum(radius ** 2 - side ** 2, 0.0))
  return jnp.where(jnp.any(in_path), jnp.max(jnp.where(in_path, reach, -jnp.inf)),
                   jnp.max(behind) + radius)


def mujoco_geom_extent(m, g) -> np.ndarray:
  """Half-extents in x and y of a geom's bounding box, turned into its body frame."""
  rot = np.zeros(9)
  mujoco.mju_quat2Mat(rot, m.geom_quat[g])
  return (np.abs(rot.reshape(3, 3)) @ m.geom_aabb[g, 3:])[:2]
