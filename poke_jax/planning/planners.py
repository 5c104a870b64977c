"""Planners: from the current observation and the goal, the next poke (and whether to stop).

Every jittable planner is a pure function
`planner(params, obs, key) -> (action, stop, location)`, with `action` a poke
[x, y, theta, length], `location` the location bin it was decoded from (-1 for planners
that pick no bin) and `params` the model's parameters (unused by `random` and `oracle`),
so that one compiled episode serves any checkpoint:
  greedy:         the paper's: the inverse model's decoded poke; stops on 'no poke' (its
                  probability at least `eval.stop_probability`, default 1/2).
                  With `eval.symmetry` (a group of the arena's symmetries, default
                  'none') it decodes the mean of the inverse model's distributions over
                  the pair's moved views (`PokeModel.decode`'s `views`). With
                  `eval.retry_missed` (off by default) it decodes the most likely location
                  among those not in `obs.missed`: in a deterministic simulator a poke
                  that leaves the image unchanged would otherwise be decoded again from
                  the same pair, and repeated until the budget ends.
  forward_search: candidate pokes sampled from the inverse model's distributions plus
                  uniform ones, scored by the forward model (L1 between predicted features
                  and the goal image's); stops when the inverse model, decoded
                  greedily, says 'no poke'. Its sampled locations skip `obs.missed`
                  under `eval.retry_missed`. (Stopping when no candidate is predicted
                  closer than standing still stopped after 0.4 pokes on `near`: the
                  forward model's error exceeds a near goal's feature distance.)
  random:         a random poke on the object (a floor); never stops.
  oracle:         a push computed from the ground-truth poses (a ceiling); stops within
                  `eval.oracle_stop` of the goal. In a world poked by forces (the plane),
                  a poke at the centre of mass along the goal direction.
The blob baseline is host-side, in `poke_jax.planning.blob`.
"""

from __future__ import annotations

import json
from typing import Callable

import jax
import jax.numpy as jnp
import ml_collections
from flax import struct

from poke_jax.data import labels
from poke_jax.data import symmetry
from poke_jax.models import losses
from poke_jax.models import networks
from poke_jax.models import poke_model
from poke_jax.sim import actions
from poke_jax.sim import geometry
from poke_jax.sim import render as render_lib
from poke_jax.sim import rotations
from poke_jax.sim import world as world_lib

JITTED = ('greedy', 'forward_search', 'random', 'oracle')
PLANNERS = JITTED + ('blob',)
MODEL_PLANNERS = ('greedy', 'forward_search')

Planner = Callable[..., tuple[jax.Array, jax.Array]]


@struct.dataclass
class Observation:
  """What a planner may look at (the ground-truth fields are for `random` and `oracle`)."""
  frame: render_lib.Frame   # Current image with depth and ids.
  goal_rgb: jax.Array       # [H, W, 3] uint8.
  state: world_lib.State
  target: jax.Array         # [] slot of the object to move.
  goal_pos: jax.Array       # [3] settled goal position of the target.
  # [L] bool: location bins poked since the image last changed, by pokes that left it
  # unchanged (`missed_after`); all False where `eval.retry_missed` is off.
  missed: jax.Array


def missed_after(missed: jax.Array, location: jax.Array, before: jax.Array,
                 after: jax.Array, executed: jax.Array) -> jax.Array:
  """`Observation.missed` [B, L] after a step: the executed poke's location bin [B]
  (-1: none) added where the image [B, H, W, 3] stayed the same (no pixel moved by more
  than 2 of 255, the renderer's own noise), all cleared where it changed."""
  diff = jnp.abs(before.astype(jnp.int16) - after.astype(jnp.int16))
  changed = jnp.max(diff.reshape(diff.shape[0], -1), -1) > 2
  hit = (jnp.arange(missed.shape[-1]) == location[:, None]) & executed[:, None]
  return jnp.where(changed[:, None], False, missed | hit)


