"""The world a config selects (`sim.world`): the arena with its finger, or the 2-D plane.

  world = worlds.make(config.sim, config.render, pool=0, impl='jax')

Everything above `sim/` (data collection, planning, evaluation, the entry points) builds
its worlds here, so a config alone decides which world the whole pipeline runs in.
"""

from __future__ import annotations

import ml_collections

from poke_jax.sim import plane
from poke_jax.sim import scene
from poke_jax.sim import world as world_lib

WORLDS = {'arena': world_lib.PokeWorld, 'plane': plane.PlaneWorld}
# The physics backends of data collection each world runs on ('mujoco': the C engine).
BACKENDS = {'arena': ('mjx', 'mujoco'), 'plane': ('mjx',)}


def make(sim: ml_collections.ConfigDict, render: ml_collections.ConfigDict, pool: int = 0,
         impl: str = 'jax') -> world_lib.PokeWorld:
  """The compiled world of `sim.world` holding object pool `pool` (see `PokeWorld`)."""
  return WORLDS[scene.world_kind(sim)](sim, render, pool, impl)
