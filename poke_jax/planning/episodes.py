"""Closed-loop episodes: render -> plan -> poke -> simulate, for a batch of tasks at once.

`episodes_fn(world, planners, max_pokes)` returns one pure function of
(params, tasks, keys, which) for a batch of tasks: the initial and goal scenes are
simulated, then `lax.scan` runs up to `max_pokes` steps over the whole batch, each
rendering every world, planning for each (vmapped) and poking the worlds whose episode
goes on (a stopped episode keeps its state). Once every episode of the batch has stopped,
by its planner or its task's poke budget, the remaining steps skip the physics
(`lax.cond`), so that batches that stop early, or single-poke suites, cost what they use.
`which` picks the planner with `lax.switch`; it is not batched, so only that planner
runs, and one compiled program serves every jittable planner (the physics, which
dominates compile time, is compiled once). `batched_episodes` jits it: every episode of
a suite in one call, with no Python loop per poke or per episode.
"""

from __future__ import annotations

from typing import Sequence

import jax
import jax.numpy as jnp

from poke_jax.planning import blob
from poke_jax.planning import planners as planners_lib
from poke_jax.planning import tasks as tasks_lib
from poke_jax.sim import world as world_lib


def episodes_fn(world: world_lib.PokeWorld, planners: Sequence[planners_lib.Planner],
                max_pokes: int):
  """The episodes of a batch of tasks as a pure function (params, tasks, keys, which) ->
  trajectory dict, `which` the index of the planner in `planners` and keys [B]: images
  [B, max_pokes + 1, H, W, 3] (before each step, then the final image), actions
  [B, max_pokes, 4], executed [B, max_pokes], num_pokes [B], target poses at the start,
  the end and the goal, the goal images and the tasks' poke budgets. An episode ends when its planner stops or
  after its task's `budget` pokes (at most `max_pokes`)."""
  planners = tuple(planners)
  target_pose = lambda state, target: tuple(x[target] for x in world.object_pose(state))

  def plan(params, state, goal_rgb, target, goal_pos, key, which):
    frame = world.render(state)
    obs = planners_lib.Observation(frame=frame, goal_rgb=goal_rgb, state=state,
                                   target=target, goal_pos=goal_pos)
    action, stop = jax.lax.switch(which, planners, params, obs, key)
    return frame.rgb, action, stop

  def run(params, tasks: tasks_lib.Task, keys: jax.Array, which: jax.Array):
    states, goal_rgb, goal_pos, goal_quat = jax.vmap(
        lambda t: tasks_lib.start_and_goal(world, t))(tasks)
    pos0, quat0 = jax.vmap(target_pose)(states, tasks.target)
    step_keys = jnp.swapaxes(jax.vmap(lambda k: jax.random.split(k, max_pokes))(keys), 0, 1)

    def step(carry, inputs):
      states, done = carry
      k, t = inputs
      rgb, action, stop = jax.vmap(plan, (None, 0, 0, 0, 0, 0, None))(
          params, states, goal_rgb, tasks.target, goal_pos, k, which)
      stop = stop | done | (t >= tasks.budget)

      def poke(states):
        return world.select(stop, states, jax.vmap(world.poke)(states, action))

      states = jax.lax.cond(jnp.all(stop), lambda s: s, poke, states)
      return (states, stop), (rgb, action, ~stop)

    (states, _), (images, actions, executed) = jax.lax.scan(
        step, (states, jnp.zeros(keys.shape[0], bool)), (step_keys, jnp.arange(max_pokes)))
    pos, quat = jax.vmap(target_pose)(states, tasks.target)
    final = jax.vmap(world.render)(states).rgb
    images = jnp.concatenate([jnp.swapaxes(images, 0, 1), final[:, None]], 1)
    executed = jnp.swapaxes(executed, 0, 1)
    return dict(images=images, actions=jnp.swapaxes(actions, 0, 1), executed=executed,
                num_pokes=jnp.sum(executed.astype(jnp.int32), 1), start_pos=pos0,
                start_quat=quat0, final_pos=pos, final_quat=quat, goal_pos=goal_pos,
                goal_quat=goal_quat, goal_rgb=goal_rgb, budget=tasks.budget)

  return run


_COMPILED: dict = {}


def batched_episodes(world: world_lib.PokeWorld, config):
  """The jitted `episodes_fn` of every jittable planner (`planners.JITTED`; pass
  `planner_index(name)` as `which`), cached per world and the config's planning fields
  (`planners.planning_key`), so that each (world, batch size) compiles once per process,
  whichever planners run and whatever the weights were trained with."""
  key = (id(world), planners_lib.planning_key(config))
  if key not in _COMPILED:
    fns = [planners_lib.make_planner(n, world, config) for n in planners_lib.JITTED]
    _COMPILED[key] = (world, jax.jit(episodes_fn(world, fns, config.eval.max_pokes)))
  return _COMPILED[key][1]


def release(world: world_lib.PokeWorld) -> None:
  """Drops the compiled closed-loop programs of `world` (every planner's, the blob
  baseline's), so that their executables can be freed; the next run compiles again (or
  loads them from JAX's persistent compilation cache, where one is set)."""
  for key in [k for k in _COMPILED if k[0] == id(world)]:
    del _COMPILED[key]
  blob.release(world)


def planner_index(name: str) -> jax.Array:
  """`which` for `batched_episodes` of planner `name`."""
  if name not in planners_lib.JITTED:
    raise ValueError(f'{name!r} is not a jittable planner: choose from '
                     f'{", ".join(planners_lib.JITTED)}')
  return jnp.int32(planners_lib.JITTED.index(name))


def run(world: world_lib.PokeWorld, name: str, config, params, tasks: tasks_lib.Task,
        seed: int = 0) -> dict:
  """Runs planner `name` on every task of a batch; returns the trajectories as numpy."""
  if name == 'blob':
    return blob.run(world, config, tasks)
  keys = jax.random.split(jax.random.key(seed), tasks.target.shape[0])
  fn = batched_episodes(world, config)
  return jax.device_get(fn(params, tasks, keys, planner_index(name)))
