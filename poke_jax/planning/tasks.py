"""Goal-reaching tasks: an initial scene and a goal image of it with one object displaced.

A suite is a fixed-seed batch of `Task`s, so that every planner sees the same tasks:
  near:        the goal within one poke's reach (3 to 8 cm, turned up to 30 deg);
  far:         at least 3x the longest training poke away;
  pose:        rotation-dominant (45 to 90 deg, under 2 cm), objects with a long axis;
  novel:       `near` goals for the held-out objects (`sim.objects='novel'`);
  distractors: `near` goals with two more objects that stay where they are;
  obstacle:    another object standing half-way between the object and its goal, 15 to
               40 cm away (the room the two objects need, and up to 5 cm more, where
               that room exceeds 35 cm);
  single:      the paper's single-poke protocol (its Figure 5a): `near` goals for objects
               with a long axis, one poke allowed, scored by the pose error;
  poked:       the same protocol with goals a poke has reached: the goal is where one
               random poke at the target (on the C engine) left it, moved 3 to 8 cm, upright,
               with every other object within 1 cm of its place, so that the goal's
               heading is one a poke can give (`single`'s shift and turn are drawn apart).
Initial and goal states are simulated (objects dropped and settled), and the goal pose
used for scoring is the settled one. Each task carries its poke budget (1 for `single`
and `poked`, else `eval.max_pokes`).
"""

from __future__ import annotations

import jax
import jax.numpy as jnp
import ml_collections
import numpy as np
from flax import struct

from poke_jax.sim import cpu_physics
from poke_jax.sim import geometry
from poke_jax.sim import rotations
from poke_jax.sim import world as world_lib

SUITES = ('near', 'far', 'pose', 'novel', 'distractors', 'obstacle', 'single', 'poked')
SINGLE_POKE = ('single', 'poked')   # Suites that allow one poke whatever eval.max_pokes says.
POKED_SHIFT = (0.03, 0.08)   # How far the goal's poke moved the target (m), as `near`'s goals.
POKED_OTHERS = 0.01          # How far it may have moved any other object (m).
POKED_TILT = 10.0            # The most the target may lean after it (deg): `place` stands
                             # objects upright.


@struct.dataclass
class Task:
  """Layouts of the initial and goal scenes (batched: a leading episode axis)."""
  mask: jax.Array       # [N] bool: object slots standing in both scenes.
  xy: jax.Array         # [N, 2] initial positions.
  yaw: jax.Array        # [N] initial headings.
  goal_xy: jax.Array    # [N, 2] goal layout: `xy` with the target's entry changed.
  goal_yaw: jax.Array   # [N]
  target: jax.Array     # [] int32 slot of the object to move.
  budget: jax.Array     # [] int32 pokes allowed.


def suite_sim_config(sim: ml_collections.ConfigDict, suite: str) -> ml_collections.ConfigDict:
  """The world config a suite runs in: held-out objects for `novel`."""
  if suite not in SUITES:
    raise ValueError(f'unknown task suite {suite!r}: choose from {", ".join(SUITES)}')
  if suite != 'novel':
    return sim
  sim = sim.copy_and_resolve_references()
  with sim.unlocked():
    sim.objects = 'novel'
    sim.num_objects = min(sim.num_objects, 2)
    sim.min_objects = 1
  return sim


def _clear(xy, radius, mask, slot, point, margin) -> bool:
  others = mask.copy()
  others[slot] = False
  gap = np.linalg.norm(xy[others] - point, axis=-1) - radius[others] - radius[slot]
  return bool(np.all(gap > margin))


