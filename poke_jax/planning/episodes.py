"""Closed-loop episodes: render -> plan -> poke -> simulate, for a batch of tasks at once.

Every planner runs through one loop over pokes (`run`), whose steps are programs jitted
over the batch's episodes and compiled once per world and batch size:
  begin:   the initial and goal scenes simulated (`tasks.start_and_goal`), the first
           image and the target's pose;
  act:     the jittable planners (`planners.JITTED`) on the current images, `which`
           picking one with `lax.switch` (not batched, so only that planner runs),
           given the location bins whose pokes left the image unchanged
           (`planners.missed_after`);
  advance: the poke of every episode that goes on (a stopped episode keeps its state,
           `world.select`), the next image and the target's pose. A poke whose physics
           diverges (`world.sound`: a non-finite state, or one beyond MuJoCo's bound of
           1e10; MJX's single-precision solver can blow up on a violent contact, such as
           an object flung off the table and then met by the descending finger) is undone
           and ends its episode, marked `diverged`.
The blob baseline plans on the host (OpenCV) between the same begin and advance, so the
physics, which dominates compile time, is compiled once for every planner. An episode
ends when its planner stops or after its task's poke budget (at most `eval.max_pokes`);
the loop ends once every episode of the batch has, so that batches that stop early, and
single-poke suites, cost what they use. Between steps only the stop flags [B] come to
the host (and, for blob, the images).
"""

from __future__ import annotations

import jax
import jax.numpy as jnp
import numpy as np

from poke_jax.planning import blob
from poke_jax.planning import planners as planners_lib
from poke_jax.planning import tasks as tasks_lib
from poke_jax.sim import render as render_lib
from poke_jax.sim import world as world_lib

_PHYSICS: dict = {}
_ACT: dict = {}
_missed_after = jax.jit(planners_lib.missed_after)


def physics(world: world_lib.PokeWorld) -> dict:
  """`begin(tasks)` -> (states, first) and `advance(states, pokes, done, target)` ->
  (states, step) of `world`, jitted programs over a batch of episodes, built once per
  world: `first` and `step` hold the `frame` rendered and the target's `pos` and `quat`;
  `first` also the `goal_rgb` image and the settled `goal_pos` and `goal_quat`; `step`
  also `diverged` [B], the episodes whose poke gave an unsound state (`world.sound`; kept
  as they were). The physics runs as the world's batch functions (`place_batch`,
  `poke_batch`), not as a `vmap` of its per-world ones, whose batched while loops take
  twice as long to trace."""
  if id(world) not in _PHYSICS:
    def observe(states, target):
      pos, quat = tasks_lib.target_pose(world, states, target)
      return dict(frame=world.render_batch(states), pos=pos, quat=quat)

    def begin(tasks):
      start, goal_rgb, goal_pos, goal_quat = tasks_lib.start_and_goal(world, tasks)
      return start, dict(observe(start, tasks.target), goal_rgb=goal_rgb, goal_pos=goal_pos,
                         goal_quat=goal_quat)

    def advance(states, actions, done, target):
      poked = world.poke_batch(states, actions)
      diverged = ~done & ~world_lib.sound(poked.data.qpos, poked.data.qvel)
      states = world.select(done | diverged, states, poked)
      return states, dict(observe(states, target), diverged=diverged)

    _PHYSICS[id(world)] = (world, dict(
        begin=jax.jit(begin, compiler_options=render_lib.COMPILER_OPTIONS),
        advance=jax.jit(advance, compiler_options=render_lib.COMPILER_OPTIONS)))
  return _PHYSICS[id(world)][1]


