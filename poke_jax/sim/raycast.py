"""Ray-geometry intersection in pure JAX, vectorized over rays and geoms.

`cast` returns, for each ray, the nearest hit among a fixed set of geoms: distance along
the ray, geom id and world-space surface normal. It follows MuJoCo's `mj_ray` conventions
so that the two agree: planes are one-sided and finite where their size is positive,
meshes are the convex hulls MuJoCo compiles (their faces become half-spaces), and
invisible geoms (alpha 0) are never hit. Cylinders and ellipsoids are not supported: the
project builds round solids as convex meshes.
"""

from __future__ import annotations

import dataclasses
from typing import Sequence

import jax
import jax.numpy as jnp
import mujoco
import numpy as np

_PLANE, _SPHERE, _CAPSULE, _BOX, _MESH = (int(t) for t in (
    mujoco.mjtGeom.mjGEOM_PLANE, mujoco.mjtGeom.mjGEOM_SPHERE, mujoco.mjtGeom.mjGEOM_CAPSULE,
    mujoco.mjtGeom.mjGEOM_BOX, mujoco.mjtGeom.mjGEOM_MESH))
_SUPPORTED = (_PLANE, _SPHERE, _CAPSULE, _BOX, _MESH)
INF = jnp.inf


@dataclasses.dataclass(frozen=True)
class GeomSet:
  """Static description of the geoms a ray can hit, grouped by type (numpy, host side)."""
  ids: dict[int, np.ndarray]      # geom type -> geom ids
  size: dict[int, np.ndarray]     # geom type -> [n, 3] sizes
  mesh_planes: np.ndarray         # [n_mesh, F, 4]: outward normal and offset, local frame


def visible_geoms(m: mujoco.MjModel, groups: Sequence[int]) -> np.ndarray:
  """Ids of the geoms in `groups` whose rgba alpha (material's if any) is not zero."""
  alpha = np.where(m.geom_matid >= 0, m.mat_rgba[np.maximum(m.geom_matid, 0), 3], m.geom_rgba[:, 3])
  keep = np.isin(m.geom_group, np.asarray(groups)) & (alpha != 0)
  return np.nonzero(keep)[0]


def _mesh_planes(m: mujoco.MjModel, geom_id: int) -> np.ndarray:
  mesh = m.geom_dataid[geom_id]
  verts = m.mesh_vert[m.mesh_vertadr[mesh]:m.mesh_vertadr[mesh] + m.mesh_vertnum[mesh]]
  faces = m.mesh_face[m.mesh_faceadr[mesh]:m.mesh_faceadr[mesh] + m.mesh_facenum[mesh]]
  a, b, c = (verts[faces[:, k]] for k in range(3))
  n = np.cross(b - a, c - a)
  n /= np.linalg.norm(n, axis=-1, keepdims=True)
  # Orient every face plane away from the centroid (the hull is convex).
  centre = verts.mean(0)
  offset = np.einsum('fi,fi->f', n, a)
  flip = np.einsum('fi,i->f', n, centre) > offset
  n[flip], offset[flip] = -n[flip], -offset[flip]
  planes = np.concatenate([n, offset[:, None]], -1)
  # Coplanar triangles (a hull's quads and polygon caps) give one half-space each.
  _, first = np.unique(np.round(planes, 5), axis=0, return_index=True)
  return planes[np.sort(first)]


def make_geom_set(m: mujoco.MjModel, geom_ids: Sequence[int]) -> GeomSet:
  geom_ids = np.asarray(geom_ids)
  bad = [mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_GEOM, g) for g in geom_ids
         if m.geom_type[g] not in _SUPPORTED]
  if bad:
    raise ValueError(f'the JAX renderer cannot draw geoms {bad}: use boxes, capsules, '
                     'spheres, planes or convex meshes')
  ids = {t: geom_ids[m.geom_type[geom_ids] == t] for t in _SUPPORTED}
  ids = {t: v for t, v in ids.items() if v.size}
  planes = [_mesh_planes(m, g) for g in ids.get(_MESH, [])]
  faces = max([len(p) for p in planes], default=1)
  # Padding planes (0, 0, 0, 1) hold for every point, so they never cut a hull.
  padded = np.zeros((len(planes), faces, 4), np.float32)
  padded[..., 3] = 1.0
  for i, p in enumerate(planes):
    padded[i, :len(p)] = p
  return GeomSet(ids=ids, size={t: m.geom_size[v].astype(np.float32) for t, v in ids.items()},
                 mesh_planes=padded)


