"""Throughput benchmarks, printed as `name: value unit` lines (never asserted in tests).

  python -m poke_jax.experiments.benchmark --only world --batch 64 \
      [--config=poke_jax/configs/default.py:VARIANT] [--repeats 3]

world: physics steps/s (MJX steps of all worlds in a batch, inside `jit(vmap(poke))`),
pokes/s, and rendered images/s (`jit(vmap(render))`), on whatever device JAX picked.
data: dataset-synthesis pairs/s including both images and labels (`Collector.episodes`,
no disk writes), for each physics backend at 64x64 and 227x227 (`--backends`, `--sizes`),
and where its time goes: the seconds of the timed batches spent in physics (resets, pokes,
placements), rendering and poke sampling, each call waited for, and the rest (the host's
labels and copies); the world-steps per pair that the batches compute and the share of
them that a world needed (`collect.StepCount`; MJX steps a whole batch until its slowest
world rests); the physics' milliseconds per step of the whole batch, and for MJX those of
one random poke of the batch as `poke_batch` runs it beside those of the same physics in a
loop of fixed length with no rest test, holding or checks: the gap is the loop's own cost.
train: training samples/s and model FLOPs utilization of `train_step`.
write: TFDS writes of dataset pairs/s (`--batch` canned pairs of each `--sizes` image
size through the dataset builder, no physics): what `generate` adds to synthesis.
eval: closed-loop episodes/s of the `greedy` planner and the blob baseline (`--batch`
episodes of up to `eval.max_pokes` pokes, `episodes.run`) on `near` tasks, their physics
on the MJX kernels of `eval.mjx_impl` (`--config.eval.mjx_impl=warp`: MuJoCo Warp's).
Compile time is reported separately and excluded from the rates.
"""

from __future__ import annotations

import collections
import functools
import time

import jax
import jax.numpy as jnp
import numpy as np
from absl import flags

from poke_jax.experiments import cli
from poke_jax.sim import batched
from poke_jax.sim import world as world_lib
from poke_jax.sim import worlds

BENCHMARKS = ('world', 'data', 'write', 'train', 'eval')

cli.define_flags()
flags.DEFINE_enum('only', 'world', BENCHMARKS, 'Which benchmark to run.')
flags.DEFINE_integer('batch', 64, 'Worlds per batch.')
flags.DEFINE_integer('repeats', 3, 'Timed repetitions (after one compile run).')
flags.DEFINE_integer('pool', 0, 'Object pool of the config to compile.')
flags.DEFINE_list('backends', ['mujoco', 'mjx'], 'Physics backends of the data benchmark.')
flags.DEFINE_list('sizes', ['64', '227'], 'Image sizes (square) of the data benchmark.')
flags.DEFINE_float('peak_tflops', 0.0, 'Peak FLOP rate for MFU (0: known GPUs only).')
FLAGS = flags.FLAGS


def _timed(fn, *args):
  start = time.perf_counter()
  out = jax.block_until_ready(fn(*args))
  return out, time.perf_counter() - start


def benchmark_world(config, batch: int, repeats: int, pool: int = 0) -> dict[str, float]:
  """Times reset, poke and render for `batch` worlds; returns the measured rates."""
  world = worlds.make(config.sim, config.render, pool)
  fns = batched.jitted(world)
  reset, poke, render = fns['reset'], fns['poke'], fns['render']
  keys = jax.random.split(jax.random.key(config.seed), batch)
  state, t_reset_compile = _timed(reset, keys)
  action = fns['random_pokes'](state, keys[0])
  _, t_poke_compile = _timed(poke, state, action)
  _, t_render_compile = _timed(render, state)
  poke_times, steps, render_times = [], 0, []
  for r in range(repeats):
    action = fns['random_pokes'](state, jax.random.key(r + 1))
    state, t = _timed(poke, state, action)
    poke_times.append(t)
    steps += int(np.sum(state.num_steps))
    _, t = _timed(render, state)
    render_times.append(t)
  poke_time, render_time = sum(poke_times), sum(render_times)
  return {
      'batch': batch,
      'devices': str(jax.devices()[0].platform),
      'first_call_s incl. compile (reset, poke, render)': (t_reset_compile, t_poke_compile, t_render_compile),
      'physics_steps_per_s': steps / poke_time,
      'pokes_per_s': batch * repeats / poke_time,
      'images_per_s': batch * repeats / render_time,
      'mean_steps_per_poke': steps / (batch * repeats),
  }


