"""How precisely one poke must be given to reach a `poked` goal's pose: the goal's own poke
replayed exactly, decoded from its true label bins, and perturbed.

The goals are made as the `poked` suite makes them (`tasks._poked`): one random poke at a
long-axis target (p within 60% of its footprint radius of its centre, theta and length
uniform), on MuJoCo's C engine, kept where the target moved 3 to 8 cm, stayed upright
and no other object moved 1 cm; the poke's location label is the target's pixel seen
nearest above p. Replaying the goal's poke from the same start reaches the goal exactly;
every other poke is scored against it as the evaluation scores a planner: pose error
(the major axes' angle, modulo 180 deg) and relative location error. The variants:

  exact:        the goal's poke (a check: the engine is deterministic);
  bins:         the poke a perfect classifier of the three label heads gives, decoded as
                greedy decodes its bins (`planners.bins_to_action`: the location bin's
                centre pixel unprojected onto the scene, theta and length at their bins'
                centres);
  bins_loc / bins_angle / bins_length: one head's bin decoded, the others exact;
  loc_Xmm:      the poke point moved X mm in a random direction, the rest exact;
  angle_Xdeg:   theta turned by X deg (either sign);
  across_Xmm / along_Xmm: the poke point moved X mm across the stroke or along it (the
                push ending X mm further or shorter), the rest exact;
  same_end_Xmm: the stroke 2X mm longer or shorter with its end kept (it starts X mm
                further back or on): the label's point (the stroke's midpoint) moves X mm
                along it, and what the finger does after it meets the object does not;
  centre_push:  the ground-truth push through the target towards the goal's position
                (`planners.oracle_push`, the `oracle` planner's poke): a pose-blind poke
                that knows where the goal is, as blob's does;
  none:         no poke (the start's pose error).

  python experiments/poke_resolution.py --out experiments/results/poke_resolution \
      [--per_pool 96] [--seed 0]

Up to --per_pool goals a pool (fewer where its long-axis objects rarely give one in 40
batches of 256 scenes). Writes OUT/resolution.json (per pool: the targets, per-task
values of each variant; over all pools: mean and median with bootstrap 95% intervals)
and OUT/resolution.md (the summary table).
"""

import argparse
import dataclasses
import json
import pathlib
import sys
import time

import jax
import jax.numpy as jnp
import numpy as np

from poke_jax.configs import default
from poke_jax.data import labels
from poke_jax.evaluation import metrics
from poke_jax.planning import planners
from poke_jax.planning import tasks as tasks_lib
from poke_jax.sim import cpu_physics
from poke_jax.sim import geometry
from poke_jax.sim import rotations
from poke_jax.sim import world as world_lib

LOC_MM = (2, 5, 10, 16, 25)
ANGLE_DEG = (5, 10, 20)
SPLIT_MM = (5, 10, 20)
METRICS = ('pose_error_deg', 'relative_location_error')


