"""Training the joint model: train state, jitted steps, checkpoints, logging, evaluation.

`train_and_evaluate(config, workdir)` is the whole job (the entry point, tests and
notebooks call it): it makes sure the dataset exists (generating it if not), restores the
latest checkpoint in `workdir/checkpoints` if there is one, trains with `train_step` under
`jax.shard_map` and `jax.jit` (state donated) data-parallel over all devices
(`parallel_train_step`; a 1-D `jax.sharding.Mesh`: batch sharded, parameters replicated;
on a CPU, over the host's cores), logs to `metrics.jsonl` and TensorBoard, evaluates
on the validation split and returns a summary.

Multi-process (multi-host) runs, started with `jax.distributed.initialize` (the train
entry point's `--distributed`), use the same code: every process computes the same batch
indices and supplies the shards of its own devices (`global_array`); process 0 alone
generates a missing dataset and writes config.json, metrics.jsonl and TensorBoard; orbax
checkpoints collectively. The workdir must be on a filesystem that every host sees.
"""

from __future__ import annotations

import collections
import contextlib
import functools
import json
import math
import pathlib
import time
from typing import Any

import jax
import jax.numpy as jnp
import ml_collections
import numpy as np
import optax
import orbax.checkpoint as ocp
import tqdm
from flax import struct
from flax.training import train_state
from jax.experimental import multihost_utils
from jax.sharding import Mesh, NamedSharding, PartitionSpec as P

from poke_jax import checkpointing
from poke_jax import locks
from poke_jax.data import dataset
from poke_jax.models import losses
from poke_jax.models import networks
from poke_jax.models import poke_model
from poke_jax.training import augment
from poke_jax.training import input_pipeline


class TrainState(train_state.TrainState):
  rng: jax.Array = None  # Raw uint32 PRNG key, folded with the step each step.


class NonFiniteLoss(FloatingPointError):
  """The loss (or the parameters) became NaN or Inf."""


def make_optimizer(config: ml_collections.ConfigDict) -> optax.GradientTransformation:
  t = config.train
  if t.schedule == 'cosine':
    lr = optax.warmup_cosine_decay_schedule(0.0, t.learning_rate, t.warmup_steps,
                                            max(t.num_steps, t.warmup_steps + 1))
  elif t.schedule == 'constant':
    lr = optax.linear_schedule(0.0, t.learning_rate, max(t.warmup_steps, 1))
  else:
    raise ValueError(f'unknown train.schedule {t.schedule!r}: choose cosine or constant')
  if t.get('weight_decay', 0.0) > 0:
    # Decoupled weight decay on kernels only (not biases), as AdamW is usually run.
    kernels = lambda params: jax.tree_util.tree_map(lambda p: p.ndim > 1, params)
    adam = optax.adamw(lr, weight_decay=t.weight_decay, mask=kernels)
  else:
    adam = optax.adam(lr)
  return optax.chain(optax.clip_by_global_norm(t.grad_clip), adam)


def step_options() -> dict | None:
  """XLA compiler options of the training and evaluation steps: on a CPU, XNNPACK's
  kernels for dots, elementwise ops and reductions (the default model's step runs 1.7x
  the samples/s of XLA's own CPU code on 2 cores and compiles in half the time,
  `benchmark --only train`); none on other platforms."""
  if jax.default_backend() != 'cpu':
    return None
  return {'xla_cpu_experimental_xnn_fusion_type': ','.join(
      f'LIBRARY_FUSION_TYPE_{t}' for t in ('DOT', 'ELTWISE', 'REDUCE'))}


def create_train_state(config, key: jax.Array) -> TrainState:
  model = networks.make_model(config)
  return TrainState.create(apply_fn=model.apply, params=networks.init_params(model, key),
                           tx=make_optimizer(config),
                           rng=jax.random.PRNGKey(config.seed + 1))