class _Phases:
  """Wall seconds of the calls that `wrap` wraps, by phase, each call waited for."""

  def __init__(self):
    self.seconds = collections.Counter()
    self.on = False
    self._depth = 0   # A wrapped call inside another counts in the outer one's phase.

  def wrap(self, phase: str, fn):
    def timed(*args, **kwargs):
      start = time.perf_counter()
      self._depth += 1
      try:
        out = jax.block_until_ready(fn(*args, **kwargs))
      finally:
        self._depth -= 1
      if self.on and not self._depth:
        self.seconds[phase] += time.perf_counter() - start
      return out
    return timed


def _loop_cost_ms(world, fns, state, action) -> tuple[float, float]:
  """Milliseconds per step of a batch's poke `action` from `state`, as `poke_batch` runs it
  (the rest test, finished worlds held, a check for busy worlds every
  `sim.steps_per_check` steps), and of the same poke's physics for as many steps with
  none of these (the finger's drive and `mjx.step` in a loop of fixed length; worlds that
  are done step on at rest): the gap is the loop's own cost. `fns`: the world's
  `batched.jitted` functions."""
  poke = fns['poke']
  jax.block_until_ready(poke(state, action))
  poked, seconds = _timed(poke, state, action)
  steps = int(np.max(poked.num_steps))
  data, _, drive = world._poke_program(state, action)  # pylint: disable=protected-access
  batch = action.shape[0]
  free = jax.jit(lambda d: jax.lax.fori_loop(
      0, steps, lambda i, d: world._step_batch(drive(d, jnp.full(batch, i))), d))  # pylint: disable=protected-access
  jax.block_until_ready(free(data))
  _, free_seconds = _timed(free, data)
  return 1e3 * seconds / steps, 1e3 * free_seconds / steps


def benchmark_data(config, backend: str, size: int, batch: int, repeats: int) -> dict:
  """Times `Collector.episodes` (physics, rendering, sampling, labels) on pool 0."""
  from poke_jax.data import collect  # pylint: disable=g-import-not-at-top
  config = config.copy_and_resolve_references()
  with config.unlocked():
    config.render.height = config.render.width = size
  collector = collect.Collector(config, 0, backend)
  phases = _Phases()
  physics = collector.backend
  for name in ('reset', 'poke', 'place'):
    setattr(physics, name, phases.wrap('physics', getattr(physics, name)))
  collector._render = phases.wrap('render', collector._render)  # pylint: disable=protected-access
  collector._sample = phases.wrap('sample', collector._sample)  # pylint: disable=protected-access
  pokes = config.data.pokes_per_episode
  pools = world_lib.num_pools(config.sim)
  ids = lambda r: pools * (np.arange(batch) + r * batch)   # Episodes of pool 0.
  start = time.perf_counter()
  for _ in collector.episodes(ids(0)):
    pass
  first = time.perf_counter() - start
  stepped_first = physics.steps.stepped
  phases.on = True
  start, pairs = time.perf_counter(), 0
  for r in range(1, repeats + 1):
    for _ in collector.episodes(ids(r)):
      pairs += 1
  seconds = time.perf_counter() - start
  phases.on = False
  steps, timed = physics.steps, phases.seconds
  results = {
      'backend': backend, 'image': f'{size}x{size}', 'episodes per batch': batch,
      'first batch s incl. compile': first, 'pairs_per_s': pairs / seconds,
      'world-steps per pair': steps.stepped / ((repeats + 1) * batch * pokes),
      'of them needed %': 100 * steps.share(),
      'physics s': timed['physics'], 'render s': timed['render'], 'sample s': timed['sample'],
      'other s': seconds - sum(timed.values()),
      'physics ms per batch step': 1e3 * timed['physics'] * batch / max(
          steps.stepped - stepped_first, 1)}
  if backend == 'mjx':
    world = collector.world
    state = physics.reset(jax.random.split(jax.random.key(1), len(ids(0))))
    action = physics.fns['random_pokes'](state, jax.random.key(2))
    looped, free = _loop_cost_ms(world, physics.fns, state, action)
    results.update({'mjx_impl': world.impl, 'poke ms a batch step': looped,
                    'same steps without checks or holding ms': free})
  return results