def act_fn(world: world_lib.PokeWorld, config):
  """The jitted `act(params, states, frames, goal_rgb, targets, goal_pos, missed, keys,
  which)` -> (pokes [B, 4], stop [B], location bins [B]) of every jittable planner
  (`which`: `planner_index(name)`),
  cached per world and the config's planning fields (`planners.planning_key`), so that
  it compiles once per (world, batch size) whatever the weights were trained with."""
  key = (id(world), planners_lib.planning_key(config))
  if key not in _ACT:
    fns = tuple(planners_lib.make_planner(n, world, config) for n in planners_lib.JITTED)

    def plan_one(params, state, frame, goal_rgb, target, goal_pos, missed, key, which):
      obs = planners_lib.Observation(frame=frame, goal_rgb=goal_rgb, state=state,
                                     target=target, goal_pos=goal_pos, missed=missed)
      return jax.lax.switch(which, fns, params, obs, key)

    def plan(params, states, *rest):
      return jax.vmap(plan_one, (None, 0, 0, 0, 0, 0, 0, 0, None))(
          params, world.per_world(states), *rest)

    _ACT[key] = (world, jax.jit(plan))
  return _ACT[key][1]


def release(world: world_lib.PokeWorld) -> None:
  """Drops the compiled closed-loop programs of `world` (the physics, every planner's),
  so that their executables can be freed; the next run compiles again (or loads them
  from JAX's persistent compilation cache, where one is set)."""
  _PHYSICS.pop(id(world), None)
  for key in [k for k in _ACT if k[0] == id(world)]:
    del _ACT[key]
  blob.release(world)


def compile_programs(world: world_lib.PokeWorld, names, config, params,
                     tasks: tasks_lib.Task, keys: jax.Array) -> None:
  """Compiles the programs that `run` of planners `names` on this batch (`keys` [B] as
  `run` takes them) calls, by running `begin`, one `act` (one program for every jittable
  planner) and one `advance`, results dropped: a later `run` in this process finds them
  compiled, as long as `release(world)` has not dropped them."""
  fns = physics(world)
  states, first = fns['begin'](tasks)
  b = tasks.target.shape[0]
  action = jnp.zeros((b, 4), jnp.float32)
  jittable = [n for n in names if n in planners_lib.JITTED]
  if jittable:
    keys = jax.vmap(lambda k: jax.random.split(k, config.eval.max_pokes))(keys)
    missed = jnp.zeros((b, config.data.location_grid ** 2), bool)
    action, _, _ = act_fn(world, config)(params, states, first['frame'], first['goal_rgb'],
                                         tasks.target, first['goal_pos'], missed, keys[:, 0],
                                         planner_index(jittable[0]))
  jax.block_until_ready(fns['advance'](states, action, jnp.zeros(b, bool), tasks.target))


def planner_index(name: str) -> jax.Array:
  """`which` for `act_fn` of planner `name`."""
  if name not in planners_lib.JITTED:
    raise ValueError(f'{name!r} is not a jittable planner: choose from '
                     f'{", ".join(planners_lib.JITTED)}')
  return jnp.int32(planners_lib.JITTED.index(name))


def episode_keys(seed: int, num: int) -> jax.Array:
  """The planners' base keys [num] of a batch of `num` episodes run with `seed`."""
  return jax.random.split(jax.random.key(seed), num)


def split(traj: dict, counts) -> list[dict]:
  """`run`'s trajectories of a batch cut into consecutive blocks of `counts` episodes."""
  edges = np.cumsum(counts)[:-1]
  parts = {k: np.split(v, edges) for k, v in traj.items()}
  return [{k: v[i] for k, v in parts.items()} for i in range(len(counts))]