def train_step(config, state: TrainState, batch: dict,
               axis_name: str | None = None) -> tuple[TrainState, dict]:
  """One Adam step on the joint loss; pure, jitted by the caller with `state` donated.

  With `axis_name` it is one device's part of a data-parallel step under `shard_map`
  (`parallel_train_step`): `batch` is the device's share of the batch, the loss divides
  by the whole batch's counts (`losses.joint_loss`), and the gradients and metrics are
  summed over the axis, so that every device applies the very update one device computes
  on the whole batch. Augmentation and dropout draw from the step's key folded with the
  device's index: their draws depend on the number of devices.
  """
  model = networks.make_model(config)
  rng = jax.random.fold_in(state.rng, state.step)
  if axis_name is not None:
    rng = jax.random.fold_in(rng, jax.lax.axis_index(axis_name))
  batch = augment.apply(batch, jax.random.fold_in(rng, 1), config)
  grad_fn = jax.value_and_grad(
      lambda p: losses.joint_loss(p, model, batch, config.model.fwd_weight, rng, axis_name),
      has_aux=True)
  (_, metrics), grads = grad_fn(state.params)
  if axis_name is not None:
    grads, metrics = jax.lax.psum((grads, metrics), axis_name)
  return state.apply_gradients(grads=grads), metrics


def parallel_train_step(config, mesh: Mesh, gather: bool = False):
  """`train_step` data-parallel over `mesh`'s 'data' axis, jitted with the state donated.

  Each device runs its share of the batch under `jax.shard_map` (parameters and optimizer
  state replicated, one all-reduce of the gradients): unlike a jit that leaves the
  partitioning to XLA, the encoder's batched call on both images of a pair stays on each
  device's own pairs, so every device computes only its share. On a CPU the host's cores
  are devices (`poke_jax/__init__.py`), and as XLA runs each convolution on one thread,
  the default model's step runs 1.3 to 1.4x as fast on 2 cores (`benchmark --only train`).

  The step takes (state, batch), the batch sharded over 'data'; with `gather`, (state,
  data, indices[, after]): the whole split `data` replicated, and each device gathers its
  share of the batch by the indices (`input_pipeline.gather`).
  """
  def device_step(state, batch_or_data, indices=()):
    batch = input_pipeline.gather(batch_or_data, *indices) if gather else batch_or_data
    return train_step(config, state, batch, 'data')

  in_specs = (P(), P(), P('data')) if gather else (P(), P('data'))
  step = jax.shard_map(device_step, mesh=mesh, in_specs=in_specs, out_specs=(P(), P()),
                       check_vma=False)
  fn = (lambda state, data, *indices: step(state, data, indices)) if gather else step
  return jax.jit(fn, donate_argnums=0, compiler_options=step_options())


def eval_step(config, params, batch: dict) -> dict:
  model = networks.make_model(config)
  return losses.joint_loss(params, model, batch, config.model.fwd_weight)[1]


@struct.dataclass
class _Accumulator:
  """Device-side sums of metrics between log steps, and the first non-finite step."""
  sums: dict
  count: jax.Array
  bad_step: jax.Array

  @staticmethod
  @jax.jit
  def empty(metrics_shape) -> _Accumulator:
    return _Accumulator(jax.tree_util.tree_map(jnp.zeros_like, metrics_shape), jnp.int32(0),
                        jnp.int32(-1))

  @jax.jit
  def add(self, metrics, step):
    """One jitted program (not one per metric), so that a step adds one computation to
    what is in flight (`Pacer`)."""
    finite = jnp.isfinite(metrics['loss'])
    bad = jnp.where((self.bad_step < 0) & ~finite, step, self.bad_step)
    return _Accumulator(jax.tree_util.tree_map(jnp.add, self.sums, metrics), self.count + 1, bad)


_add_trees = jax.jit(functools.partial(jax.tree_util.tree_map, jnp.add))