# Each intersector maps local ray origins/directions [R, 3] and one geom's size to
# (t [R], local normal [R, 3]); t is inf where the ray misses.

def _plane(size, o, d):
  t = -o[:, 2] / jnp.where(d[:, 2] < 0, d[:, 2], -1.0)
  p = o + t[:, None] * d
  inside = ((size[0] <= 0) | (jnp.abs(p[:, 0]) <= size[0])) & (
      (size[1] <= 0) | (jnp.abs(p[:, 1]) <= size[1]))
  hit = (d[:, 2] < 0) & (t >= 0) & inside
  n = jnp.broadcast_to(jnp.array([0.0, 0.0, 1.0]), o.shape)
  return jnp.where(hit, t, INF), n


def _sphere_t(o, d, r):
  b = jnp.sum(o * d, -1)
  c = jnp.sum(o * o, -1) - r * r
  disc = b * b - c
  sq = jnp.sqrt(jnp.maximum(disc, 0.0))
  t0, t1 = -b - sq, -b + sq
  t = jnp.where(t0 >= 0, t0, t1)
  return jnp.where((disc >= 0) & (t >= 0), t, INF)


def _sphere(size, o, d):
  t = _sphere_t(o, d, size[0])
  p = o + jnp.where(jnp.isinf(t), 0.0, t)[:, None] * d
  return t, p / size[0]


def _capsule(size, o, d):
  r, h = size[0], size[1]
  # Side: infinite cylinder about z, kept where |z| <= h.
  a = d[:, 0] ** 2 + d[:, 1] ** 2
  b = o[:, 0] * d[:, 0] + o[:, 1] * d[:, 1]
  c = o[:, 0] ** 2 + o[:, 1] ** 2 - r * r
  disc = b * b - a * c
  sq = jnp.sqrt(jnp.maximum(disc, 0.0))
  a_safe = jnp.where(a > 1e-12, a, 1.0)
  t0, t1 = (-b - sq) / a_safe, (-b + sq) / a_safe
  t_side = jnp.where(t0 >= 0, t0, t1)
  z = o[:, 2] + t_side * d[:, 2]
  t_side = jnp.where((disc >= 0) & (a > 1e-12) & (t_side >= 0) & (jnp.abs(z) <= h), t_side, INF)
  cap = jnp.array([0.0, 0.0, 1.0]) * h
  t_top = _sphere_t(o - cap, d, r)
  t_bot = _sphere_t(o + cap, d, r)
  t = jnp.minimum(t_side, jnp.minimum(t_top, t_bot))
  p = o + jnp.where(jnp.isinf(t), 0.0, t)[:, None] * d
  axis = jnp.clip(p[:, 2], -h, h)
  n = (p - axis[:, None] * jnp.array([0.0, 0.0, 1.0])) / r
  return t, n


def _box(size, o, d):
  d_safe = jnp.where(jnp.abs(d) > 1e-12, d, 1e-12)
  t_lo = (-size - o) / d_safe
  t_hi = (size - o) / d_safe
  t_near = jnp.minimum(t_lo, t_hi)
  t_far = jnp.maximum(t_lo, t_hi)
  enter = jnp.max(t_near, -1)
  leave = jnp.min(t_far, -1)
  axis = jnp.argmax(t_near, -1)
  # Ray starting inside the box: the exit face (as mj_ray does).
  inside = enter < 0
  t = jnp.where(inside, leave, enter)
  axis = jnp.where(inside, jnp.argmin(t_far, -1), axis)
  hit = (enter <= leave) & (leave >= 0)
  sign = -jnp.sign(jnp.take_along_axis(d, axis[:, None], -1))[:, 0]
  sign = jnp.where(inside, -sign, sign)
  n = jax.nn.one_hot(axis, 3) * sign[:, None]
  return jnp.where(hit, t, INF), n


def dot3(a, b):
  """Sum over the last axis (size 3) of a * b, broadcast: elementwise products, which XLA
  fuses, run several times faster on CPU than matrix products with a contraction of 3."""
  return a[..., 0] * b[..., 0] + a[..., 1] * b[..., 1] + a[..., 2] * b[..., 2]


