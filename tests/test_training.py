"""Training: a short real run, bitwise resume, data parallelism, and bad input."""

import json
import logging
import os
import socket
import subprocess
import sys

import jax
import numpy as np
import orbax.checkpoint as ocp
import pytest

from conftest import ROOT
from conftest import subprocess_env
from conftest import tiny_train_config
from poke_jax.configs import default
from poke_jax.data import dataset
from poke_jax.evaluation import checkpoints
from poke_jax.models import losses
from poke_jax.models import networks
from poke_jax.models import poke_model
from poke_jax.training import input_pipeline
from poke_jax.training import trainer


def _params(workdir):
  manager = ocp.CheckpointManager((workdir / 'checkpoints').absolute())
  restored = manager.restore(manager.latest_step())
  manager.close()
  return restored['params']


def test_short_run_logs_checkpoints_and_evaluates(tiny_dataset, tmp_path, caplog):
  _, data_dir, _ = tiny_dataset
  # Validation every 2 steps on the whole split, as the final one reads it: every
  # candidate for the kept best parameters is in metrics.jsonl.
  config = tiny_train_config(data_dir, eval_every=2, eval_batches=0)
  summary = trainer.train_and_evaluate(config, tmp_path)
  assert summary['step'] == config.train.num_steps and not summary['stopped_early']
  rows = [json.loads(l) for l in (tmp_path / 'metrics.jsonl').read_text().splitlines()]
  train_rows = [r for r in rows if 'split' not in r]
  assert [r['step'] for r in train_rows] == list(range(2, 7, 2))
  assert all(np.isfinite(r['loss']) for r in rows)
  assert any(r.get('split') == 'validation' for r in rows)
  for head in ('location_acc', 'angle_acc', 'length_acc', 'forward_loss', 'loss',
               'no_poke_recall'):
    assert head in summary['validation']
  for r in train_rows:   # L_inv and lambda L_fwd side by side, summing to the loss.
    assert r['forward_term'] == pytest.approx(config.model.fwd_weight * r['forward_loss'])
    assert r['loss'] == pytest.approx(r['inverse_loss'] + r['forward_term'], rel=1e-5)
  assert json.loads((tmp_path / 'config.json').read_text())['train']['num_steps'] == 6
  assert list((tmp_path / 'tensorboard').iterdir())
  steps = sorted(int(p.name) for p in (tmp_path / 'checkpoints').iterdir() if p.name.isdigit())
  assert steps[-1] == 6 and len(steps) <= config.train.keep_checkpoints
  # The best parameters: those of the lowest validation loss, loadable alone.
  val = {r['step']: r['loss'] for r in rows if r.get('split') == 'validation'}
  assert sorted(val) == [2, 4, 6]
  best = json.loads((tmp_path / 'best.json').read_text())
  assert best['step'] == min(val, key=val.get) and best['metric'] == 'loss'
  assert best['value'] == pytest.approx(min(val.values()), rel=1e-6)
  assert summary['best']['step'] == best['step']
  with caplog.at_level(logging.WARNING):
    params, step = checkpoints.load_params(config, tmp_path)
    latest, latest_step = checkpoints.load_params(config, tmp_path, which='latest')
  assert step == best['step'] and latest_step == 6
  assert not [r.getMessage() for r in caplog.records   # orbax warns of nothing.
              if r.levelno >= logging.WARNING and 'orbax' in r.pathname]
  kept, _ = checkpoints.load_params(config, tmp_path, step=best['step'], which='latest')
  for x, y in zip(jax.tree_util.tree_leaves(params), jax.tree_util.tree_leaves(kept)):
    np.testing.assert_array_equal(x, y)