def bins_to_action(world: world_lib.PokeWorld, bins: labels.Bins, frame: render_lib.Frame,
                   location, angle, length) -> jax.Array:
  """The poke [4] of decoded bins: p where the location bin's centre pixel ray meets the
  scene (the table plane if it meets nothing), theta and length at their bins' centres."""
  r = world.renderer
  pixel = labels.location_centre(bins, location, r.height, r.width)
  p = r.unproject(pixel, frame.distance)
  theta = labels.angle_centre(bins, angle)
  size = labels.length_centre(bins, jnp.minimum(length, bins.no_poke - 1))
  return jnp.concatenate([p[:2], jnp.stack([theta, size])])


def push_toward(xy: jax.Array, goal_xy: jax.Array, radius: jax.Array, contact: jax.Array,
                poke_length: tuple[float, float], gain: float = 0.8,
                clearance: float = 0.02, decel: jax.Array | float = jnp.inf,
                push_time: float = 1.0, *,
                finger_radius: float) -> tuple[jax.Array, jax.Array]:
  """A poke that pushes an object at `xy` straight towards `goal_xy`, and whether even the
  shortest poke would overshoot by more than the object is now off.

  The finger comes down `clearance` behind the object's bounding `radius`, meets it at
  `contact` (footprint reach along the push) plus `finger_radius`, and pushes it
  so far that, with the slide-on after the finger stops (speed v = stroke / `push_time`,
  slowing at `decel`: v^2 / (2 decel)), the object travels `gain` of the distance: short
  of the goal, as a repeated push corrects an undershoot better than an overshoot. The
  stroke is kept within `poke_length` (a longer one stops early; a shorter one starts
  further back, its slide-on that of the shortest stroke).
  """
  lo, hi = poke_length
  delta = goal_xy - xy
  dist = jnp.linalg.norm(delta)
  u = delta / jnp.maximum(dist, 1e-9)
  start = xy - (radius + clearance) * u
  reach = radius + clearance - contact - finger_radius     # Stroke before the finger touches.
  travel = gain * dist
  k = 1.0 / (2.0 * decel * push_time ** 2)                  # Slide-on per squared stroke.
  # The stroke y with (y - reach) + k y^2 = travel (the stable root of the quadratic).
  c = travel + reach
  stroke = 2.0 * c / (1.0 + jnp.sqrt(jnp.maximum(1.0 + 4.0 * k * c, 0.0)))
  length = jnp.clip(stroke, lo, hi)
  push = jnp.maximum(travel - k * lo ** 2, 0.0)             # Contact travel of the shortest.
  end_short = start + (reach + push) * u
  p = jnp.where(stroke < lo, end_short - 0.5 * length * u, start + 0.5 * length * u)
  action = jnp.concatenate([p, jnp.stack([jnp.arctan2(u[1], u[0]), length])])
  return action, k * lo ** 2 > 2.0 * dist


def push_at_centre(xy: jax.Array, goal_xy: jax.Array, poke_length: tuple[float, float],
                   gain: float = 0.8) -> tuple[jax.Array, jax.Array]:
  """`push_toward` for worlds poked by a force at a point (`PokeWorld.POKE == 'force'`):
  a poke at the object's centre towards `goal_xy` whose length, which is how far such a
  poke moves it, is `gain` of the distance within `poke_length`; and whether even the
  shortest poke would overshoot by more than the object is now off."""
  lo, hi = poke_length
  delta = goal_xy - xy
  dist = jnp.linalg.norm(delta)
  theta = jnp.arctan2(delta[1], delta[0])
  length = jnp.clip(gain * dist, lo, hi)
  return jnp.concatenate([xy, jnp.stack([theta, length])]), lo > 2.0 * dist


def aimed_push(world: world_lib.PokeWorld, xy, goal_xy, radius, contact, poke_length):
  """A poke that sends the object at `xy` towards `goal_xy` in `world`, by its kind of
  poke: `push_toward` for the finger, `push_at_centre` for a force at a point."""
  if world.POKE == 'force':
    return push_at_centre(xy, goal_xy, poke_length)
  return push_toward(xy, goal_xy, radius, contact, poke_length,
                     finger_radius=world.finger_radius)