def _mesh(planes, o, d):
  normal, offset = planes[:, :3], planes[:, 3]
  num = offset[None] - dot3(o[:, None], normal[None])   # [R, F] >= 0 inside a face plane.
  den = dot3(d[:, None], normal[None])                   # [R, F]
  den_safe = jnp.where(jnp.abs(den) > 1e-12, den, 1e-12)
  t = num / den_safe
  entering = den < -1e-12
  leaving = den > 1e-12
  t_entering = jnp.where(entering, t, -INF)
  t_enter = jnp.max(t_entering, -1)
  t_leave = jnp.min(jnp.where(leaving, t, INF), -1)
  parallel_out = jnp.any((jnp.abs(den) <= 1e-12) & (num < 0), -1)
  face = jnp.argmax(t_entering, -1)
  hit = (t_enter <= t_leave) & (t_enter >= 0) & ~parallel_out
  return jnp.where(hit, t_enter, INF), normal[face]


_INTERSECT = {_PLANE: _plane, _SPHERE: _sphere, _CAPSULE: _capsule, _BOX: _box}


def cast(geoms: GeomSet, geom_xpos: jax.Array, geom_xmat: jax.Array, origins: jax.Array,
         dirs: jax.Array, nearest: tuple | None = None) -> tuple[jax.Array, jax.Array, jax.Array]:
  """Nearest hit of each ray (nearer than `nearest`, hits found before, if given).

  Args:
    geoms: static geom set (`make_geom_set`).
    geom_xpos: [ngeom, 3] world positions (from mjx.Data or a host copy).
    geom_xmat: [ngeom, 3, 3] world orientations.
    origins: [R, 3] ray origins.
    dirs: [R, 3] unit ray directions.

  Returns:
    dist [R] (inf where nothing is hit), geom [R] int32 (-1 where nothing is hit) and
    normal [R, 3] in world coordinates, facing the ray.
  """
  if nearest is None:
    best_t = jnp.full(origins.shape[:1], INF)
    best_g = jnp.full(origins.shape[:1], -1, jnp.int32)
    best_n = jnp.zeros_like(origins)
  else:
    best_t, best_g, best_n = (jnp.asarray(x) for x in nearest)
  for gtype, ids in geoms.ids.items():
    xpos, xmat = geom_xpos[ids], geom_xmat[ids]                     # [n, 3], [n, 3, 3]
    # Into each geom's frame: x_local[i] = sum_j xmat[j, i] x[j].
    to_local = lambda v: dot3(v[..., None, :], jnp.swapaxes(xmat, -1, -2)[None])
    o_local = to_local(origins[:, None] - xpos[None])               # [R, n, 3]
    d_local = to_local(dirs[:, None])
    if gtype == _MESH:
      params = jnp.asarray(geoms.mesh_planes)
      fn = _mesh
    else:
      params = jnp.asarray(geoms.size[gtype])
      fn = _INTERSECT[gtype]
    t, n_local = jax.vmap(fn, in_axes=(0, 1, 1), out_axes=(1, 1))(params, o_local, d_local)
    if len(ids) == 1:
      # No gather for a lone geom: with a constant normal (the floor plane) XLA would
      # constant-fold one of [batch x rays] floats into the program.
      k = jnp.zeros(t.shape[:1], jnp.int32)
      t_k, n_k = t[:, 0], n_local[:, 0]
      n_world = dot3(xmat[0][None], n_k[:, None])
    else:
      k = jnp.argmin(t, -1)                                          # [R]
      t_k = jnp.take_along_axis(t, k[:, None], -1)[:, 0]
      n_k = jnp.take_along_axis(n_local, k[:, None, None], 1)[:, 0]
      n_world = dot3(xmat[k], n_k[:, None])
    better = t_k < best_t
    best_t = jnp.where(better, t_k, best_t)
    best_g = jnp.where(better, jnp.asarray(ids, jnp.int32)[k], best_g)
    best_n = jnp.where(better[:, None], n_world, best_n)
  norm = jnp.linalg.norm(best_n, axis=-1, keepdims=True)
  best_n = best_n / jnp.where(norm > 0, norm, 1.0)
  # Face the normal towards the viewer (one-sided planes already do).
  best_n = jnp.where(jnp.sum(best_n * dirs, -1, keepdims=True) > 0, -best_n, best_n)
  return best_t, best_g, best_n