@pytest.mark.parametrize('mode', ['device', 'host'])
def test_killed_run_resumes_to_the_same_parameters(tiny_dataset, tmp_path, mode):
  _, data_dir, _ = tiny_dataset
  config = tiny_train_config(data_dir, data_on_device=mode)
  trainer.train_and_evaluate(config, tmp_path / 'whole')
  trainer.train_and_evaluate(config, tmp_path / 'killed', stop_after=3)
  summary = trainer.train_and_evaluate(config, tmp_path / 'killed')
  assert summary['step'] == config.train.num_steps
  a, b = _params(tmp_path / 'whole'), _params(tmp_path / 'killed')
  for x, y in zip(jax.tree_util.tree_leaves(a), jax.tree_util.tree_leaves(b)):
    np.testing.assert_array_equal(x, y)
  best = [json.loads((tmp_path / w / 'best.json').read_text()) for w in ('whole', 'killed')]
  assert best[0] == best[1]


def test_training_ends_once_patience_validations_bring_no_improvement(tiny_dataset, tmp_path):
  _, data_dir, _ = tiny_dataset
  # At learning rate 0 the parameters never move, so every validation ties the first:
  # with patience 2 training ends two validations after it, far short of num_steps.
  config = tiny_train_config(data_dir, eval_every=2, eval_batches=0, num_steps=40,
                             patience=2, learning_rate=0.0, checkpoint_every=4, log_every=4)
  summary = trainer.train_and_evaluate(config, tmp_path)
  assert summary['step'] == 6 and summary['stopped_early']
  assert summary['best']['step'] == 2 and 'validation' in summary
  rows = [json.loads(l) for l in (tmp_path / 'metrics.jsonl').read_text().splitlines()]
  assert [r['step'] for r in rows if r.get('split') == 'validation'] == [2, 4, 6, 6]
  # The steps after the last logged one are logged where training ends.
  assert [r['step'] for r in rows if 'split' not in r] == [4, 6]
  assert int(max(p.name for p in (tmp_path / 'checkpoints').iterdir()
                 if p.name.isdigit())) == 6
  # Started again, the run stays where it stopped.
  again = trainer.train_and_evaluate(config, tmp_path)
  assert again['step'] == 6 and again['stopped_early']
  config.train.eval_every = 40
  with pytest.raises(ValueError, match='train.patience needs periodic validations'):
    trainer.train_and_evaluate(config, tmp_path / 'none')
  config.train.eval_every = 2
  config.train.best_metric = ''
  with pytest.raises(ValueError, match='train.patience needs train.best_metric'):
    trainer.train_and_evaluate(config, tmp_path / 'none')
  config.train.patience = -1
  with pytest.raises(ValueError, match='train.patience=-1 must be a whole number'):
    trainer.train_and_evaluate(config, tmp_path / 'none')


def test_a_run_whose_config_json_predates_fields_resumes_unchanged(tmp_path):
  config = default.get_config('tiny')
  stored = json.loads(config.to_json_best_effort())
  del stored['train']['patience'], stored['data']['compression']
  (tmp_path / 'config.json').write_text(json.dumps(stored))
  assert trainer._config_changes(config, tmp_path) == {}   # pylint: disable=protected-access
  # The shards' compression is not what training computes: changing it is no change.
  config.data.compression = 'snappy'
  assert trainer._config_changes(config, tmp_path) == {}   # pylint: disable=protected-access
  config.train.patience = 3
  with pytest.raises(ValueError, match=r'train.patience 0 -> 3'):
    trainer._config_changes(config, tmp_path)   # pylint: disable=protected-access


