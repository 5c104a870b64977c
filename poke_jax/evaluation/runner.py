"""Evaluation of planners on task suites: metrics.json, bar charts, filmstrips, videos.

  results = runner.evaluate(config, params, out_dir)      # every eval.suites x eval.planners
  print(figures.table(results, metrics.METRICS))
  results = runner.evaluate_models(config, {'joint': p1, 'inverse': p2}, out_dir)

`evaluate_models` scores several parameter sets (seeds, checkpoints, models of one
architecture) in one process: the planners that use a model run once per set, labelled
`greedy@joint`, on the very same tasks and compiled programs; the others run once.

Each suite's tasks come from `tasks.make_suite` with `eval.seed`, spread over the object
pools `eval.pools` (by default all of the suite's objects), so every planner (and every
checkpoint) is scored on the same tasks. Planners that need a model get `params`.

On an accelerator (`eval.batch_suites`, 'auto'), in each object pool's world, the
suites of one poke budget (`near` and `far`; `single` and `poked`) run as one batch of
episodes, each suite's episodes with the planners' keys they have alone: every physics
step is then one program call for all of them, which on a GPU, where a step costs about
the same for 16 episodes as for 1,000, halves the calls. On a CPU each suite runs alone:
there a batch costs its size, and a merged one runs as long as its longest suite. MJX's
float rounding depends on a batch's size, and contact amplifies it, so a suite's episodes
depend on which suites of its budget are evaluated with it, and on the setting (not on
the models, checkpoints or other planners beside it: `evaluate` of one run and
`evaluate_models` of several give that run the same episodes).
"""

from __future__ import annotations

from concurrent import futures
import json
import os
import pathlib
import time
from typing import Sequence

import jax
import jax.numpy as jnp
import ml_collections
import numpy as np

from poke_jax import viz
from poke_jax.data import symmetry
from poke_jax.evaluation import figures
from poke_jax.evaluation import metrics as metrics_lib
from poke_jax.planning import episodes
from poke_jax.planning import planners as planners_lib
from poke_jax.planning import tasks as tasks_lib
from poke_jax.sim import geometry
from poke_jax.sim import mjx_impl
from poke_jax.sim import scene
from poke_jax.sim import world as world_lib
from poke_jax.sim import worlds

_WORLDS: dict = {}


def suite_world(config, suite: str, pool: int = 0) -> world_lib.PokeWorld:
  """The compiled world of object pool `pool` of a suite's objects, shared per process."""
  sim = tasks_lib.suite_sim_config(config.sim, suite)
  impl = mjx_impl.resolve_impl(config.eval.get('mjx_impl', 'jax'))
  key = (sim.to_json(), config.render.to_json(), pool, impl)
  if key not in _WORLDS:
    _WORLDS[key] = worlds.make(sim, config.render, pool, impl)
  return _WORLDS[key]


def suite_pools(config, suite: str) -> tuple[int, ...]:
  """The object pools a suite's tasks are spread over: `eval.pools` ('all', or pool
  numbers) among the pools of the suite's objects; pool 0 where none of those exists
  (the held-out objects of `novel` fill one pool)."""
  available = world_lib.num_pools(tasks_lib.suite_sim_config(config.sim, suite))
  requested = config.eval.pools
  if isinstance(requested, str) and requested.strip() == 'all':
    return tuple(range(available))
  try:
    pools = tuple(int(p) for p in names(requested))
  except ValueError:
    raise ValueError(f"eval.pools={requested!r}: give 'all' or pool numbers") from None
  if not pools or min(pools) < 0:
    raise ValueError(f"eval.pools={requested!r}: give 'all' or pool numbers")
  return tuple(p for p in pools if p < available) or (0,)


def with_eval_section(trained: ml_collections.ConfigDict,
                      requested: ml_collections.ConfigDict) -> ml_collections.ConfigDict:
  """A trained run's config with the `eval` section of `requested` (the command line's)."""
  config = ml_collections.ConfigDict(trained.to_dict())
  config.eval = ml_collections.ConfigDict(requested.eval.to_dict())
  return config


def suite_tasks(config, suite: str, num: int, pool: int = 0) -> tuple[world_lib.PokeWorld,
                                                                       tasks_lib.Task]:
  world = suite_world(config, suite, pool)
  max_poke = float(config.sim.poke_length[1])
  return world, tasks_lib.make_suite(world, suite, num, config.eval.seed, max_poke,
                                     config.eval.max_pokes)