def goal_pokes(world, physics, per_pool: int, seed: int) -> dict:
  """Up to `per_pool` `poked` goals (the module's docstring): the starts (a `CpuState`),
  their frames' distance maps [T, H, W], the goal pokes [T, 4] and their label pixels
  [T, 2], the targets [T] and their goal positions [T, 3] and quaternions [T, 4]."""
  cfg = world.config
  r = world.renderer
  radius = np.asarray(world.object_radius, np.float64)
  long_axis = geometry.elongation(world) > 1.5
  lo, hi = (float(v) for v in cfg.poke_length)
  render = jax.jit(jax.vmap(lambda xpos, xmat: r(xpos, xmat)))
  sample = jax.jit(jax.vmap(world.sample_scene))
  origins, dirs = (np.asarray(a) for a in r.pixel_rays(r.default_params()))
  rng = np.random.default_rng([seed, world.pool])
  kept = []
  for batch in range(40):
    keys = jax.random.split(jax.random.fold_in(jax.random.key(seed), 1000 * world.pool + batch),
                            256)
    masks, xys, yaws = (np.asarray(a, np.float64) for a in sample(keys))
    masks = masks.astype(bool)
    before = physics.place(masks, xys, yaws)
    frames = render(*(jnp.asarray(a) for a in physics.geom_poses(before)))
    object_id = np.asarray(frames.object_id).reshape(len(masks), -1)
    distance = np.asarray(frames.distance)
    pos, _ = physics.object_pose(before)
    rows, slots, pixels, pokes = [], [], [], []
    for i in range(len(masks)):
      visible = [s for s in np.nonzero(masks[i] & long_axis)[0] if np.any(object_id[i] == s)]
      if not visible:
        continue
      slot = int(rng.choice(visible))
      # `tasks._poked`'s draw: p within 60% of the footprint radius of the centre.
      reach = 0.6 * radius[slot] * np.sqrt(rng.uniform())
      angle = rng.uniform(0, 2 * np.pi)
      p = pos[i, slot, :2] + reach * np.array([np.cos(angle), np.sin(angle)])
      # Its label pixel: the target's pixel seen nearest above p.
      on = np.nonzero(object_id[i] == slot)[0]
      hit = origins[on] + distance[i].reshape(-1)[on, None] * dirs[on]
      index = int(on[np.argmin(np.linalg.norm(hit[:, :2] - p, axis=-1))])
      pokes.append([p[0], p[1], rng.uniform(0, 2 * np.pi), rng.uniform(lo, hi)])
      pixels.append(divmod(index, r.width))
      rows.append(i)
      slots.append(slot)
    if not rows:
      continue
    rows, slots = np.asarray(rows), np.asarray(slots)
    start = _take(before, rows)
    after = physics.poke(start, np.asarray(pokes))
    pos0, _ = physics.object_pose(start)
    pos1, quat1 = physics.object_pose(after)
    shift = np.linalg.norm(pos1[..., :2] - pos0[..., :2], axis=-1)          # [b, N]
    k = np.arange(len(rows))
    quat = quat1[k, slots]
    lean = np.degrees(np.arccos(np.clip(1 - 2 * (quat[:, 1] ** 2 + quat[:, 2] ** 2), -1, 1)))
    for j, slot in enumerate(slots):
      others = masks[rows[j]].copy()
      others[slot] = False
      limit = cfg.arena_half - radius[slot] - cfg.spawn_margin
      if (tasks_lib.POKED_SHIFT[0] <= shift[j, slot] <= tasks_lib.POKED_SHIFT[1]
          and not np.any(shift[j][others] > tasks_lib.POKED_OTHERS)
          and lean[j] <= tasks_lib.POKED_TILT and np.all(np.abs(pos1[j, slot, :2]) <= limit)):
        kept.append((_take(start, np.array([j])), distance[rows[j]], pokes[j], pixels[j],
                     slot, pos1[j, slot], quat[j]))
      if len(kept) == per_pool:
        break
    if len(kept) == per_pool:
      break
  if not kept:
    raise ValueError(f'pool {world.pool}: no goal laid out')
  starts, distances, goal_pokes_, pixels, slots, goal_pos, goal_quat = zip(*kept)
  return dict(start=cpu_physics.CpuState(*(np.concatenate([getattr(s, f.name) for s in starts])
                                           for f in dataclasses.fields(starts[0]))),
              distance=np.stack(distances), poke=np.asarray(goal_pokes_, np.float64),
              pixel=np.asarray(pixels, np.float32), slot=np.asarray(slots),
              goal_pos=np.stack(goal_pos), goal_quat=np.stack(goal_quat))


def _take(state: cpu_physics.CpuState, rows: np.ndarray) -> cpu_physics.CpuState:
  return cpu_physics.CpuState(*(getattr(state, f.name)[rows]
                                for f in dataclasses.fields(state)))


def variant_pokes(world, bins, goals, rng) -> tuple[dict, np.ndarray]:
  """Each variant's pokes [T, 4] (but `centre_push` and `none`), and how far [T] (m) the
  goal poke's location bin, decoded at its centre, lies from the goal poke's point."""
  r = world.renderer
  poke = goals['poke']
  xy, theta, length = poke[:, :2], poke[:, 2], poke[:, 3]
  loc = labels.location_bin(bins, jnp.asarray(goals['pixel']), r.height, r.width)
  centre = labels.location_centre(bins, loc, r.height, r.width)
  decoded = np.asarray(jax.vmap(r.unproject)(centre, jnp.asarray(goals['distance'])))[:, :2]
  ang = np.asarray(labels.angle_centre(bins, labels.angle_bin(bins, jnp.asarray(theta))))
  size = np.asarray(labels.length_centre(bins, labels.length_bin(bins, jnp.asarray(length))))
  joined = lambda p, t, s: np.concatenate([p, t[:, None], s[:, None]], 1)
  out = dict(exact=poke, bins=joined(decoded, ang, size), bins_loc=joined(decoded, theta, length),
             bins_angle=joined(xy, ang, length), bins_length=joined(xy, theta, size))
  for mm in LOC_MM:
    a = rng.uniform(0, 2 * np.pi, len(poke))
    out[f'loc_{mm}mm'] = joined(xy + mm / 1000 * np.stack([np.cos(a), np.sin(a)], -1),
                                theta, length)
  for deg in ANGLE_DEG:
    sign = rng.choice([-1.0, 1.0], len(poke))
    out[f'angle_{deg}deg'] = joined(xy, theta + sign * np.radians(deg), length)
  u = np.stack([np.cos(theta), np.sin(theta)], -1)
  normal = np.stack([-u[:, 1], u[:, 0]], -1)
  for mm in SPLIT_MM:
    sign = rng.choice([-1.0, 1.0], (len(poke), 1))
    out[f'across_{mm}mm'] = joined(xy + sign * mm / 1000 * normal, theta, length)
    out[f'along_{mm}mm'] = joined(xy + sign * mm / 1000 * u, theta, length)
    # The stroke longer or shorter by 2 X, its end kept: it starts X further back or on.
    lo, hi = (float(v) for v in world.config.poke_length)
    longer = np.clip(length - sign[:, 0] * 2 * mm / 1000, lo, hi)
    out[f'same_end_{mm}mm'] = joined(xy + 0.5 * (length - longer)[:, None] * u, theta, longer)
  return out, np.linalg.norm(decoded - xy, axis=-1)


