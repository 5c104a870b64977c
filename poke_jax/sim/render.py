"""A pure-JAX ray-casting renderer for the poking world: RGB, depth and segmentation.

Rendering is a function of the geoms' world poses alone, so it jits and vmaps with the
physics and can sit inside closed loops on CPU or GPU. One primary ray per pixel through
the MJCF camera's pinhole, Lambert and Blinn-Phong shading under the MJCF's directional
light, a shadow ray per pixel (optional), the wood texture on table and walls, and
optional Gaussian sensor noise. `RenderParams` carries everything domain randomization
may change (camera pose, light, colours); `randomize_params` jitters it from a key.
"""

from __future__ import annotations

import dataclasses
from typing import Sequence

import cv2
import jax
import jax.numpy as jnp
import mujoco
import numpy as np
from flax import struct

from poke_jax.sim import raycast

BACKGROUND = (0.25, 0.27, 0.3)
AMBIENT = 0.35
SPECULAR = 0.25
SHININESS = 24.0

# XLA options of every program that renders (the dataset renderer, the closed-loop
# episodes' physics-and-render steps, `batched.jitted`'s render, the static hits here).
# With the GPU autotuner at its default level, compiling the renderer of some (pool,
# batch of worlds) never ends in practice: on one H100 at 227 x 227, pool 2's for 125 or
# 250 worlds ran past 40 s where its other batches compile in 1 to 8 s, and one H200 at
# 64 x 64 spent over 9 minutes on pool 1's for 834 worlds; at level 0 pool 2's for 250
# compiled in 1.6 s (experiments/results/render_compile_h100/). The option means nothing on
# a CPU.
COMPILER_OPTIONS = {'xla_gpu_autotune_level': 0}


@struct.dataclass
class RenderParams:
  """What a render may vary between calls; a pytree, so it can be batched."""
  cam_pos: jax.Array     # [3]
  cam_mat: jax.Array     # [3, 3], columns are the camera's x, y, z axes (looks along -z).
  light_dir: jax.Array   # [3], unit direction the light travels.
  light_gain: jax.Array  # [] diffuse intensity.
  geom_rgb: jax.Array    # [ngeom, 3] base colours in [0, 1].


@struct.dataclass
class Frame:
  """One rendered image with its per-pixel ground truth."""
  rgb: jax.Array        # [H, W, 3] uint8
  depth: jax.Array      # [H, W] float32 camera z-depth in metres (0 where nothing is hit).
  distance: jax.Array   # [H, W] float32 distance along the pixel ray (inf where nothing).
  geom_id: jax.Array    # [H, W] int32, -1 for background.
  object_id: jax.Array  # [H, W] int32 object slot, -1 for the table, walls and robot.


@dataclasses.dataclass(frozen=True)
class RandomizationConfig:
  """Scales of the domain randomization hooks (all zero: off)."""
  light_angle: float = 0.0   # radians of light-direction jitter.
  light_gain: float = 0.0    # relative intensity jitter.
  color: float = 0.0         # additive RGB jitter per geom.
  camera_pos: float = 0.0    # metres.
  camera_angle: float = 0.0  # radians.


def _rotation(axis_angle: jax.Array) -> jax.Array:
  """Rodrigues' formula: [3] axis-angle to a [3, 3] rotation matrix."""
  angle = jnp.linalg.norm(axis_angle)
  k = axis_angle / jnp.maximum(angle, 1e-12)
  kx = jnp.array([[0, -k[2], k[1]], [k[2], 0, -k[0]], [-k[1], k[0], 0]])
  return jnp.eye(3) + jnp.sin(angle) * kx + (1 - jnp.cos(angle)) * kx @ kx