def benchmark_write(config, size: int, pairs: int) -> dict:
  """Times `PokeDataset.download_and_prepare` on `pairs` canned pairs (all splits) of
  `size` x `size` images: TFDS's encoding and serialization and array_record's writes,
  in `data.writers` processes. Each pair's images are copies of two of 64 random ones,
  each in memory of its own, as a dataset's pairs are (one image written over and over
  stays in the CPU's caches)."""
  import tempfile  # pylint: disable=g-import-not-at-top
  from poke_jax.data import dataset  # pylint: disable=g-import-not-at-top
  config = config.copy_and_resolve_references()
  with config.unlocked():
    config.render.height = config.render.width = size
    config.data.num_pokes = pairs
  k, per_episode = config.sim.num_objects, config.data.pokes_per_episode
  rng = np.random.default_rng(0)
  images = rng.integers(0, 256, (64, size, size, 3), dtype=np.uint8)
  f32 = lambda *shape: rng.standard_normal(shape).astype(np.float32)

  def canned(splits):
    """Stands in for `PokeDataset._simulate`: each step's columns of a split."""
    for split, ids in splits.items():
      n = len(ids)
      for step in range(per_episode):
        pick = lambda offset: images[(np.arange(n) + offset) % len(images)]   # A copy.
        yield split, dict(
            image_before=pick(step), image_after=pick(step + 1),
            location_bin=np.full(n, 7, np.int32), angle_bin=np.full(n, 3, np.int32),
            length_bin=np.full(n, 2, np.int32), no_poke=np.zeros(n, bool),
            executed=np.ones(n, bool), poke=f32(n, 4), poke_pixel=f32(n, 2),
            object_pos_before=f32(n, k, 3), object_pos_after=f32(n, k, 3),
            object_quat_before=f32(n, k, 4), object_quat_after=f32(n, k, 4),
            object_id=np.tile(np.arange(k, dtype=np.int32), (n, 1)),
            object_mask=np.ones((n, k), bool), episode_id=np.asarray(ids, np.int64),
            step=np.full(n, step, np.int32), pool=np.zeros(n, np.int32))

  with tempfile.TemporaryDirectory() as data_dir:
    builder = dataset.builder(config, data_dir)
    builder._simulate = canned   # pylint: disable=protected-access
    start = time.perf_counter()
    builder.download_and_prepare()
    seconds = time.perf_counter() - start
    written = sum(s.num_examples for s in builder.info.splits.values())
  return {'image': f'{size}x{size}', 'pairs': written, 'seconds': seconds,
          'pairs_per_s': written / seconds}