def oracle_push(world: world_lib.PokeWorld, config: ml_collections.ConfigDict):
  """The `oracle` planner's poke, from ground truth: `push(target, xy, yaw, goal_xy) ->
  (action [4], overshoots)` pushes slot `target`, at `xy` with heading `yaw`, through its
  centre of mass towards `goal_xy` (`push_toward`, or `push_at_centre` in a world poked by
  forces), the finger coming down a clearance behind where it first touches the object
  (not behind the bounding radius, which for a long object turned across the push leaves
  a full stroke short)."""
  lo, hi = (float(v) for v in config.sim.poke_length)
  gain = config.eval.oracle_gain
  if world.POKE == 'force':
    return lambda target, xy, yaw, goal: push_at_centre(xy, goal, (lo, hi), gain)
  finger = world.finger_radius
  outline = jnp.asarray(geometry.footprint_outline(world), jnp.float32)
  decel = jnp.asarray(geometry.slide_on_decel(world), jnp.float32)
  push_time = config.sim.push_steps * float(world.mj_model.opt.timestep)

  def push(target, xy, yaw, goal):
    u = (goal - xy) / jnp.maximum(jnp.linalg.norm(goal - xy), 1e-9)
    contact = geometry.first_touch(outline[target], yaw, u, finger) - finger
    return push_toward(xy, goal, contact + finger, contact, (lo, hi), gain,
                       decel=decel[target], push_time=push_time, finger_radius=finger)

  return push