def test_read_all_is_every_example_in_order(tiny_dataset, monkeypatch):
  """The whole split in arrays, as TFDS decodes the examples one by one, whatever the
  chunks; the records parsed without TFDS's decoding, and TFDS's way where a source has no
  serialized records."""
  _, data_dir, _ = tiny_dataset
  source = dataset.load(data_dir)['train']
  features = input_pipeline.TRAIN_FEATURES + ('episode_id',)
  data = input_pipeline.read_all(source, chunk=5, features=features)
  assert len(source) % 5 and all(len(v) == len(source) for v in data.values())
  for i in range(len(source)):
    example = source[i]
    for k in features:
      np.testing.assert_array_equal(data[k][i], example[k], err_msg=f'{i}.{k}')
      assert data[k].dtype == np.asarray(example[k]).dtype, k
  # The records are parsed here, not decoded by TFDS: the parse alone gives the same rows.
  parsed = {k: np.zeros_like(v) for k, v in data.items()}
  input_pipeline._parse_into(   # pylint: disable=protected-access
      parsed, source.data_source.__getitems__(list(range(len(source)))), 0)
  for k in features:
    np.testing.assert_array_equal(parsed[k], data[k], err_msg=k)

  class Decoded:
    """A source of decoded examples alone (no serialized records): read by TFDS's decoding."""

    def __len__(self):
      return len(source)

    def __getitem__(self, i):
      return source[i]

    def __getitems__(self, indices):
      return source.__getitems__(indices)

  again = input_pipeline.read(Decoded(), [3, 0, 7], features)
  for k in features:
    np.testing.assert_array_equal(again[k], data[k][[3, 0, 7]], err_msg=k)

  # The parse serves the reads: TFDS decodes no example of them, but each call's first
  # record for the check (`deserialize_example_np`, counted apart).
  decodes, decode_all = [], type(source).__getitems__
  monkeypatch.setattr(type(source), '__getitems__',
                      lambda self, indices: decodes.append(indices) or decode_all(self, indices))
  fast = input_pipeline.read(source, [4, 1, 6], features)
  assert not decodes
  monkeypatch.undo()
  # A parse that disagrees with TFDS's decoding of the first record: TFDS decodes them all.
  real_parse = input_pipeline._parse_into   # pylint: disable=protected-access

  def wrong(out, records, start):
    real_parse(out, records, start)
    out['angle_bin'][start] += 1

  monkeypatch.setattr(input_pipeline, '_parse_into', wrong)
  monkeypatch.setattr(type(source), '__getitems__',
                      lambda self, indices: decodes.append(indices) or decode_all(self, indices))
  for got in (fast, input_pipeline.read(source, [4, 1, 6], features)):
    for k in features:
      np.testing.assert_array_equal(got[k], data[k][[4, 1, 6]], err_msg=k)
  assert decodes == [[4, 1, 6]]
  with pytest.raises(ValueError, match='index list is empty'):
    input_pipeline.read(source, [], features)


def test_far_goals_are_later_scenes_of_the_same_episode(tiny_dataset):
  """`train.goal_pokes` K: a far goal's after-image is that of a later pair of the same
  episode, 1 to K - 1 pokes on (the scene 2 to K pokes after the before-image), chained
  image by image; no-poke pairs keep their own; the choice is a pure function of the
  step."""
  config, data_dir, _ = tiny_dataset
  source = dataset.load(data_dir)['train']
  no_poke = config.data.length_bins
  goals = input_pipeline.Goals(source, 3, 0.5, no_poke, seed=0)
  examples = [source[i] for i in range(len(source))]
  where = {(int(e['episode_id']), int(e['step'])): i for i, e in enumerate(examples)}
  for i, e in enumerate(examples):        # Pair t's after-image is pair t + 1's before-image.
    later = where.get((int(e['episode_id']), int(e['step']) + 1))
    if later is not None:
      np.testing.assert_array_equal(e['image_after'], examples[later]['image_before'])
  indices = np.arange(len(source))
  far_pairs, gaps, draws = 0, set(), []
  for step in range(4):
    after = goals.after(step, indices)
    again = input_pipeline.Goals(source, 3, 0.5, no_poke, seed=0).after(step, indices)
    np.testing.assert_array_equal(after, again)
    draws.append(after)
    far = after != indices
    far_pairs += far.sum()
    for i, j in zip(indices[far], after[far]):
      a, b = examples[i], examples[j]
      assert int(a['length_bin']) != no_poke and a['episode_id'] == b['episode_id']
      gaps.add(int(b['step']) - int(a['step']))
  assert gaps == {1, 2}
  assert any((draws[0] != d).any() for d in draws[1:])
  movable = sum(int(e['length_bin']) != no_poke and int(e['step']) < 2 for e in examples)
  assert 0.3 < far_pairs / (4 * movable) < 0.7
  assert not (input_pipeline.Goals(source, 3, 0.0, no_poke, 0).after(0, indices) != indices).any()