def benchmark_eval(config, batch: int, repeats: int, planner: str = 'greedy') -> dict:
  """Times the closed-loop episodes (`episodes.run`: begin, then act and advance per poke)
  of `planner` on `batch` near tasks (untrained model, which never stops before
  `eval.max_pokes`), the first call (compilation included) apart."""
  from poke_jax.evaluation import runner  # pylint: disable=g-import-not-at-top
  from poke_jax.planning import episodes, planners  # pylint: disable=g-import-not-at-top
  world, tasks = runner.suite_tasks(config, 'near', batch)
  params = planners.dummy_params(config)
  start = time.perf_counter()
  traj = episodes.run(world, planner, config, params, tasks, seed=0)
  first = time.perf_counter() - start
  start = time.perf_counter()
  for r in range(repeats):
    traj = episodes.run(world, planner, config, params, tasks, seed=r + 1)
  seconds = (time.perf_counter() - start) / repeats
  pokes = float(traj['num_pokes'].mean())
  return {'planner': planner, 'mjx_impl': world.impl, 'episodes': batch,
          'max_pokes': config.eval.max_pokes,
          'pokes per episode': pokes, 'first_call_s incl. compile': first,
          'seconds_per_batch': seconds, 'episodes_per_s': batch / seconds,
          'pokes_per_s': batch * pokes / seconds}


# bf16 dense matrix rate per chip, as measured on the device machines (TFLOP/s).
PEAK_TFLOPS = {'H100': 790.0, 'H200': 790.0}


def matmul_flops(fn, *args) -> float:
  """FLOPs of the convolutions and matrix products in `fn(*args)`'s jaxpr (forward and
  backward, nested jaxprs included, a loop body once): the count MFU is defined on.
  Counted from the jaxpr because XLA's cost analysis misses the GPU's cuDNN convolutions."""
  def count(jaxpr) -> float:
    total = 0.0
    for eqn in jaxpr.eqns:
      out = eqn.outvars[0].aval
      if eqn.primitive.name == 'dot_general':
        (contract, _), _ = eqn.params['dimension_numbers']
        lhs = eqn.invars[0].aval.shape
        total += 2.0 * np.prod(out.shape) * np.prod([lhs[d] for d in contract])
      elif eqn.primitive.name == 'conv_general_dilated':
        rhs = eqn.invars[1].aval.shape
        spec = eqn.params['dimension_numbers'].rhs_spec   # (out, in, *spatial) axes.
        per_output = rhs[spec[1]] * np.prod([rhs[d] for d in spec[2:]])
        total += 2.0 * np.prod(out.shape) * per_output
      for value in eqn.params.values():
        for sub in value if isinstance(value, (tuple, list)) else (value,):
          sub = getattr(sub, 'jaxpr', sub)     # ClosedJaxpr -> Jaxpr.
          if hasattr(sub, 'eqns'):
            total += count(sub)
    return total
  return count(jax.make_jaxpr(fn)(*args).jaxpr)


def benchmark_train(config, repeats: int, peak_tflops: float) -> dict[str, float]:
  """Times `train_step` on random on-device batches of `train.batch_size` pairs, sharded
  over the devices the trainer takes (`trainer.training_devices`; on a CPU, the host's
  cores) in its data-parallel step (`trainer.parallel_train_step`, parameters
  replicated)."""
  from jax.sharding import Mesh, NamedSharding, PartitionSpec as P  # pylint: disable=g-import-not-at-top
  from poke_jax.training import trainer  # pylint: disable=g-import-not-at-top
  mesh = Mesh(np.asarray(trainer.training_devices(config)), ('data',))
  trainer.validate(config, mesh.size)
  b = config.train.batch_size
  h, w = config.render.height, config.render.width
  key = jax.random.key(0)
  k1, k2, k3 = jax.random.split(key, 3)
  d = config.data
  batch = dict(
      image_before=jax.random.randint(k1, (b, h, w, 3), 0, 256).astype(np.uint8),
      image_after=jax.random.randint(k2, (b, h, w, 3), 0, 256).astype(np.uint8),
      location_bin=jax.random.randint(k3, (b,), 0, d.location_grid ** 2),
      angle_bin=jax.random.randint(k3, (b,), 0, d.angle_bins),
      length_bin=jax.random.randint(k3, (b,), 0, d.length_bins + 1),
      poke=jax.random.uniform(k3, (b, 4)) * 0.1, executed=jnp.ones(b, bool))
  batch = jax.device_put(batch, NamedSharding(mesh, P('data')))
  state = jax.device_put(trainer.create_train_state(config, jax.random.PRNGKey(0)),
                         NamedSharding(mesh, P()))
  step = trainer.parallel_train_step(config, mesh)
  # FLOPs of the model's own products: `model.conv1=space_to_depth` multiplies its kernel's
  # zero padding as well, which is counted as the direct convolution's.
  direct = config.copy_and_resolve_references()
  direct.model.conv1 = 'direct'
  flops = matmul_flops(functools.partial(trainer.train_step, direct), state, batch)
  (state, _), t_compile = _timed(step, state, batch)
  steps = max(5, 20 * repeats)
  start = time.perf_counter()
  pace = trainer.Pacer()
  for _ in range(steps):
    state, metrics = step(state, batch)
    pace(metrics['loss'])
  jax.block_until_ready(metrics)
  seconds = time.perf_counter() - start
  kind = jax.devices()[0].device_kind
  peak = peak_tflops or next((v for k, v in PEAK_TFLOPS.items() if k in kind), 0.0)
  rate = flops * steps / seconds
  out = {'batch': b, 'device': kind, 'devices': mesh.size,
         'first_call_s incl. compile': t_compile,
         'samples_per_s': b * steps / seconds, 'step_ms': 1e3 * seconds / steps,
         'gflop_per_sample (convs and matmuls)': flops / b / 1e9,
         'achieved_tflops': rate / 1e12}
  out['mfu_percent'] = 100 * rate / (mesh.size * peak * 1e12) if peak else float('nan')
  return out