class Pacer:
  """Keeps the host at most `depth` steps ahead of the devices.

  JAX dispatches asynchronously, so a loop of jitted steps runs ahead of the devices
  until something reads a result. On a CPU whose cores are JAX devices
  (`poke_jax/__init__.py`) that is not safe for programs with collectives: dispatched
  about 30 data-parallel steps ahead on 2 cores, XLA's CPU client (jaxlib 0.10) leaves one
  device's part of a step unlaunched while the other's waits for it in the all-reduce,
  and aborts after 40 s with a rendezvous "Termination timeout" (or, with a longer
  timeout, hangs); kept 2 steps ahead it runs (`tests/test_training.py`). Call the pacer
  with an output of each step: it waits for the output of the step `depth` before.
  """

  def __init__(self, depth: int = 2):
    self._pending = collections.deque()
    self._depth = depth

  def __call__(self, output) -> None:
    self._pending.append(output)
    if len(self._pending) > self._depth:
      jax.block_until_ready(self._pending.popleft())


def global_array(tree, sharding: NamedSharding):
  """Host numpy pytree -> jax.Arrays laid out by `sharding`, each process filling only its
  own devices' shards (the same on one process as `jax.device_put`)."""
  def put(x):
    x = np.asarray(x)
    return jax.make_array_from_callback(x.shape, sharding, lambda index: x[index])
  return jax.tree_util.tree_map(put, tree)


def _check_dataset(config, source) -> None:
  """Raises ValueError naming the field where the dataset does not fit the model."""
  ex = source[0]
  h, w = config.render.height, config.render.width
  for key in ('image_before', 'image_after'):
    if tuple(np.shape(ex[key])) != (h, w, 3):
      raise ValueError(f'dataset field {key} has shape {np.shape(ex[key])}, the model '
                       f'expects {(h, w, 3)} (render.height/width)')
  limits = dict(location_bin=config.data.location_grid ** 2, angle_bin=config.data.angle_bins,
                length_bin=config.data.length_bins + 1)
  stored = dataset.stored_config_or_none(source)
  for key, limit in limits.items():
    if not 0 <= int(ex[key]) < limit:
      raise ValueError(f'dataset field {key} value {int(ex[key])} is outside the model\'s '
                       f'{limit} classes')
  if stored is not None:
    pairs = [(f'data.{k}', stored.data[k], config.data[k])
             for k in ('location_grid', 'angle_bins', 'length_bins')]
    floats = lambda v: tuple(float(x) for x in np.ravel(v))
    pairs += [(f'sim.{k}', floats(stored.sim[k]), floats(config.sim[k]))
              for k in ('poke_length', 'arena_half')]
    for name, theirs, ours in pairs:
      if theirs != ours:
        raise ValueError(f'dataset was built with {name}={theirs}, the model has {name}={ours}')


def training_devices(config) -> list:
  """The devices a run trains on: all of them, except on one process of a CPU host, where
  they are the host's cores (`poke_jax/__init__.py`) and the run takes the most that
  divide both `train.batch_size` and `train.eval_batch_size` (on 2 cores, 2 for an even
  batch, 1 for an odd one)."""
  devices = jax.devices()
  if jax.process_count() > 1 or devices[0].platform != 'cpu':
    return devices
  t = config.train
  n = next(k for k in range(len(devices), 0, -1)
           if t.batch_size % k == 0 and t.eval_batch_size % k == 0)
  return devices[:n]


def validate(config, num_devices: int) -> None:
  """Raises ValueError naming the first bad training setting, before any work."""
  t = config.train
  for name in ('batch_size', 'eval_batch_size'):
    if t[name] <= 0 or t[name] % num_devices:
      raise ValueError(f'train.{name}={t[name]} must be positive and divide evenly over '
                       f'{num_devices} devices')
  for name in ('num_steps', 'log_every', 'eval_every', 'checkpoint_every', 'keep_checkpoints'):
    if t[name] <= 0:
      raise ValueError(f'train.{name}={t[name]} must be positive')
  patience = t.get('patience', 0)
  if int(patience) != patience or patience < 0:
    raise ValueError(f'train.patience={patience} must be a whole number of validations '
                     f'(0: no early stopping)')
  if patience and not t.best_metric:
    raise ValueError('train.patience needs train.best_metric: early stopping waits for '
                     'the best validation to stop improving')
  if patience and t.eval_every >= t.num_steps:
    raise ValueError(f'train.patience needs periodic validations: train.eval_every='
                     f'{t.eval_every} must be below train.num_steps={t.num_steps}')
  if t.get('num_examples', 0) < 0:
    raise ValueError(f'train.num_examples={t.num_examples} must be 0 (all) or positive')
  if int(t.get('goal_pokes', 1)) != t.get('goal_pokes', 1) or t.get('goal_pokes', 1) < 1:
    raise ValueError(f'train.goal_pokes={t.goal_pokes} must be a whole number of pokes, '
                     f'at least 1 (1: every goal one poke away)')
  if not 0 <= t.get('goal_fraction', 0.0) <= 1:
    raise ValueError(f'train.goal_fraction={t.goal_fraction} must lie in [0, 1]')
  if t.data_on_device not in ('auto', 'device', 'host'):
    raise ValueError(f'unknown train.data_on_device {t.data_on_device!r}: choose auto, '
                     f'device or host')
  make_optimizer(config)
  augment.check(config)
  poke_model.check_config(config)
  if config.data.validation_fraction <= 0:
    raise ValueError('data.validation_fraction must be positive: training evaluates on '
                     'the validation split')