def randomize_params(params: RenderParams, key: jax.Array,
                     config: RandomizationConfig) -> RenderParams:
  """Jitters camera pose, light and colours; identity when every scale is 0."""
  k = jax.random.split(key, 6)
  light = _rotation(config.light_angle * jax.random.normal(k[0], (3,))) @ params.light_dir
  gain = params.light_gain * (1 + config.light_gain * jax.random.uniform(k[1], (), minval=-1, maxval=1))
  rgb = jnp.clip(params.geom_rgb + config.color * jax.random.uniform(
      k[2], params.geom_rgb.shape, minval=-1, maxval=1), 0, 1)
  cam_pos = params.cam_pos + config.camera_pos * jax.random.normal(k[3], (3,))
  cam_mat = _rotation(config.camera_angle * jax.random.normal(k[4], (3,))) @ params.cam_mat
  return params.replace(cam_pos=cam_pos, cam_mat=cam_mat, light_dir=light, light_gain=gain,
                        geom_rgb=rgb)


def check_image_size(height: int, width: int) -> None:
  if not (16 <= height <= 1024 and 16 <= width <= 1024):
    raise ValueError(f'image size {height}x{width} out of range: each side must be 16 to 1024')


def _load_texture(m: mujoco.MjModel, tex_id: int) -> np.ndarray:
  w, h, c = m.tex_width[tex_id], m.tex_height[tex_id], m.tex_nchannel[tex_id]
  data = m.tex_data[m.tex_adr[tex_id]:m.tex_adr[tex_id] + w * h * c].reshape(h, w, c)
  return (data[..., :3] / 255.0).astype(np.float32)