def _one_line(results: dict) -> str:
  return ', '.join(f'{k}: {v:,.1f}' if isinstance(v, float) else f'{k}: {v}'
                   for k, v in results.items())


def main(argv):
  del argv
  if FLAGS.batch <= 0 or FLAGS.repeats <= 0:
    raise cli.UserError('--batch and --repeats must be positive')
  config = FLAGS.config
  if FLAGS.only == 'train':
    print(f'train benchmark: variant={config.variant} batch={config.train.batch_size} '
          f'image={config.render.height}x{config.render.width} dtype={config.model.dtype} '
          f'conv1={config.model.conv1}')
    results = benchmark_train(config, FLAGS.repeats, FLAGS.peak_tflops)
  elif FLAGS.only == 'eval':
    print(f'eval benchmark: variant={config.variant} batch={FLAGS.batch} '
          f'device={jax.devices()[0]}')
    for planner in ('greedy', 'blob'):
      print(_one_line(benchmark_eval(config, FLAGS.batch, FLAGS.repeats, planner)), flush=True)
    return
  elif FLAGS.only == 'write':
    print(f'write benchmark: variant={config.variant} pairs={FLAGS.batch} '
          f'(TFDS array_record, no physics)')
    for size in FLAGS.sizes:
      results = benchmark_write(config, int(size), FLAGS.batch)
      print(_one_line(results), flush=True)
    return
  elif FLAGS.only == 'data':
    print(f'data benchmark: variant={config.variant} batch={FLAGS.batch} episodes x '
          f'{config.data.pokes_per_episode} pokes, device={jax.devices()[0]}')
    for backend in FLAGS.backends:
      for size in FLAGS.sizes:
        results = benchmark_data(config, backend, int(size), FLAGS.batch, FLAGS.repeats)
        print(_one_line(results), flush=True)
    return
  else:
    print(f'world benchmark: variant={config.variant} pool={FLAGS.pool} batch={FLAGS.batch} '
          f'image={config.render.height}x{config.render.width} device={jax.devices()[0]}')
    results = benchmark_world(config, FLAGS.batch, FLAGS.repeats, FLAGS.pool)
  for name, value in results.items():
    if isinstance(value, float):
      value = f'{value:,.1f}'
    elif isinstance(value, tuple):
      value = ', '.join(f'{v:.1f}' for v in value)
    print(f'{name}: {value}')


if __name__ == '__main__':
  cli.run(main, compilation_cache=False)  # Its first calls time the compilation.