def test_training_with_far_goals_reads_them_on_both_input_paths(tiny_dataset, tmp_path):
  """Both input paths train on the same far goals (the same losses), which change what
  training sees (the losses differ from those of a share 0, which is one-poke pairs)."""
  _, data_dir, _ = tiny_dataset

  def losses_of(name, mode, fraction):
    config = tiny_train_config(data_dir, data_on_device=mode, goal_pokes=3,
                               goal_fraction=fraction, log_every=1, num_steps=2)
    trainer.train_and_evaluate(config, tmp_path / name)
    rows = [json.loads(l) for l in (tmp_path / name / 'metrics.jsonl').read_text().splitlines()]
    train_rows = [r for r in rows if 'split' not in r]
    assert [r['step'] for r in train_rows] == [1, 2]
    return np.array([[r['loss'], r['forward_loss']] for r in train_rows])

  device, host = losses_of('device', 'device', 1.0), losses_of('host', 'host', 1.0)
  np.testing.assert_allclose(device, host, rtol=1e-4)
  one_poke = losses_of('one_poke', 'device', 0.0)
  assert np.all(np.isfinite(device)) and not np.allclose(device[0], one_poke[0], rtol=1e-4)
  with pytest.raises(ValueError, match='train.goal_pokes=0'):
    trainer.validate(tiny_train_config(data_dir, goal_pokes=0), 1)
  with pytest.raises(ValueError, match='train.goal_fraction=1.5'):
    trainer.validate(tiny_train_config(data_dir, goal_fraction=1.5), 1)


def test_forward_term_skips_far_goals():
  """With `one_poke` in the batch, L_fwd is the mean over the pairs it marks."""
  config = default.get_config('tiny')
  model = networks.make_model(config)
  params = networks.init_params(model, jax.random.PRNGKey(0))
  rng = np.random.default_rng(3)
  h, w = config.render.height, config.render.width
  batch = dict(image_before=rng.integers(0, 256, (4, h, w, 3), dtype=np.uint8),
               image_after=rng.integers(0, 256, (4, h, w, 3), dtype=np.uint8),
               location_bin=np.array([1, 2, 3, 4]), angle_bin=np.array([0, 1, 2, 3]),
               length_bin=np.array([0, 1, 2, 3]),
               poke=np.tile(np.array([0.0, 0.0, 0.5, 0.04], np.float32), (4, 1)),
               executed=np.ones(4, bool))
  loss = jax.jit(lambda b: losses.joint_loss(params, model, b, 0.1)[1]['forward_loss'])
  forward = lambda b: float(loss(b))
  marked = dict(batch, one_poke=np.array([True, True, False, False]))
  first_two = {k: v[:2] for k, v in batch.items()}
  # The unit (the after-features' mean length) is the whole batch's, so rescale by it.
  x_next = jax.jit(lambda a, b: model.apply({'params': params}, a, b,
                                            method=poke_model.PokeModel.encode_pair)[1])(
      batch['image_before'], batch['image_after'])
  norms = np.linalg.norm(np.asarray(x_next, np.float64), axis=-1)
  np.testing.assert_allclose(forward(marked) * norms.mean(),
                             forward(first_two) * norms[:2].mean(), rtol=1e-4)
  assert forward(dict(batch, one_poke=np.ones(4, bool))) == pytest.approx(forward(batch))


def test_non_finite_loss_names_the_step(tiny_dataset, tmp_path):
  _, data_dir, _ = tiny_dataset
  config = tiny_train_config(data_dir, learning_rate=1e38, grad_clip=1e38, warmup_steps=0,
                   schedule='constant')
  with pytest.raises(trainer.NonFiniteLoss, match=r'not finite at step \d+'):
    trainer.train_and_evaluate(config, tmp_path)