def scores(pos, quat, goals) -> dict:
  """Pose error (deg, modulo 180: every target has a long axis) and relative location
  error [T] of the targets' final positions [T, 3] and quaternions [T, 4], as
  `metrics.episode_metrics` scores them."""
  initial = np.linalg.norm(goals['start_xy'] - goals['goal_pos'][:, :2], axis=-1)
  final = np.linalg.norm(pos[:, :2] - goals['goal_pos'][:, :2], axis=-1)
  return dict(pose_error_deg=metrics.heading_error_deg(quat, goals['goal_quat'],
                                                       np.ones(len(quat), bool)),
              relative_location_error=final / np.maximum(initial, 1e-6))


def main(argv=None):
  parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
  parser.add_argument('--out', required=True)
  parser.add_argument('--per_pool', type=int, default=96)
  parser.add_argument('--seed', type=int, default=0)
  args = parser.parse_args(argv)
  out = pathlib.Path(args.out)
  if (out / 'resolution.json').exists():
    sys.exit(f'error: {out / "resolution.json"} exists; choose another --out')
  if args.per_pool <= 0:
    sys.exit(f'error: --per_pool={args.per_pool} must be positive')
  out.mkdir(parents=True, exist_ok=True)
  config = default.get_config()
  bins = labels.Bins.from_config(config)
  rng = np.random.default_rng(args.seed)
  results, tic = {}, time.perf_counter()
  for pool in range(world_lib.num_pools(config.sim)):
    world = world_lib.PokeWorld(config.sim, config.render, pool=pool)
    physics = cpu_physics.CpuPhysics(world)
    goals = goal_pokes(world, physics, args.per_pool, args.seed)
    pokes, offset = variant_pokes(world, bins, goals, rng)
    slots, k = goals['slot'], np.arange(len(goals['slot']))
    pos0, quat0 = physics.object_pose(goals['start'])
    goals['start_xy'] = pos0[k, slots, :2]
    push = jax.jit(jax.vmap(planners.oracle_push(world, config)))
    pokes['centre_push'] = np.asarray(push(
        jnp.asarray(slots), jnp.asarray(pos0[k, slots, :2], jnp.float32),
        jnp.asarray(rotations.yaw_from_quat(quat0[k, slots]), jnp.float32),
        jnp.asarray(goals['goal_pos'][:, :2], jnp.float32))[0])
    per_pool = {'none': scores(pos0[k, slots], quat0[k, slots], goals)}
    for name, poke in pokes.items():
      pos1, quat1 = physics.object_pose(physics.poke(goals['start'], poke))
      per_pool[name] = scores(pos1[k, slots], quat1[k, slots], goals)
    results[pool] = dict(objects=[world.object_names[s] for s in slots],
                         bins_location_offset_m=offset.tolist(),
                         pokes={name: {m: v.tolist() for m, v in s.items()}
                                for name, s in per_pool.items()})
    print(f'pool {pool}: {len(slots)} goals, {time.perf_counter() - tic:.0f} s', flush=True)
  names = list(results[0]['pokes'])
  summary = {name: {m: metrics.describe(np.concatenate(
      [results[p]['pokes'][name][m] for p in results])) for m in METRICS} for name in names}
  offset = np.concatenate([results[p]['bins_location_offset_m'] for p in results])
  (out / 'resolution.json').write_text(json.dumps(dict(
      per_pool=args.per_pool, seed=args.seed, summary=summary,
      bins_location_offset_m=metrics.describe(offset),
      pools={str(p): v for p, v in results.items()}), indent=1))
  lines = ['| poke | pose error (deg), mean [95% interval], median | relative location '
           'error, mean [95% interval], median |', '| --- | --- | --- |']
  for name in names:
    cells = []
    for m in METRICS:
      s = summary[name][m]
      cells.append(f'{s["mean"]:.3g} [{s["mean_ci"][0]:.3g}, {s["mean_ci"][1]:.3g}], '
                   f'{s["median"]:.3g}')
    lines.append(f'| {name} | ' + ' | '.join(cells) + ' |')
  lines.append('')
  lines.append(f'Location bins decoded at their centres are {1000 * offset.mean():.1f} mm '
               f'from the goal poke\'s point on average (median {1000 * np.median(offset):.1f}).')
  (out / 'resolution.md').write_text('\n'.join(lines) + '\n')
  print('\n'.join(lines))


if __name__ == '__main__':
  main()
