"""Evaluation of planners on task suites: metrics.json, bar charts, filmstrips, videos.

  results = runner.evaluate(config, params, out_dir)      # every eval.suites x eval.planners
  print(figures.table(results, metrics.METRICS))

Each suite's tasks come from `tasks.make_suite` with `eval.seed`, so every planner (and
every checkpoint) is scored on the same tasks. Planners that need a model get `params`.
"""

from __future__ import annotations

import json
import pathlib
from typing import Sequence

import ml_collections
import numpy as np

from poke_jax import viz
from poke_jax.evaluation import figures
from poke_jax.evaluation import metrics as metrics_lib
from poke_jax.planning import episodes
from poke_jax.planning import planners as planners_lib
from poke_jax.planning import tasks as tasks_lib
from poke_jax.sim import world as world_lib

_WORLDS: dict = {}


def suite_world(config, suite: str) -> world_lib.PokeWorld:
  """The compiled world of a suite (pool `eval.pool` of its objects), shared per process."""
  sim = tasks_lib.suite_sim_config(config.sim, suite)
  key = (sim.to_json(), config.render.to_json(), config.eval.pool)
  if key not in _WORLDS:
    _WORLDS[key] = world_lib.PokeWorld(sim, config.render, config.eval.pool)
  return _WORLDS[key]


def with_eval_section(trained: ml_collections.ConfigDict,
                      requested: ml_collections.ConfigDict) -> ml_collections.ConfigDict:
  """A trained run's config with the `eval` section of `requested` (the command line's)."""
  config = ml_collections.ConfigDict(trained.to_dict())
  config.eval = ml_collections.ConfigDict(requested.eval.to_dict())
  return config


def suite_tasks(config, suite: str, num: int) -> tuple[world_lib.PokeWorld, tasks_lib.Task]:
  world = suite_world(config, suite)
  max_poke = float(config.sim.poke_length[1])
  return world, tasks_lib.make_suite(world, suite, num, config.eval.seed, max_poke)


def names(values) -> tuple[str, ...]:
  """Names from a tuple or comma-separated strings (as `--config.eval.planners=a,b` gives)."""
  values = (values,) if isinstance(values, str) else values
  return tuple(n.strip() for v in values for n in str(v).split(',') if n.strip())


def validate(config, suites: Sequence[str], planners: Sequence[str]) -> None:
  for s in suites:
    tasks_lib.suite_sim_config(config.sim, s)   # Raises on unknown suites.
  for p in planners:
    if p not in planners_lib.PLANNERS:
      raise ValueError(f'unknown planner {p!r}: choose from {", ".join(planners_lib.PLANNERS)}')
  if config.eval.max_pokes <= 0:
    raise ValueError(f'eval.max_pokes={config.eval.max_pokes} must be positive')


def evaluate(config: ml_collections.ConfigDict, params, out_dir: str | pathlib.Path | None,
             suites: Sequence[str] | None = None, planners: Sequence[str] | None = None,
             num_episodes: int | None = None, verbose: bool = True) -> dict:
  """Runs planners on suites; writes OUT_DIR/metrics.json and pictures unless None.

  Returns {suite: {planner: {metric: {mean, ci95}, num_episodes}}}.
  """
  ev = config.eval
  suites = names(ev.suites if suites is None else suites)
  planners = names(ev.planners if planners is None else planners)
  num = ev.num_episodes if num_episodes is None else num_episodes
  validate(config, suites, planners)
  if out_dir is not None:
    out_dir = pathlib.Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
  results, trajectories = {}, {}
  for suite in suites:
    world, tasks = suite_tasks(config, suite, num)
    long_axis = tasks_lib.elongation(world)[np.asarray(tasks.target)] > 1.5
    results[suite] = {}
    for planner in planners:
      traj = episodes.run(world, planner, config, params, tasks, seed=ev.seed)
      per_episode = metrics_lib.episode_metrics(traj, long_axis, ev.success_distance)
      results[suite][planner] = metrics_lib.summarize(per_episode)
      trajectories[suite, planner] = (world, traj)
      if verbose:
        r = results[suite][planner]
        print(f'{suite:<12} {planner:<15} relative location error '
              f'{r["relative_location_error"]["mean"]:.3f} +- '
              f'{r["relative_location_error"]["ci95"]:.3f}, pose error '
              f'{r["pose_error_deg"]["mean"]:.1f} deg, pokes {r["num_pokes"]["mean"]:.1f}, '
              f'success {r["success_rate"]["mean"]:.2f}', flush=True)
  if out_dir is not None:
    write_outputs(out_dir, results, trajectories, ev.filmstrips)
  return results


def write_outputs(out_dir: pathlib.Path, results: dict, trajectories: dict,
                  num_films: int) -> None:
  """metrics.json, Figure-5-style bar charts, and filmstrips and videos of a few episodes."""
  (out_dir / 'metrics.json').write_text(json.dumps(results, indent=2))
  viz.write_png(out_dir / 'relative_location_error.png', figures.bar_chart(
      results, 'relative_location_error', 'relative location error (lower is better)'))
  viz.write_png(out_dir / 'pose_error.png', figures.bar_chart(
      results, 'pose_error_deg', 'pose error, degrees (lower is better)'))
  films = out_dir / 'episodes'
  films.mkdir(exist_ok=True)
  for (suite, planner), (world, traj) in trajectories.items():
    project = lambda p, r=world.renderer: np.asarray(r.project(p))
    for i in range(min(num_films, len(traj['num_pokes']))):
      name = f'{suite}_{planner}_{i}'
      viz.write_png(films / f'{name}.png', figures.filmstrip(traj, i, project))
      figures.write_video(films / f'{name}.mp4', traj, i, project)