def validation_batches(size: int, batch_size: int, max_batches: int = 0) -> list[range]:
  """The pairs of each validation batch of a split of `size`: every full batch in order,
  or `max_batches` of them spread evenly over the split (disjoint runs from its first
  pair to its last). A split stores its pairs in the order they are made, and the
  held-out episodes of each object pool come in that pool's last batches, so the pools
  follow one another there: a partial validation must see every stretch of the split."""
  full = size // batch_size
  n = full if max_batches <= 0 else min(max_batches, full)
  if n == full:
    return [range(i * batch_size, (i + 1) * batch_size) for i in range(n)]
  starts = np.linspace(0, size - batch_size, n).round().astype(int)
  return [range(int(s), int(s) + batch_size) for s in starts]


def evaluate(config, params, source, mesh, max_batches: int = 0, step=None) -> dict[str, float]:
  """Mean validation metrics over the full batches (up to `max_batches`, spread over the
  split: `validation_batches`) of a split."""
  bs = config.train.eval_batch_size
  batches = validation_batches(len(source), bs, max_batches)
  if not batches:
    raise ValueError(f'validation split has {len(source)} pairs, fewer than '
                     f'train.eval_batch_size={bs}')
  n = len(batches)
  step = step or jax.jit(functools.partial(eval_step, config), compiler_options=step_options())
  sharding = NamedSharding(mesh, P('data'))
  totals, pace = None, Pacer()
  for indices in batches:
    batch = global_array(input_pipeline.read(source, indices), sharding)
    m = step(params, batch)
    totals = m if totals is None else _add_trees(totals, m)
    pace(totals)
  return {k: float(v) / n for k, v in checkpointing.to_host(totals).items()}


def ensure_dataset(config, workdir: pathlib.Path) -> pathlib.Path:
  """The dataset to train on: WORKDIR/data, generated from `config` unless already there
  (a dataset of another config there is an error); or any complete dataset at
  `train.data_dir` (checked against the model by `_check_dataset`)."""
  if not config.train.data_dir:
    data_dir = workdir / 'data'
    missing = not dataset.check_existing(config, data_dir)  # Refuses one of another config.
  else:
    data_dir = pathlib.Path(config.train.data_dir)
    missing = not dataset.is_complete(data_dir)
  if missing and jax.process_index() == 0:
    print(f'{dataset.missing_reason(data_dir)}: generating it')
    print(dataset.generate(config, data_dir))
  if jax.process_count() > 1:
    multihost_utils.sync_global_devices('dataset ready')
  return data_dir


class _NoLog:
  """Stands for the log file and the TensorBoard writer on processes other than 0."""

  def __getattr__(self, name):
    return lambda *args, **kwargs: None


def _open_logs(workdir: pathlib.Path, start: int):
  """metrics.jsonl (rows past the restored step, from a run that was lost, dropped) open
  for appending, and a TensorBoard writer."""
  from tensorboardX import SummaryWriter  # pylint: disable=g-import-not-at-top
  log_path = workdir / 'metrics.jsonl'
  if log_path.exists():
    kept = [l for l in log_path.read_text().splitlines() if json.loads(l)['step'] <= start]
    log_path.write_text(''.join(l + '\n' for l in kept))
  return log_path.open('a'), SummaryWriter(str(workdir / 'tensorboard'))