def make_suite(world: world_lib.PokeWorld, suite: str, num: int, seed: int,
               max_poke: float, max_pokes: int = 10) -> Task:
  """`num` tasks of `suite` in `world` (whose objects must suit the suite), seeded, each
  allowed `max_pokes` pokes (one in `SINGLE_POKE` suites); `max_poke` is the longest
  training poke (m), which `far` goals lie at least three times as far as."""
  if suite not in SUITES:
    raise ValueError(f'unknown task suite {suite!r}: choose from {", ".join(SUITES)}')
  if num <= 0:
    raise ValueError(f'number of tasks {num} must be positive')
  cfg = world.config
  budget = 1 if suite in SINGLE_POKE else max_pokes
  if suite == 'poked':
    return _stack(_poked(world, num, seed))
  rng = np.random.default_rng([seed, SUITES.index(suite), world.pool])
  radius = np.asarray(world.object_radius, np.float64)
  long_axis = geometry.elongation(world) > 1.5
  margin = cfg.spawn_margin
  sample = jax.jit(jax.vmap(world.sample_scene))
  tasks = []
  batch = 0
  while len(tasks) < num:
    keys = _scene_keys(seed, suite, world.pool, batch)
    batch += 1
    if batch > 40:
      raise ValueError(f'could not lay out {num} {suite!r} tasks in this arena')
    masks, xys, yaws = (np.asarray(a, np.float64) for a in sample(keys))
    for mask, xy, yaw in zip(masks.astype(bool), xys, yaws):
      if len(tasks) == num:
        break
      present = np.nonzero(mask)[0]
      if suite in ('pose', 'single'):
        present = present[long_axis[present]]
      if suite == 'distractors' and mask.sum() < min(3, world.num_slots, cfg.num_objects):
        continue
      if not len(present):
        continue
      slot = int(rng.choice(present))
      mask = mask.copy()
      if suite == 'obstacle':  # Only the object and one obstacle stand.
        others = [s for s in np.nonzero(mask)[0] if s != slot]
        if not others:
          continue
        obstacle = int(rng.choice(others))
        mask[:] = False
        mask[[slot, obstacle]] = True
      limit = cfg.arena_half - radius[slot] - margin
      turn = rng.uniform(-np.pi / 6, np.pi / 6)
      if suite == 'far':
        goal = rng.uniform(-limit, limit, 2)
        if np.linalg.norm(goal - xy[slot]) < 3 * max_poke:
          continue
      elif suite == 'pose':
        goal = xy[slot] + rng.uniform(-0.02, 0.02, 2) / np.sqrt(2)
        turn = rng.choice([-1, 1]) * rng.uniform(np.pi / 4, np.pi / 2)
      elif suite == 'obstacle':
        goal = rng.uniform(-limit, limit, 2)
        dist = np.linalg.norm(goal - xy[slot])
        need = 2 * (radius[slot] + radius[obstacle]) + 3 * margin
        if not max(need, 0.15) <= dist <= max(0.4, need + 0.05):
          continue
        xy = xy.copy()
        xy[obstacle] = (goal + xy[slot]) / 2
        if not _clear(xy, radius, mask, slot, xy[slot], margin):
          continue
      else:
        angle = rng.uniform(0, 2 * np.pi)
        goal = xy[slot] + rng.uniform(0.03, 0.08) * np.array([np.cos(angle), np.sin(angle)])
      if np.any(np.abs(goal) > limit) or not _clear(xy, radius, mask, slot, goal, margin):
        continue
      goal_xy = xy.copy()
      goal_xy[slot] = goal
      goal_yaw = yaw.copy()
      goal_yaw[slot] = yaw[slot] + turn
      tasks.append(Task(mask=mask, xy=xy, yaw=yaw, goal_xy=goal_xy, goal_yaw=goal_yaw,
                        target=np.int32(slot), budget=np.int32(budget)))
  return _stack(tasks)


def _stack(tasks: list[Task]) -> Task:
  """One batched `Task` of host-side tasks (float64 layouts as float32)."""
  stacked = jax.tree_util.tree_map(lambda *x: np.stack(x), *tasks)
  return jax.tree_util.tree_map(
      lambda x: jnp.asarray(x, jnp.float32) if x.dtype == np.float64 else jnp.asarray(x),
      stacked)


def _scene_keys(seed: int, suite: str, pool: int, batch: int) -> jax.Array:
  return jax.random.split(jax.random.fold_in(
      jax.random.key(seed * 1000 + SUITES.index(suite) * 97 + batch), pool), 256)


