"""Closed-loop episodes: render -> plan -> poke -> simulate, for a batch of tasks at once.

`episode_fn(world, planner, max_pokes)` returns one pure function of (params, task, key):
the initial and goal scenes are simulated, then `lax.scan` runs `max_pokes` steps with a
done mask (a stopped episode keeps its state; under `vmap` the poke is still computed,
and discarded). `jax.jit(jax.vmap(...))` of it, as `batched_episodes` builds, runs every
episode of a suite in one call, with no Python loop per poke or per episode.
"""

from __future__ import annotations

import jax
import jax.numpy as jnp

from poke_jax.planning import planners as planners_lib
from poke_jax.planning import tasks as tasks_lib
from poke_jax.sim import world as world_lib


def start_and_goal(world: world_lib.PokeWorld, task: tasks_lib.Task):
  """Simulated initial state, goal image and the target's settled goal pose."""
  start = world.place(task.mask, task.xy, task.yaw)
  goal = world.place(task.mask, task.goal_xy, task.goal_yaw)
  pos, quat = world.object_pose(goal)
  return start, world.render(goal).rgb, pos[task.target], quat[task.target]


def episode_fn(world: world_lib.PokeWorld, planner: planners_lib.Planner, max_pokes: int):
  """The episode of one task as a pure function (params, task, key) -> trajectory dict:
  images [max_pokes + 1, H, W, 3] (before each step, then the final image), actions
  [max_pokes, 4], executed [max_pokes], num_pokes, target poses at the start, the end and
  the goal, and the goal image."""

  def episode(params, task: tasks_lib.Task, key: jax.Array):
    state, goal_rgb, goal_pos, goal_quat = start_and_goal(world, task)
    pos0, quat0 = (x[task.target] for x in world.object_pose(state))

    def step(carry, k):
      state, done = carry
      frame = world.render(state)
      obs = planners_lib.Observation(frame=frame, goal_rgb=goal_rgb, state=state,
                                     target=task.target, goal_pos=goal_pos)
      action, stop = planner(params, obs, k)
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


def batched_episodes(world: world_lib.PokeWorld, name: str, config):
  """jit(vmap(episode)) of planner `name`, cached per world, planner and config, so that
  each (world, planner, batch size) compiles once per process."""
  key = (id(world), name, config.to_json())
  if key not in _COMPILED:
    planner = planners_lib.make_planner(name, world, config)
    fn = episode_fn(world, planner, config.eval.max_pokes)
    _COMPILED[key] = (world, jax.jit(jax.vmap(fn, in_axes=(None, 0, 0))))
  return _COMPILED[key][1]


def run(world: world_lib.PokeWorld, name: str, config, params, tasks: tasks_lib.Task,
        seed: int = 0) -> dict:
  """Runs planner `name` on every task of a batch; returns the trajectories as numpy."""
  keys = jax.random.split(jax.random.key(seed), tasks.target.shape[0])
  if name == 'blob':
    from poke_jax.planning import blob  # pylint: disable=g-import-not-at-top
    return blob.run(world, config, tasks)
  fn = batched_episodes(world, name, config)
  return jax.device_get(fn(params, tasks, keys))