def make_planner(name: str, world: world_lib.PokeWorld,
                 config: ml_collections.ConfigDict) -> Planner:
  """The jittable planner `name` (one of `JITTED`) for `world`."""
  if name not in JITTED:
    raise ValueError(f'unknown planner {name!r}: choose from {", ".join(PLANNERS)}')
  model = networks.make_model(config)
  bins = labels.Bins.from_config(config)
  apply = lambda params, method, *args: model.apply({'params': params}, *args, method=method)

  views = symmetry.check(config.eval.get('symmetry', 'none'), config, 'eval.symmetry')
  retry = bool(config.eval.get('retry_missed', False))
  allowed = lambda obs: ~obs.missed[None] if retry else None
  none = jnp.int32(-1)
  stop_at = float(config.eval.get('stop_probability', 0.5))
  push = oracle_push(world, config)

  def greedy(params, obs, key):
    del key
    (loc, ang, length), _ = model.apply({'params': params}, obs.frame.rgb[None],
                                        obs.goal_rgb[None], views=views,
                                        allowed=allowed(obs), stop_probability=stop_at,
                                        method=poke_model.PokeModel.decode)
    action = bins_to_action(world, bins, obs.frame, loc[0], ang[0], length[0])
    return action, length[0] == bins.no_poke, loc[0].astype(jnp.int32)

  def forward_search(params, obs, key):
    fs = config.eval.forward_search
    k_model, k_uniform = jax.random.split(key)
    x = apply(params, poke_model.PokeModel.encode,
              jnp.stack([obs.frame.rgb, obs.goal_rgb]))
    x_t, x_goal = x[:1], x[1:]
    h = apply(params, poke_model.PokeModel.inverse_hidden, x_t, x_goal, obs.frame.rgb[None],
              obs.goal_rgb[None])
    n, temp = fs.num_samples, fs.temperature
    k1, k2, k3 = jax.random.split(k_model, 3)
    loc_logits = apply(params, poke_model.PokeModel.location_logits, h)
    sample_logits = loc_logits[0] / temp
    if retry:
      sample_logits = jnp.where(obs.missed & ~jnp.all(obs.missed), -jnp.inf, sample_logits)
    loc = jax.random.categorical(k1, sample_logits, shape=(n,))
    # One h (one row) for the n candidate locations: the heads read it without repeating it.
    features = apply(params, poke_model.PokeModel.location_features, h, loc)
    ang = jax.random.categorical(k2, apply(params, poke_model.PokeModel.angle_logits,
                                           h, loc, features) / temp)
    len_logits = apply(params, poke_model.PokeModel.length_logits, h, loc, ang, features)
    executable = jnp.arange(bins.no_poke + 1) < bins.no_poke
    length = jax.random.categorical(k3, jnp.where(executable, len_logits / temp, -jnp.inf))
    u1, u2, u3 = jax.random.split(k_uniform, 3)
    m = fs.num_uniform
    loc = jnp.concatenate([loc, jax.random.randint(u1, (m,), 0, bins.location_grid ** 2)])
    ang = jnp.concatenate([ang, jax.random.randint(u2, (m,), 0, bins.angle_bins)])
    length = jnp.concatenate([length, jax.random.randint(u3, (m,), 0, bins.length_bins)])
    candidates = jax.vmap(lambda l, a, s: bins_to_action(world, bins, obs.frame, l, a, s))(
        loc, ang, length)
    u = losses.normalize_poke(candidates, model.spec)
    predicted = apply(params, poke_model.PokeModel.forward, jnp.repeat(x_t, n + m, 0), u)
    cost = jnp.mean(jnp.abs(predicted - x_goal), -1)
    best = jnp.argmin(cost)
    # The inverse model's own verdict, decoded greedily, decides 'no poke' as in greedy.
    top_loc = jnp.argmax(loc_logits, -1)
    top_features = apply(params, poke_model.PokeModel.location_features, h, top_loc)
    top_ang = jnp.argmax(apply(params, poke_model.PokeModel.angle_logits, h, top_loc,
                               top_features), -1)
    top_len = poke_model.most_likely_length(apply(
        params, poke_model.PokeModel.length_logits, h, top_loc, top_ang, top_features), stop_at)
    return candidates[best], top_len[0] == bins.no_poke, loc[best].astype(jnp.int32)

  def random(params, obs, key):
    del params
    return (actions.random_object_poke(world, obs.state, key, obs.target), jnp.bool_(False),
            none)

  def oracle(params, obs, key):
    del params, key
    pos, quat = world.object_pose(obs.state)
    xy, goal = pos[obs.target, :2], obs.goal_pos[:2]
    action, overshoots = push(obs.target, xy, rotations.yaw_from_quat(quat[obs.target]), goal)
    return action, (jnp.linalg.norm(goal - xy) < config.eval.oracle_stop) | overshoots, none

  return dict(greedy=greedy, forward_search=forward_search, random=random,
              oracle=oracle)[name]


# Config fields that do not change what the planners compute from (params, observation):
# how the parameters were trained and how an evaluation is run and scored.
_NOT_PLANNING = dict(model=('fwd_weight', 'dropout'),
                     eval=('suites', 'planners', 'num_episodes', 'pools', 'seed',
                           'success_distance', 'blob_stop', 'filmstrips', 'after_training',
                           'mjx_impl'))


def planning_key(config: ml_collections.ConfigDict) -> str:
  """The parts of `config` that the jittable planners depend on, as canonical JSON: one
  compiled episode program serves every config with the same key."""
  keep = {name: config[name].to_dict() for name in ('sim', 'render', 'data', 'model', 'eval')}
  for section, fields in _NOT_PLANNING.items():
    for field in fields:
      keep[section].pop(field, None)
  data = keep.pop('data')
  keep['bins'] = [data[k] for k in ('location_grid', 'angle_bins', 'length_bins')]
  return json.dumps(keep, sort_keys=True, default=list)


def uses_model(name: str) -> bool:
  return name in MODEL_PLANNERS


def dummy_params(config) -> dict:
  """Parameters of an untrained model (for planners that ignore them, and for tests)."""
  return networks.init_params(networks.make_model(config), jax.random.PRNGKey(0))