def train_and_evaluate(config: ml_collections.ConfigDict, workdir: str | pathlib.Path,
                       stop_after: int | None = None) -> dict[str, Any]:
  """Trains (resuming from the latest good checkpoint) and evaluates; returns a summary.

  The workdir is locked for the run (`locks.hold`, by process 0): a second run on it is
  a `locks.WorkdirBusy` error. A checkpoint is saved only if the parameters are finite,
  with a digest of its contents (WORKDIR/checkpoint_digests.json) that restoring checks;
  a latest checkpoint that is unreadable or differs from its digest is moved to
  WORKDIR/corrupt_checkpoints/ and the run resumes from the newest good one, saying so.

  Args:
    config: the full config.
    workdir: where data/ (unless train.data_dir), checkpoints/, config.json,
      metrics.jsonl and tensorboard/ go.
    stop_after: stop after this global step (as if killed), for tests.
  """
  workdir = pathlib.Path(workdir)
  lock = locks.hold(workdir, 'train') if jax.process_index() == 0 else contextlib.nullcontext()
  with lock:
    return _train_and_evaluate(config, workdir, stop_after)


def _train_and_evaluate(config, workdir: pathlib.Path, stop_after: int | None):
  t = config.train
  devices = training_devices(config)
  primary = jax.process_index() == 0
  validate(config, len(devices))
  workdir.mkdir(parents=True, exist_ok=True)
  data_dir = ensure_dataset(config, workdir)
  sources = dataset.load(data_dir)
  train_source, val_source = sources['train'], sources['validation']
  if t.get('num_examples', 0):
    train_source = input_pipeline.Head(train_source, t.num_examples)
  _check_dataset(config, train_source)

  mesh = Mesh(np.asarray(devices), ('data',))
  replicated, batch_sharding = NamedSharding(mesh, P()), NamedSharding(mesh, P('data'))
  state = global_array(create_train_state(config, jax.random.PRNGKey(config.seed)), replicated)
  manager = ocp.CheckpointManager(
      (workdir / 'checkpoints').absolute(),
      options=ocp.CheckpointManagerOptions(max_to_keep=t.keep_checkpoints,
                                           save_interval_steps=t.checkpoint_every))
  digests = checkpointing.Digests(workdir, primary)
  changes = {}
  if manager.latest_step() is not None:
    try:
      state, manager = _resume(manager, state, workdir, digests, primary)
      changes = _config_changes(config, workdir)
    except ValueError:
      manager.close()
      raise
    if primary:
      print(f'resumed from step {int(checkpointing.to_host(state.step))}')
  start = int(checkpointing.to_host(state.step))
  # Written once the run's checkpoints are known to fit it, so that a command that fails
  # leaves a finished run's config.json as it was.
  if primary:
    if changes:
      with (workdir / CHANGES_FILE).open('a') as f:
        f.write(json.dumps(dict(step=start, changes=changes)) + '\n')
      print(f'resuming with a changed config, recorded in {workdir / CHANGES_FILE}')
    (workdir / 'config.json').write_text(config.to_json_best_effort(indent=2, sort_keys=True))

  # Every device holds the split; a CPU's devices (its cores) share the host's memory.
  copies = len(devices) if devices[0].platform == 'cpu' else 1
  on_device = t.data_on_device == 'device' or (
      t.data_on_device == 'auto'
      and input_pipeline.nbytes(train_source) * copies <= t.max_device_bytes)
  far_goals = t.get('goal_pokes', 1) > 1
  make_goals = lambda fields=None: input_pipeline.Goals(
      train_source, t.goal_pokes, t.goal_fraction, config.data.length_bins, config.seed,
      fields) if far_goals else None
  if on_device:
    # One pass over the split: what training reads and, with far goals, what they read.
    extra = tuple(k for k in input_pipeline.GOAL_FEATURES
                  if far_goals and k not in input_pipeline.TRAIN_FEATURES)
    host = input_pipeline.read_all(train_source, features=input_pipeline.TRAIN_FEATURES + extra)
    goals = make_goals({k: host[k] for k in input_pipeline.GOAL_FEATURES} if far_goals else None)
    data = global_array({k: host[k] for k in input_pipeline.TRAIN_FEATURES}, replicated)
    del host

    jitted = parallel_train_step(config, mesh, gather=True)

    def next_batch(step):
      indices = input_pipeline.batch_indices(config.seed, step, t.batch_size,
                                             len(train_source))
      if goals is None:
        return data, global_array(indices, batch_sharding)
      return data, *global_array((indices, goals.after(step, indices)), batch_sharding)

    batches = None
  else:
    goals = make_goals()
    jitted = parallel_train_step(config, mesh)
    batches = input_pipeline.HostBatches(train_source, config.seed, t.batch_size, start,
                                         lambda b: global_array(b, batch_sharding),
                                         goals=goals)
    next_batch = lambda step: (next(batches),)

  best = BestParams(workdir, t.best_metric, primary)
  log, writer = _open_logs(workdir, start) if primary else (_NoLog(), _NoLog())
  eval_fn = jax.jit(functools.partial(eval_step, config), compiler_options=step_options())
  # A run that stopped early and is started again stays stopped.
  stopped = patience_spent(t, best.step, start)
  end = start if stopped else t.num_steps if stop_after is None else min(stop_after,
                                                                          t.num_steps)
  acc = None
  bar = tqdm.tqdm(total=t.num_steps, initial=start, desc='train', unit='step',
                  disable=not primary)
  tic, last = time.perf_counter(), start
  pace = Pacer()

  def log_train(done):
    """One metrics.jsonl row of the steps since the last, means over them."""
    host = checkpointing.to_host(acc)
    if host.bad_step >= 0:
      raise NonFiniteLoss(f'loss is not finite at step {int(host.bad_step)}')
    rate = (done - last) * t.batch_size / (time.perf_counter() - tic)
    row = dict(step=done, **{k: float(v) / int(host.count) for k, v in host.sums.items()},
               samples_per_s=rate)
    log.write(json.dumps(row) + '\n')
    log.flush()
    for k, v in row.items():
      if k != 'step':
        writer.add_scalar(f'train/{k}', v, done)
    bar.set_postfix(loss=f'{row["loss"]:.3f}', rate=f'{rate:.0f}/s')

  try:
    for step in range(start, end):
      state, metrics = jitted(state, *next_batch(step))
      done = step + 1   # Steps are counted from 1, as in metrics.jsonl.
      acc = (_Accumulator.empty(metrics) if acc is None else acc).add(metrics, done)
      pace(acc.count)
      saving = manager.should_save(done)
      bad_step = int(checkpointing.to_host(acc.bad_step)) if saving else -1
      if bad_step >= 0:  # Never checkpoint a non-finite state.
        raise NonFiniteLoss(f'loss is not finite at step {bad_step}')
      if done % t.log_every == 0 or done == end:
        log_train(done)
        acc, tic, last = None, time.perf_counter(), done
      if done % t.eval_every == 0 and done != t.num_steps:
        val = evaluate(config, state.params, val_source, mesh, t.eval_batches, eval_fn)
        _log_eval(log, writer, done, val)
        best.offer(done, state.params, val)
        stopped = patience_spent(t, best.step, done)
      if saving:
        _save(manager, digests, done, state)
      bar.update()
      if stopped:
        if acc is not None:   # The steps since the last row.
          log_train(done)
        if primary:
          print(f'validation {t.best_metric} not improved since step {best.step} '
                f'({t.patience} validations): training ends at step {done}')
        break
  except BaseException:
    # Saves in flight finish (no orbax temporaries are left), then the error goes on.
    manager.wait_until_finished()
    manager.close()
    best.close()
    log.close()
    writer.close()
    raise
  finally:
    bar.close()
    if batches is not None:
      batches.close()
  manager.wait_until_finished()
  final = int(checkpointing.to_host(state.step))
  summary = dict(step=final, workdir=str(workdir), data_dir=str(data_dir),
                 data_on_device=bool(on_device), devices=len(devices),
                 processes=jax.process_count(), stopped_early=bool(stopped))
  if final >= t.num_steps or stopped:
    if manager.latest_step() != final:
      _save(manager, digests, final, state, force=True)
      manager.wait_until_finished()
    val = evaluate(config, state.params, val_source, mesh, 0, eval_fn)
    _log_eval(log, writer, final, val)
    # The last step is offered on the periodic evaluation's batches, like the others.
    # (An early stop's step was offered when its validation stopped training.)
    if best.enabled and not stopped and (best.step is None or best.step < final):
      whole = t.eval_batches <= 0 or t.eval_batches >= len(val_source) // t.eval_batch_size
      best.offer(final, state.params, val if whole else evaluate(
          config, state.params, val_source, mesh, t.eval_batches, eval_fn))
    if best.step is not None:
      summary.update(best=dict(step=best.step, metric=t.best_metric, value=best.value))
    d = config.data
    # Length: the most common class, 'no poke' (or a length bin, lengths being uniform).
    length_chance = max(val['no_poke_share'], (1 - val['no_poke_share']) / d.length_bins)
    summary.update(validation=val, chance=dict(location_acc=1 / d.location_grid ** 2,
                                               angle_acc=1 / d.angle_bins,
                                               length_acc=length_chance))
  log.close()
  writer.close()
  manager.close()
  best.close()
  return summary