def test_resuming_with_a_model_that_does_not_fit_keeps_the_run(tiny_dataset, tmp_path):
  _, data_dir, _ = tiny_dataset
  config = tiny_train_config(data_dir)
  trainer.train_and_evaluate(config, tmp_path)
  written = (tmp_path / 'config.json').read_text()
  other = tiny_train_config(data_dir)
  with other.unlocked():
    other.model.inverse_hidden = 32
  with pytest.raises(ValueError, match=f'step 6 in {tmp_path} does not fit the model'):
    trainer.train_and_evaluate(other, tmp_path)
  assert (tmp_path / 'config.json').read_text() == written
  params, step = checkpoints.load_params(checkpoints.load_config(tmp_path), tmp_path,
                                         which='latest')
  assert step == 6 and params


def test_dataset_that_does_not_fit_the_model(tiny_dataset, tmp_path):
  _, data_dir, _ = tiny_dataset
  config = tiny_train_config(data_dir)
  with config.unlocked():
    config.render.height = 48
  with pytest.raises(ValueError, match='image_before'):
    trainer.train_and_evaluate(config, tmp_path)
  assert not (tmp_path / 'checkpoints').exists()


def _train_processes(data_dir, work, devices: int, processes: int = 1):
  """Runs the train entry point (tiny) as `processes` processes of `devices` CPU devices
  each; returns process 0's stdout."""
  env = subprocess_env(XLA_FLAGS=f'--xla_force_host_platform_device_count={devices}')
  args = [sys.executable, '-m', 'poke_jax.experiments.train',
          f'--config={ROOT}/poke_jax/configs/default.py:tiny', f'--workdir={work}',
          f'--config.train.data_dir={data_dir}', '--config.data.backend=mujoco',
          '--config.eval.after_training.num_episodes=0']
  if processes > 1:
    with socket.socket() as s:
      s.bind(('localhost', 0))
      port = s.getsockname()[1]
    args += ['--distributed', f'--coordinator_address=localhost:{port}',
             f'--num_processes={processes}']
  # Each process writes to files, not pipes: a pipe that is not read while another
  # process is waited on fills up, and its writer then blocks the collectives of both.
  logs = [(work.with_name(f'{work.name}.{i}.out'), work.with_name(f'{work.name}.{i}.err'))
          for i in range(processes)]
  runs = []
  for i, (out, err) in enumerate(logs):
    with out.open('w') as o, err.open('w') as e:
      runs.append(subprocess.Popen(args + ([f'--process_id={i}'] if processes > 1 else []),
                                   stdout=o, stderr=e, text=True, cwd=ROOT, env=env))
  try:
    for r in runs:
      r.wait(timeout=600)
  finally:
    for r in runs:
      r.kill()
  for r, (_, err) in zip(runs, logs):
    assert r.returncode == 0, err.read_text()[-2000:]
  return logs[0][0].read_text()


def test_one_device_and_two_processes_give_the_same_loss_as_this_host(tiny_dataset,
                                                                     tmp_path):
  """Training here, data-parallel over this host's cores as CPU devices, trains like one
  device of one process, and like 2 processes of 2 devices each (jax.distributed on CPU,
  gloo collectives)."""
  _, data_dir, _ = tiny_dataset
  # The reference trains here, with the config the entry point builds.
  config = tiny_train_config(data_dir)
  here = len(trainer.training_devices(config))
  assert here == min(len(jax.devices()), 2), here   # The tiny config's batches are even.
  trainer.train_and_evaluate(config, tmp_path / 'here')
  rows = [json.loads(l) for l in (tmp_path / 'here' / 'metrics.jsonl').read_text().splitlines()]
  losses = {'here': [r['loss'] for r in rows if 'split' not in r]}
  for devices, processes in ((1, 1), (2, 2)):
    work = tmp_path / f'd{devices}p{processes}'
    out = _train_processes(data_dir, work, devices, processes)
    summary, _ = json.JSONDecoder().raw_decode(out[out.index('{'):])
    assert (summary['devices'], summary['processes']) == (devices * processes, processes)
    rows = [json.loads(l) for l in (work / 'metrics.jsonl').read_text().splitlines()]
    losses[devices, processes] = [r['loss'] for r in rows if 'split' not in r]
    assert (work / 'checkpoints').is_dir()
  np.testing.assert_allclose(losses['here'], losses[1, 1], rtol=1e-4)
  np.testing.assert_allclose(losses['here'], losses[2, 2], rtol=1e-4)


