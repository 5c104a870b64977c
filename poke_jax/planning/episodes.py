"""Closed-loop episodes: render -> plan -> poke -> simulate, for a batch of tasks at once.

`episode_fn(world, planners, max_pokes)` returns one pure function of
(params, task, key, which): the initial and goal scenes are simulated, then `lax.scan`
runs `max_pokes` steps with a done mask (a stopped episode keeps its state; under `vmap`
the poke is still computed, and discarded). `which` picks the planner with `lax.switch`;
it is not batched, so only that planner runs, and one compiled program serves every
jittable planner (the physics, which dominates compile time, is compiled once).
`jax.jit(jax.vmap(...))` of it, as `batched_episodes` builds, runs every episode of a
suite in one call, with no Python loop per poke or per episode.
"""

from __future__ import annotations

from typing import Sequence

import jax
import jax.numpy as jnp

from poke_jax.planning import planners as planners_lib
from poke_jax.planning import tasks as tasks_lib
from poke_jax.sim import world as world_lib


def start_and_goal(world: world_lib.PokeWorld, task: tasks_lib.Task):
  """Simulated initial state, goal image and the target's settled goal pose (both scenes
  settle in one vmapped `place`, so that the program holds one copy of it)."""
  both = jax.vmap(world.place)(jnp.stack([task.mask, task.mask]),
                               jnp.stack([task.xy, task.goal_xy]),
                               jnp.stack([task.yaw, task.goal_yaw]))
  start, goal = (jax.tree_util.tree_map(lambda x, i=i: x[i], both) for i in range(2))
  pos, quat = world.object_pose(goal)
  return start, world.render(goal).rgb, pos[task.target], quat[task.target]


def episode_fn(world: world_lib.PokeWorld, planners: Sequence[planners_lib.Planner],
               max_pokes: int):
  """The episode of one task as a pure function (params, task, key, which) -> trajectory
  dict, `which` the index of the planner in `planners`: images [max_pokes + 1, H, W, 3]
  (before each step, then the final image), actions [max_pokes, 4], executed
  [max_pokes], num_pokes, target poses at the start, the end and the goal, and the goal
  image."""
  planners = tuple(planners)

  def episode(params, task: tasks_lib.Task, key: jax.Array, which: jax.Array):
    state, goal_rgb, goal_pos, goal_quat = start_and_goal(world, task)
    pos0, quat0 = (x[task.target] for x in world.object_pose(state))

    def step(carry, k):
      state, done = carry
      frame = world.render(state)
      obs = planners_lib.Observation(frame=frame, goal_rgb=goal_rgb, state=state,
                                     target=task.target, goal_pos=goal_pos)
      action, stop = jax.lax.switch(which, planners, params, obs, k)
      stop = stop | done
      poked = world.poke(state, action)
      state = jax.tree_util.tree_map(lambda old, new: jnp.where(stop, old, new), state, poked)
      return (state, stop), (frame.rgb, action, ~stop)

    (state, _), (images, actions, executed) = jax.lax.scan(
        step, (state, jnp.bool_(False)), jax.random.split(key, max_pokes))
    pos, quat = (x[task.target] for x in world.object_pose(state))
    final = world.render(state).rgb
    return dict(images=jnp.concatenate([images, final[None]]), actions=actions,
                executed=executed, num_pokes=jnp.sum(executed.astype(jnp.int32)),
                start_pos=pos0, start_quat=quat0, final_pos=pos, final_quat=quat,
                goal_pos=goal_pos, goal_quat=goal_quat, goal_rgb=goal_rgb)

  return episode


_COMPILED: dict = {}


def batched_episodes(world: world_lib.PokeWorld, config):
  """jit(vmap(episode)) of every jittable planner (`planners.JITTED`; pass
  `planner_index(name)` as `which`), cached per world and config, so that each
  (world, batch size) compiles once per process, whichever planners run."""
  key = (id(world), config.to_json())
  if key not in _COMPILED:
    fns = [planners_lib.make_planner(n, world, config) for n in planners_lib.JITTED]
    fn = episode_fn(world, fns, config.eval.max_pokes)
    _COMPILED[key] = (world, jax.jit(jax.vmap(fn, in_axes=(None, 0, 0, None))))
  return _COMPILED[key][1]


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
    from poke_jax.planning import blob  # pylint: disable=g-import-not-at-top
    return blob.run(world, config, tasks)
  keys = jax.random.split(jax.random.key(seed), tasks.target.shape[0])
  fn = batched_episodes(world, config)
  return jax.device_get(fn(params, tasks, keys, planner_index(name)))