CHANGES_FILE = 'config_changes.jsonl'
# Sections that do not change what training computes (evaluation, pictures), and fields.
_UNTRAINED = ('eval', 'demo')
_UNTRAINED_FIELDS = ('train.resume_with_changes', 'data.compression')


def _flatten(tree: dict, prefix: str = '') -> dict:
  out = {}
  for k, v in tree.items():
    if isinstance(v, dict):
      out.update(_flatten(v, f'{prefix}{k}.'))
    else:
      out[f'{prefix}{k}'] = list(v) if isinstance(v, tuple) else v
  return out


# Config fields younger than some runs, with the values that those runs were trained
# with: a config.json without them reads as these.
ADDED_FIELDS = {'sim.world': 'arena', 'sim.poke_reach': 0.0, 'train.num_examples': 0,
                'model.split_trunk': False, 'train.goal_pokes': 1, 'train.goal_fraction': 0.5,
                'train.patience': 0, 'model.conv1': 'direct'}


def _config_changes(config, workdir: pathlib.Path) -> dict:
  """{field: [stored, new]} where `config` differs from the run's config.json in what
  training computes; a ValueError listing them unless `train.resume_with_changes`."""
  path = workdir / 'config.json'
  if not path.is_file():
    return {}
  old = {**ADDED_FIELDS, **_flatten(json.loads(path.read_text()))}
  new = _flatten(json.loads(config.to_json_best_effort()))
  skip = lambda k: k.split('.')[0] in _UNTRAINED or k in _UNTRAINED_FIELDS
  changes = {k: [old.get(k), new.get(k)] for k in sorted(set(old) | set(new))
             if not skip(k) and old.get(k) != new.get(k)}
  if changes and not config.train.get('resume_with_changes', False):
    listed = ', '.join(f'{k} {a!r} -> {b!r}' for k, (a, b) in changes.items())
    raise ValueError(f'{workdir} was trained with another config ({listed}): resume with the '
                     f'config of its config.json, train in another workdir, or pass '
                     f'--config.train.resume_with_changes=True to go on and record the change')
  return changes