def test_training_devices_are_the_most_that_divide_both_batch_sizes():
  """On one CPU process the trainer takes the most core devices that split both batches."""
  config = default.get_config('tiny')
  devices = jax.devices()
  assert devices[0].platform == 'cpu' and jax.process_count() == 1
  for batch, eval_batch in ((8, 4), (7, 4), (6, 3), (6, 4)):
    with config.unlocked():
      config.train.batch_size, config.train.eval_batch_size = batch, eval_batch
    n = len(trainer.training_devices(config))
    assert 1 <= n <= len(devices) and batch % n == 0 and eval_batch % n == 0
    assert all(batch % k or eval_batch % k for k in range(n + 1, len(devices) + 1))
    if len(devices) >= 2:
      assert (n >= 2) == (batch % 2 == 0 and eval_batch % 2 == 0)


_COLLECTIVE_LOOP = '''
import sys
import jax, jax.numpy as jnp, numpy as np
from jax.sharding import Mesh, NamedSharding, PartitionSpec as P
from poke_jax.training import trainer
mesh = Mesh(np.array(jax.devices()), ('d',))
def body(x, w):
  for _ in range(10):
    x = jnp.tanh(x @ w)
  return jax.lax.psum(x.sum(), 'd'), x
step = jax.jit(jax.shard_map(body, mesh=mesh, in_specs=(P('d'), P()), out_specs=(P(), P('d'))))
x = jax.device_put(jnp.ones((256, 256)), NamedSharding(mesh, P('d')))
w = jax.device_put(jnp.eye(256) * 0.5, NamedSharding(mesh, P()))
pace = trainer.Pacer()
for _ in range(300):
  s, x = step(x, w)
  pace(s)
print(len(jax.devices()), float(s))
'''


def test_paced_steps_with_an_all_reduce_run_on_cpu_devices():
  """300 short data-parallel steps with an all-reduce, dispatched through `trainer.Pacer`
  on 2 CPU devices, finish. Dispatched without it (the same loop, jaxlib 0.10.2, 2 cores)
  they abort with a rendezvous "Termination timeout"."""
  env = dict(os.environ, JAX_PLATFORMS='cpu',
             XLA_FLAGS='--xla_force_host_platform_device_count=2 '
             '--xla_cpu_collective_call_terminate_timeout_seconds=10')
  run = subprocess.run([sys.executable, '-c', _COLLECTIVE_LOOP], capture_output=True,
                       text=True, cwd=ROOT, env=env, timeout=300)
  assert run.returncode == 0, run.stderr[-2000:]
  devices, total = run.stdout.split()
  assert devices == '2' and np.isfinite(float(total))


def test_a_partial_validation_spreads_its_batches_over_the_split():
  whole = trainer.validation_batches(100, 8)
  assert whole == [range(8 * i, 8 * i + 8) for i in range(12)]
  assert trainer.validation_batches(100, 8, 12) == whole == trainer.validation_batches(100, 8, 50)
  spread = trainer.validation_batches(100, 8, 3)
  assert [r.start for r in spread] == [0, 46, 92] and spread[-1].stop == 100
  one = trainer.validation_batches(100, 8, 1)
  assert one == [range(0, 8)]
  assert trainer.validation_batches(5, 8) == []