class Renderer:
  """Renders one camera of a compiled scene at a fixed resolution.

  Static data (which geoms, their types, mesh planes, textures) is prepared on the host
  once; `__call__` is a pure function of geom poses and `RenderParams`.
  """

  def __init__(self, m: mujoco.MjModel, camera: str = 'kinect', height: int = 64,
               width: int = 64, groups: Sequence[int] = (0, 1, 4), shadows: bool = True,
               noise_std: float = 0.0, geom_object: np.ndarray | None = None):
    check_image_size(height, width)
    cam = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_CAMERA, camera)
    if cam < 0:
      raise ValueError(f'unknown camera {camera!r}')
    self.height, self.width = height, width
    self.groups = tuple(groups)
    self.shadows, self.noise_std = shadows, noise_std
    self.geom_ids = raycast.visible_geoms(m, groups)
    self.geoms = raycast.make_geom_set(m, self.geom_ids)
    self.fovy = float(np.deg2rad(m.cam_fovy[cam]))
    d = mujoco.MjData(m)
    mujoco.mj_forward(m, d)
    self._cam_pos = d.cam_xpos[cam].copy()
    self._cam_mat = d.cam_xmat[cam].reshape(3, 3).copy()
    # The first MJCF light (the arena's sun) sets the direction and intensity.
    self._light_dir = d.light_xdir[0].copy() if m.nlight else np.array([0.0, 0.0, -1.0])
    self._light_gain = float(m.light_diffuse[0].mean()) if m.nlight else 0.7
    matid = m.geom_matid
    rgba = np.where(matid[:, None] >= 0, m.mat_rgba[np.maximum(matid, 0)], m.geom_rgba)
    self._geom_rgb = rgba[:, :3].astype(np.float32)
    # Textured geoms: texture index per geom (-1 none) and repeat scale.
    tex = np.full(m.ngeom, -1)
    repeat = np.ones((m.ngeom, 2), np.float32)
    textures = []
    for g in range(m.ngeom):
      if matid[g] >= 0:
        t = m.mat_texid[matid[g]].max()
        if t >= 0:
          if t not in textures:
            textures.append(int(t))
          tex[g] = textures.index(int(t))
          repeat[g] = m.mat_texrepeat[matid[g]]
    self._geom_tex = tex.astype(np.int32)
    self._geom_texrepeat = repeat
    images = [_load_texture(m, t) for t in textures] or [np.ones((1, 1, 3), np.float32)]
    size = max(i.shape[0] for i in images)
    self._textures = np.stack([cv2.resize(i, (size, size)) for i in images])
    self._geom_object = (np.full(m.ngeom, -1, np.int32) if geom_object is None
                         else np.asarray(geom_object, np.int32))
    # Fast path for the default camera and light (`params=None`): the world body's geoms
    # never move, so their primary hits are cast once here; shadow rays skip the planes
    # that face the light (one-sided, they cannot stop a ray leaving them).
    static = m.geom_bodyid[self.geom_ids] == 0
    self._moving = raycast.make_geom_set(m, self.geom_ids[~static])
    # One jitted program: op by op, each of the cast's operations would compile apart
    # (seconds per renderer on a CPU).
    static_geoms = raycast.make_geom_set(m, self.geom_ids[static])
    xmat = d.geom_xmat.reshape(-1, 3, 3)

    def static_hits(params, geom_xpos, geom_xmat):
      return raycast.cast(static_geoms, geom_xpos, geom_xmat, *self.pixel_rays(params))

    hits = jax.jit(static_hits, compiler_options=COMPILER_OPTIONS)(
        self.default_params(), d.geom_xpos, xmat)
    self._static_hits = jax.tree_util.tree_map(np.asarray, hits)
    plane_normal = xmat[:, :, 2]
    blind = (m.geom_type[self.geom_ids] == mujoco.mjtGeom.mjGEOM_PLANE) & (
        plane_normal[self.geom_ids] @ -self._light_dir >= 0)
    self._shadow_casters = raycast.make_geom_set(m, self.geom_ids[~blind])

  def default_params(self) -> RenderParams:
    return RenderParams(cam_pos=jnp.asarray(self._cam_pos, jnp.float32),
                        cam_mat=jnp.asarray(self._cam_mat, jnp.float32),
                        light_dir=jnp.asarray(self._light_dir, jnp.float32),
                        light_gain=jnp.asarray(self._light_gain, jnp.float32),
                        geom_rgb=jnp.asarray(self._geom_rgb))

  def pixel_rays(self, params: RenderParams) -> tuple[jax.Array, jax.Array]:
    """Origins and unit directions [H * W, 3] through pixel centres, row-major from the top."""
    tan = np.tan(self.fovy / 2)
    aspect = self.width / self.height
    x = (2 * (np.arange(self.width) + 0.5) / self.width - 1) * tan * aspect
    y = (1 - 2 * (np.arange(self.height) + 0.5) / self.height) * tan
    xx, yy = np.meshgrid(x, y)
    local = np.stack([xx, yy, -np.ones_like(xx)], -1).reshape(-1, 3).astype(np.float32)
    dirs = jnp.asarray(local) @ params.cam_mat.T
    dirs = dirs / jnp.linalg.norm(dirs, axis=-1, keepdims=True)
    return jnp.broadcast_to(params.cam_pos, dirs.shape), dirs

  def unproject(self, pixel: jax.Array, distance: jax.Array | None = None,
                plane_z: jax.Array | float = 0.0) -> jax.Array:
    """World point [3] seen at the pixel nearest to `pixel` (row, col), default camera:
    the frame's `distance` map [H, W] along the pixel's ray where finite there, else where
    the ray meets the horizontal plane at height `plane_z`."""
    row = jnp.clip(jnp.round(pixel[0]), 0, self.height - 1).astype(jnp.int32)
    col = jnp.clip(jnp.round(pixel[1]), 0, self.width - 1).astype(jnp.int32)
    origins, dirs = self.pixel_rays(self.default_params())
    o, d = origins[row * self.width + col], dirs[row * self.width + col]
    t = (plane_z - o[2]) / jnp.minimum(d[2], -1e-6)
    if distance is not None:
      t = jnp.where(jnp.isfinite(distance[row, col]), distance[row, col], t)
    return o + t * d

  def project(self, points: jax.Array, params: RenderParams | None = None) -> jax.Array:
    """Pixel coordinates [..., 2] as (row, col) of world points [..., 3], inverse of `pixel_rays`.

    Pixel centres sit at integer coordinates; points behind the camera give nonsense.
    """
    params = self.default_params() if params is None else params
    local = (points - params.cam_pos) @ params.cam_mat
    tan = np.tan(self.fovy / 2)
    x = local[..., 0] / -local[..., 2] / (tan * self.width / self.height)
    y = local[..., 1] / -local[..., 2] / tan
    return jnp.stack([(1 - y) * self.height / 2 - 0.5, (x + 1) * self.width / 2 - 0.5], -1)

  def _albedo(self, params, geom, point):
    base = params.geom_rgb[jnp.maximum(geom, 0)]
    tex_id = jnp.asarray(self._geom_tex)[jnp.maximum(geom, 0)]
    rep = jnp.asarray(self._geom_texrepeat)[jnp.maximum(geom, 0)]
    # Planar projection of the hit point: top faces by (x, y), walls by (x + y, z).
    uv = jnp.stack([point[:, 0] + 0.37 * point[:, 2], point[:, 1] + point[:, 2]], -1) * rep / 2
    size = self._textures.shape[1]
    ij = jnp.floor(jnp.mod(uv, 1.0) * size).astype(jnp.int32)
    texel = jnp.asarray(self._textures)[jnp.maximum(tex_id, 0), ij[:, 1], ij[:, 0]]
    return jnp.where((tex_id >= 0)[:, None], texel * base, base)

  def __call__(self, geom_xpos: jax.Array, geom_xmat: jax.Array,
               params: RenderParams | None = None, key: jax.Array | None = None) -> Frame:
    """Renders geoms at the given world poses ([ngeom, 3], [ngeom, 3, 3]); `params=None`
    is the default camera and light, on a faster path (same image up to float rounding)."""
    fast = params is None
    params = self.default_params() if fast else params
    origins, dirs = self.pixel_rays(params)
    if fast:
      t, geom, normal = raycast.cast(self._moving, geom_xpos, geom_xmat, origins, dirs,
                                     nearest=self._static_hits)
    else:
      t, geom, normal = raycast.cast(self.geoms, geom_xpos, geom_xmat, origins, dirs)
    hit = geom >= 0
    t_safe = jnp.where(hit, t, 0.0)
    point = origins + t_safe[:, None] * dirs
    to_light = -params.light_dir / jnp.linalg.norm(params.light_dir)
    lambert = jnp.maximum(raycast.dot3(normal, to_light), 0.0)
    if self.shadows:
      casters = self._shadow_casters if fast else self.geoms
      shadow_t, _, _ = raycast.cast(casters, geom_xpos, geom_xmat, point + 1e-3 * normal,
                                    jnp.broadcast_to(to_light, dirs.shape))
      lambert = jnp.where(jnp.isinf(shadow_t), lambert, 0.0)
    half = to_light[None] - dirs
    half = half / jnp.linalg.norm(half, axis=-1, keepdims=True)
    spec = SPECULAR * jnp.maximum(jnp.sum(normal * half, -1), 0.0) ** SHININESS
    spec = jnp.where(lambert > 0, spec, 0.0)
    albedo = self._albedo(params, geom, point)
    color = albedo * (AMBIENT + params.light_gain * lambert)[:, None] + spec[:, None]
    color = jnp.where(hit[:, None], color, jnp.asarray(BACKGROUND))
    rgb = color.reshape(self.height, self.width, 3) * 255.0
    if key is not None and self.noise_std > 0:
      rgb = rgb + self.noise_std * jax.random.normal(key, rgb.shape)
    rgb = jnp.clip(jnp.round(rgb), 0, 255).astype(jnp.uint8)
    forward = -params.cam_mat[:, 2]
    depth = jnp.where(hit, t_safe * (dirs @ forward), 0.0)
    shape = (self.height, self.width)
    return Frame(rgb=rgb, depth=depth.reshape(shape).astype(jnp.float32),
                 distance=t.reshape(shape).astype(jnp.float32),
                 geom_id=geom.reshape(shape),
                 object_id=jnp.where(hit, jnp.asarray(self._geom_object)[jnp.maximum(geom, 0)],
                                     -1).reshape(shape))