def pool_tasks(config, suite: str, num: int):
  """[(world, tasks)] of each pool of `suite_pools`, `num` tasks spread evenly over them
  (the first pools take the remainder), each pool's seeded."""
  pools = suite_pools(config, suite)
  counts = [num // len(pools) + (i < num % len(pools)) for i in range(len(pools))]
  return [suite_tasks(config, suite, n, pool) for pool, n in zip(pools, counts) if n]


def names(values) -> tuple[str, ...]:
  """Names from a tuple or comma-separated strings (as `--config.eval.planners=a,b` gives)."""
  values = (values,) if isinstance(values, (str, int)) else values
  return tuple(n.strip() for v in values for n in str(v).split(',') if n.strip())


def validate(config, suites: Sequence[str], planners: Sequence[str]) -> None:
  stop = config.eval.get('stop_probability', 0.5)
  if not 0.0 < stop <= 1.0:
    raise ValueError(f'eval.stop_probability={stop} must be in (0, 1]')
  for s in suites:
    tasks_lib.suite_sim_config(config.sim, s)   # Raises on unknown suites.
    suite_pools(config, s)
    if s == 'poked' and scene.world_kind(config.sim) != 'arena':
      raise ValueError(f"eval suite 'poked' makes its goals with the arena's finger, which "
                       f'sim.world={scene.world_kind(config.sim)!r} has not')
  for p in planners:
    if p not in planners_lib.PLANNERS:
      raise ValueError(f'unknown planner {p!r}: choose from {", ".join(planners_lib.PLANNERS)}')
  if config.eval.max_pokes <= 0:
    raise ValueError(f'eval.max_pokes={config.eval.max_pokes} must be positive')
  symmetry.check(config.eval.get('symmetry', 'none'), config, 'eval.symmetry')
  batches_suites(config)   # Raises on an unknown value.
  compiles_early(config)
  impl = config.eval.get('mjx_impl', 'jax')
  if impl not in ('auto',) + mjx_impl.IMPLS:
    raise ValueError(f"eval.mjx_impl={impl!r}: choose 'auto', 'jax' or 'warp'")
  if impl == 'warp' and not mjx_impl.warp_installed():
    raise ValueError("eval.mjx_impl='warp' needs MuJoCo Warp's kernels: pip install -e '.[warp]'")


def _threads(num_pools: int) -> int:
  """Pools evaluated at once. Their worlds are separate programs, which compile (and run)
  in parallel threads, one per 4 CPU cores (an MJX episode program takes several GB to
  compile: on a 2-core, 24 GB machine the pools go one after another)."""
  return max(1, min(num_pools, (os.cpu_count() or 1) // 4))


def _concat(parts: Sequence, concatenate=np.concatenate):
  """Pytrees (trajectories, tasks) joined along their leading (episode) axis."""
  return jax.tree_util.tree_map(lambda *x: concatenate(x), *parts)


BATCH_SUITES = ('auto', 'always', 'never')


def batches_suites(config) -> bool:
  """Whether the suites of one poke budget run as one batch (`eval.batch_suites`)."""
  value = config.eval.get('batch_suites', 'auto')
  if value not in BATCH_SUITES:
    raise ValueError(f"eval.batch_suites={value!r}: choose 'auto', 'always' or 'never'")
  return value == 'always' or (value == 'auto' and jax.default_backend() != 'cpu')


def _by_budget(work: Sequence[tuple], together: bool = True) -> list[list[tuple]]:
  """The (suite, part, tasks) of `work` grouped by their tasks' poke budget, in order
  (each alone unless `together`)."""
  if not together:
    return [[item] for item in work]
  groups: dict = {}
  for item in work:
    groups.setdefault(int(np.max(np.asarray(item[2].budget))), []).append(item)
  return list(groups.values())


def _world_jobs(parts: dict) -> dict:
  """{id(world): (world, [(suite, part, tasks)])} of `pool_tasks`' parts of each suite.
  Each world's work (every suite and planner that runs in it) is done together, and
  `evaluate` releases its compiled programs before the next world's: an MJX episode
  program maps thousands of code sections, and a process may hold about 65K
  (vm.max_map_count)."""
  jobs: dict = {}
  for suite, suite_parts in parts.items():
    for i, (world, tasks) in enumerate(suite_parts):
      jobs.setdefault(id(world), (world, []))[1].append((suite, i, tasks))
  return jobs


def _batches(config, work: Sequence[tuple]):
  """(group, counts, tasks, keys) of each batch of a world's `work`: a suite, or the
  suites of one poke budget (`batches_suites`), whose every physics step is one program
  call; each suite's episodes keep their own planner keys."""
  for group in _by_budget(work, batches_suites(config)):
    counts = [int(tasks.target.shape[0]) for _, _, tasks in group]
    tasks = _concat([t for _, _, t in group], jnp.concatenate)
    keys = jnp.concatenate([episodes.episode_keys(config.eval.seed, n) for n in counts])
    yield group, counts, tasks, keys


def _requested(config, suites, planners, num_episodes) -> tuple:
  """(suites, planners, episodes a suite) of a call, the config's `eval` where None,
  checked (`validate`)."""
  ev = config.eval
  suites = names(ev.suites if suites is None else suites)
  planners = names(ev.planners if planners is None else planners)
  validate(config, suites, planners)
  return suites, planners, ev.num_episodes if num_episodes is None else num_episodes


def compile_episodes(config: ml_collections.ConfigDict, params,
                     suites: Sequence[str] | None = None,
                     planners: Sequence[str] | None = None,
                     num_episodes: int | None = None) -> float:
  """Compiles, and keeps in this process, the closed-loop programs that `evaluate` with
  the same arguments runs (each pool's world, tasks and batches: `episodes.compile_programs`),
  so that its episodes start at once; returns the seconds it took. `params` need only
  have the trained parameters' structure (`planners.dummy_params`). The pipeline runs it
  in a thread while it trains, where the compiling would otherwise wait for the training
  (`eval.compile_early`)."""
  tic = time.perf_counter()
  suites, planners, num = _requested(config, suites, planners, num_episodes)
  jobs = _world_jobs({suite: pool_tasks(config, suite, num) for suite in suites})

  def compile_world(job):
    world, work = job
    for _, _, tasks, keys in _batches(config, work):
      episodes.compile_programs(world, planners, config, params, tasks, keys)

  with futures.ThreadPoolExecutor(_threads(len(jobs))) as threads:
    list(threads.map(compile_world, jobs.values()))
  return time.perf_counter() - tic


COMPILE_EARLY = ('auto', 'always', 'never')


def compiles_early(config) -> bool:
  """Whether the pipeline compiles the evaluation's programs while it trains
  (`eval.compile_early`; 'auto': on an accelerator, where the training leaves the host's
  cores idle; on a CPU the compiling would take the training's cores)."""
  value = config.eval.get('compile_early', 'auto')
  if value not in COMPILE_EARLY:
    raise ValueError(f"eval.compile_early={value!r}: choose 'auto', 'always' or 'never'")
  return value == 'always' or (value == 'auto' and jax.default_backend() != 'cpu')


def evaluate(config: ml_collections.ConfigDict, params, out_dir: str | pathlib.Path | None,
             suites: Sequence[str] | None = None, planners: Sequence[str] | None = None,
             num_episodes: int | None = None, verbose: bool = True,
             release: bool = True) -> dict:
  """Runs planners on suites; writes OUT_DIR/metrics.json and pictures unless None.

  `release=False` keeps each world's compiled programs for later calls in this process
  (the default frees them once the world's work is done; see below).

  Returns {suite: {planner: summary}}, each summary `metrics.summarize`'s (means and
  medians with bootstrap intervals, per-object breakdown) plus the per-episode values
  (`episodes`: each metric's list, the distance curves and the target objects), so that
  runs can be pooled.
  """
  return evaluate_models(config, {None: params}, out_dir, suites, planners, num_episodes,
                         verbose, release)


def label(planner: str, model: str | None) -> str:
  """The results key of `planner` run with the parameters named `model` (None: one set)."""
  return planner if model is None or not planners_lib.uses_model(planner) else f'{planner}@{model}'


def evaluate_models(config: ml_collections.ConfigDict, models: dict, out_dir,
                    suites: Sequence[str] | None = None, planners: Sequence[str] | None = None,
                    num_episodes: int | None = None, verbose: bool = True,
                    release: bool = True) -> dict:
  """`evaluate` for several parameter sets {name: params} of `config`'s model on the same
  tasks: each planner that uses a model runs once per set (results key
  `label(planner, name)`), the others once; each world compiles once for all of them.
  """
  if not models:
    raise ValueError('evaluate_models needs at least one parameter set')
  ev = config.eval
  suites, planners, num = _requested(config, suites, planners, num_episodes)
  first = next(iter(models.values()))
  labels = [label(p, name) for p in planners
            for name in (models if planners_lib.uses_model(p) else [None])]
  if out_dir is not None:
    out_dir = pathlib.Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
  seconds: dict = {}   # Where the time goes: tasks, each world's episodes, outputs.
  tic = time.perf_counter()
  parts = {suite: pool_tasks(config, suite, num) for suite in suites}
  seconds['tasks'] = time.perf_counter() - tic
  jobs = _world_jobs(parts)

  def run_world(job):
    world, work = job
    try:
      out = {}
      for group, counts, tasks, keys in _batches(config, work):
        for planner in planners:
          sets = models.items() if planners_lib.uses_model(planner) else [(None, first)]
          for name, params in sets:
            tic = time.perf_counter()
            traj = episodes.run(world, planner, config, params, tasks, keys=keys)
            what = f'pool {world.pool} {"+".join(s for s, _, _ in group)} {label(planner, name)}'
            seconds[what] = time.perf_counter() - tic
            for (suite, i, _), part in zip(group, episodes.split(traj, counts)):
              out[suite, label(planner, name), i] = part
      return out
    finally:
      if release:
        episodes.release(world)

  done = {}
  with futures.ThreadPoolExecutor(_threads(len(jobs))) as threads:
    for out in threads.map(run_world, jobs.values()):
      done.update(out)
  results, trajectories = {}, {}
  for suite, suite_parts in parts.items():
    targets = [np.asarray(t.target) for _, t in suite_parts]
    long_axis = np.concatenate([geometry.elongation(w)[i] > 1.5
                                for (w, _), i in zip(suite_parts, targets)])
    objects = np.concatenate([np.asarray(w.object_names)[i]
                              for (w, _), i in zip(suite_parts, targets)])
    results[suite] = {}
    for planner in labels:
      traj = _concat([done[suite, planner, i] for i in range(len(suite_parts))])
      per_episode = metrics_lib.episode_metrics(traj, long_axis, ev.success_distance)
      summary = metrics_lib.summarize(per_episode, objects)
      summary['episodes'] = dict(object=objects.tolist(), **{
          k: np.asarray(per_episode[k]).tolist()
          for k in metrics_lib.METRICS + ('initial_pose_error_deg', 'diverged',
                                          'distance_curve')})
      results[suite][planner] = summary
      trajectories[suite, planner] = (suite_parts[0][0], traj)
      if verbose:
        r = summary
        rel = r['relative_location_error']
        print(f'{suite:<12} {planner:<15} relative location error mean {rel["mean"]:.3f} '
              f'[{rel["mean_ci"][0]:.3f}, {rel["mean_ci"][1]:.3f}] median {rel["median"]:.3f}, '
              f'pose error {r["pose_error_deg"]["mean"]:.1f} deg (start '
              f'{r["initial_pose_error_deg"]["mean"]:.1f}), pokes '
              f'{r["num_pokes"]["mean"]:.1f}, success {r["success_rate"]["mean"]:.2f}, '
              f'stopped {r["stopped"]["mean"]:.2f}'
              + (f', physics diverged on {r["diverged"]}' if r['diverged'] else ''), flush=True)
  if out_dir is not None:
    tic = time.perf_counter()
    write_outputs(out_dir, results, trajectories, ev.filmstrips)
    seconds['outputs'] = time.perf_counter() - tic
  if verbose:
    print('evaluation seconds (episodes: compiling included, the worlds in '
          f'{_threads(len(jobs))} thread(s)): '
          + ', '.join(f'{k} {v:.1f}' for k, v in seconds.items()), flush=True)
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
      name = f'{suite}_{planner.replace("@", "-")}_{i}'
      viz.write_png(films / f'{name}.png', figures.filmstrip(traj, i, project))
      figures.write_video(films / f'{name}.mp4', traj, i, project)