def run(world: world_lib.PokeWorld, name: str, config, params, tasks: tasks_lib.Task,
        seed: int = 0, keys: jax.Array | None = None) -> dict:
  """Runs planner `name` on every task of a batch; returns the trajectories as numpy:
  images [B, max_pokes + 1, H, W, 3] (before each step, then the final image), actions
  [B, max_pokes, 4], executed [B, max_pokes], num_pokes [B], `diverged` [B] (an episode
  whose poke's physics diverged: that poke is undone, not counted as executed, and the
  episode ends), the location bins each step's planner was told to skip (`missed`
  [B, max_pokes, L]; all False unless a model planner runs under `eval.retry_missed`),
  the target's poses at the start (`start_pos`, `start_quat`), the end (`final_*`) and
  the goal (`goal_*`), the goal images and the tasks' poke budgets, and the target's
  positions [B, max_pokes + 1, 3] before each step and at the end. Steps after every
  episode has ended repeat the final image with no poke executed. `seed` draws the
  planners' keys (one per episode and step), unless `keys` [B] gives each episode's base
  key (`episode_keys`), as when several suites run as one batch."""
  max_pokes = config.eval.max_pokes
  fns = physics(world)
  states, first = fns['begin'](tasks)
  target, budget = tasks.target, np.asarray(tasks.budget)
  b = budget.shape[0]
  host = jax.device_get(first)   # The start and goal, for blob and for the result.
  if name == 'blob':
    blob_act = blob.planner(world, config, host, np.asarray(target))
    # Its pokes go to the device as the jitted planners' do (one `advance` program).
    act = lambda t, states, frame, missed: jax.tree_util.tree_map(
        jnp.asarray, blob_act(np.asarray(frame.rgb)) + (np.full(b, -1, np.int32),))
  else:
    fn, which = act_fn(world, config), planner_index(name)
    keys = episode_keys(seed, b) if keys is None else keys
    keys = jax.vmap(lambda k: jax.random.split(k, max_pokes))(keys)
    act = lambda t, states, frame, missed: fn(params, states, frame, first['goal_rgb'],
                                              target, first['goal_pos'], missed, keys[:, t],
                                              which)
  frame, pos, quat = first['frame'], first['pos'], first['quat']
  # Only a model planner under `eval.retry_missed` reads the missed bins: others skip
  # comparing the images at every step.
  retry = planners_lib.uses_model(name) and bool(config.eval.get('retry_missed', False))
  missed = jnp.zeros((b, config.data.location_grid ** 2), bool)
  images, actions, executed, positions, skipped = [], [], [], [], []
  done = np.zeros(b, bool)
  diverged = np.zeros(b, bool)
  for t in range(max_pokes):
    images.append(frame.rgb)
    positions.append(pos)
    skipped.append(missed)
    action, stop, location = act(t, states, frame, missed)
    done = done | np.asarray(stop) | (t >= budget) | diverged
    actions.append(action)
    executed.append(~done)
    if done.all():   # Nothing moves any more.
      break
    states, step = fns['advance'](states, action, jnp.asarray(done), target)
    new = np.asarray(step['diverged'])
    diverged |= new
    executed[-1] = executed[-1] & ~new
    if retry:
      missed = _missed_after(missed, location, frame.rgb, step['frame'].rgb,
                             jnp.asarray(~done))
    frame, pos, quat = step['frame'], step['pos'], step['quat']
  images, actions, pos, quat, positions, skipped = jax.device_get(
      (images, actions, pos, quat, positions, skipped))
  rest = max_pokes - len(images)
  final = np.asarray(jax.device_get(frame.rgb))
  images = np.stack(images + [final] * (rest + 1), 1)
  actions = np.stack(actions + [np.zeros_like(actions[0])] * rest, 1).astype(np.float32)
  executed = np.stack(executed + [np.zeros(b, bool)] * rest, 1)
  positions = np.stack(positions + [pos] * (rest + 1), 1)
  skipped = np.stack(skipped + [np.zeros_like(skipped[0])] * rest, 1)
  return dict(images=images, actions=actions, executed=executed, positions=positions,
              missed=skipped, diverged=diverged,
              num_pokes=executed.sum(1).astype(np.int32), start_pos=host['pos'],
              start_quat=host['quat'], final_pos=pos, final_quat=quat,
              goal_pos=host['goal_pos'], goal_quat=host['goal_quat'],
              goal_rgb=host['goal_rgb'], budget=budget)