def _save(manager: ocp.CheckpointManager, digests: checkpointing.Digests, step: int, state,
          force: bool = False) -> None:
  """Checkpoints `state` at `step` with its digest; never a non-finite state."""
  host = checkpointing.to_host(state)
  if not checkpointing.all_finite(host.params):
    raise NonFiniteLoss(f'parameters are not finite after step {step}: not checkpointed')
  manager.save(step, args=ocp.args.StandardSave(state), force=force)
  digests.record(step, checkpointing.digest(host), list(manager.all_steps()) + [step])


def _resume(manager, state, workdir: pathlib.Path, digests: checkpointing.Digests, primary: bool):
  """(state restored from the newest good checkpoint, manager): corrupt ones, newest
  first, are moved to WORKDIR/corrupt_checkpoints/ (kept, out of orbax's way)."""
  hint = f'resume with the config of {workdir / "config.json"} or train in another workdir'
  for step in sorted(manager.all_steps(), reverse=True):
    try:
      return checkpointing.restore(manager, step, state, workdir, 'this config', hint,
                                   digests.get(step)), manager
    except checkpointing.CorruptCheckpoint as e:
      aside = workdir / 'corrupt_checkpoints'
      if primary:
        aside.mkdir(exist_ok=True)
        (workdir / 'checkpoints' / str(step)).rename(aside / f'{step}')
        print(f'{e}; moved to {aside / str(step)}, resuming from an earlier one')
      if jax.process_count() > 1:
        multihost_utils.sync_global_devices('corrupt checkpoint moved')
      manager.reload()
  raise checkpointing.CorruptCheckpoint(
      f'no readable checkpoint left in {workdir / "checkpoints"} (the corrupt ones are in '
      f'{workdir / "corrupt_checkpoints"}): train in another workdir')