def _poked(world: world_lib.PokeWorld, num: int, seed: int) -> list[Task]:
  """`num` `poked` tasks: scenes as `single`'s (a target with a long axis), each poked
  once at the target (p within 60% of its footprint radius of its centre, theta and length
  uniform, as `actions.random_poke_on` draws them) on MuJoCo's C engine, kept where the
  target moved `POKED_SHIFT`, stayed upright within `POKED_TILT` and clear of the walls
  and the others, and no other object moved `POKED_OTHERS`. The goal layout is the
  target's settled position and heading after the poke; the start is the layout
  before it. The engine steps each world alone, so the tasks do not depend on its threads.
  """
  cfg = world.config
  if world.POKE != 'finger':
    raise ValueError(f"the 'poked' suite pokes with the arena's finger; "
                     f'{type(world).__name__} has none')
  physics = cpu_physics.CpuPhysics(world)
  rng = np.random.default_rng([seed, SUITES.index('poked'), world.pool])
  radius = np.asarray(world.object_radius, np.float64)
  long_axis = geometry.elongation(world) > 1.5
  margin = cfg.spawn_margin
  lo, hi = (float(v) for v in cfg.poke_length)
  body = np.asarray(world.qpos_adr)[:, None] + np.arange(7)     # [N, 7] each slot's qpos
  sample = jax.jit(jax.vmap(world.sample_scene))
  tasks = []
  with physics:
    for batch in range(40):
      masks, xys, yaws = (np.asarray(a, np.float64) for a in sample(
          _scene_keys(seed, 'poked', world.pool, batch)))
      masks = masks.astype(bool)
      slots = np.array([rng.choice(np.nonzero(m & long_axis)[0]) if np.any(m & long_axis)
                        else -1 for m in masks])
      keep = slots >= 0
      masks, xys, yaws, slots = masks[keep], xys[keep], yaws[keep], slots[keep]
      if not len(slots):
        continue
      rows = np.arange(len(slots))
      before = physics.place(masks, xys, yaws)
      pos, _ = physics.object_pose(before)
      reach = 0.6 * radius[slots] * np.sqrt(rng.uniform(size=len(slots)))
      angle = rng.uniform(0, 2 * np.pi, len(slots))
      p = pos[rows, slots, :2] + reach[:, None] * np.stack([np.cos(angle), np.sin(angle)], -1)
      action = np.concatenate([p, rng.uniform(0, 2 * np.pi, (len(slots), 1)),
                               rng.uniform(lo, hi, (len(slots), 1))], -1)
      after = physics.poke(before, action)
      pos_after, _ = physics.object_pose(after)
      shift = np.linalg.norm(pos_after[..., :2] - pos[..., :2], axis=-1)     # [B, N]
      qpos = after.qpos[rows[:, None], body[slots]]                           # [B, 7]
      x, y = qpos[:, 4], qpos[:, 5]      # The body's z axis leans by arccos(1 - 2 (x² + y²)).
      lean = np.degrees(np.arccos(np.clip(1 - 2 * (x * x + y * y), -1, 1)))
      for i, slot in enumerate(slots):
        others = masks[i].copy()
        others[slot] = False
        goal = qpos[i, :2]
        limit = cfg.arena_half - radius[slot] - margin
        if (not POKED_SHIFT[0] <= shift[i, slot] <= POKED_SHIFT[1]
            or np.any(shift[i][others] > POKED_OTHERS) or lean[i] > POKED_TILT
            or np.any(np.abs(goal) > limit)
            or not _clear(xys[i], radius, masks[i], slot, goal, margin)):
          continue
        goal_xy, goal_yaw = xys[i].copy(), yaws[i].copy()
        goal_xy[slot] = goal
        goal_yaw[slot] = rotations.yaw_from_quat(qpos[i, 3:])
        tasks.append(Task(mask=masks[i], xy=xys[i], yaw=yaws[i], goal_xy=goal_xy,
                          goal_yaw=goal_yaw, target=np.int32(slot), budget=np.int32(1)))
        if len(tasks) == num:
          return tasks
  raise ValueError(f"could not lay out {num} 'poked' tasks in this arena")


def start_and_goal(world: world_lib.PokeWorld, tasks: Task):
  """Simulated initial states of a batch of tasks [B], their goal images [B, H, W, 3] and
  the targets' settled goal poses: with MJX's JAX kernels both scenes of every task settle
  in one `place_batch` of 2B worlds, so that the program holds one copy of the physics,
  stepped as a batch (tracing a `vmap` of its while loop takes over twice as long); with
  Warp's, whose batches share contact buffers, in two batches of B."""
  if world.impl == 'jax':
    b = tasks.mask.shape[0]
    both = world.place_batch(*(jnp.concatenate([x, y]) for x, y in (
        (tasks.mask, tasks.mask), (tasks.xy, tasks.goal_xy), (tasks.yaw, tasks.goal_yaw))))
    start, goal = (jax.tree_util.tree_map(lambda x, s=s: x[s], both)
                   for s in (slice(None, b), slice(b, None)))
  else:   # Warp's contact buffers, shared by a batch's worlds, do not split: two batches.
    start = world.place_batch(tasks.mask, tasks.xy, tasks.yaw)
    goal = world.place_batch(tasks.mask, tasks.goal_xy, tasks.goal_yaw)
  pos, quat = target_pose(world, goal, tasks.target)
  return start, world.render_batch(goal).rgb, pos, quat


def target_pose(world: world_lib.PokeWorld, states, target: jax.Array):
  """Centre of mass [B, 3] and wxyz quaternion [B, 4] of each world's object `target` [B]."""
  pos, quat = jax.vmap(world.pose_from_qpos)(states.data.qpos)
  rows = jnp.arange(target.shape[0])
  return pos[rows, target], quat[rows, target]