BEST_DIR, BEST_FILE = 'best', 'best.json'


def patience_spent(t: ml_collections.ConfigDict, best_step: int | None, step: int) -> bool:
  """Whether early stopping ends training at `step`, a step of a periodic validation:
  the last `t.patience` validations have not improved on the best (at `best_step`)."""
  return bool(t.get('patience', 0)) and best_step is not None and step % t.eval_every == 0 \
      and step - best_step >= t.patience * t.eval_every


class BestParams:
  """The parameters of the periodic validation with the lowest `metric`, kept in
  WORKDIR/best (one orbax checkpoint of the parameters alone, at its step) with
  WORKDIR/best.json ({step, metric, value}); a resumed run goes on from the value there.
  The parameters are written before best.json names them, so best.json always names a
  complete checkpoint. Every process offers the same (global) metrics; orbax saves
  collectively and process 0 writes best.json."""

  def __init__(self, workdir: pathlib.Path, metric: str, primary: bool = True):
    self.metric, self.primary = metric, primary
    self.path = workdir / BEST_FILE
    self.step, self.value = None, math.inf
    self.manager = None
    if not metric:
      return
    if self.path.is_file():
      record = json.loads(self.path.read_text())
      if record.get('metric') == metric:
        self.step, self.value = int(record['step']), float(record['value'])
    self.manager = ocp.CheckpointManager(
        (workdir / BEST_DIR).absolute(), options=ocp.CheckpointManagerOptions(max_to_keep=1))

  @property
  def enabled(self) -> bool:
    return self.manager is not None

  def offer(self, step: int, params, val: dict[str, float]) -> bool:
    """Keeps `params` if `val[metric]` is finite and below the best so far."""
    if not self.enabled:
      return False
    if self.metric not in val:
      raise ValueError(f'train.best_metric={self.metric!r} is not a validation metric: '
                       f'choose from {", ".join(sorted(val))}')
    value = float(val[self.metric])
    if not math.isfinite(value) or value >= self.value:
      return False
    self.manager.save(step, args=ocp.args.StandardSave(params), force=True)
    self.manager.wait_until_finished()
    if self.primary:
      tmp = self.path.with_suffix('.tmp')
      tmp.write_text(json.dumps(dict(step=step, metric=self.metric, value=value,
                                     digest=checkpointing.digest(params))))
      tmp.replace(self.path)
    self.step, self.value = step, value
    return True

  def close(self):
    if self.manager is not None:
      self.manager.close()


def _log_eval(log, writer, step, val):
  log.write(json.dumps(dict(step=step, split='validation', **val)) + '\n')
  log.flush()
  for k, v in val.items():
    writer.add_scalar(f'validation/{k}', v, step)
