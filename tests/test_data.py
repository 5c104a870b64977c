"""Poke data synthesis: sampler, labels, backend agreement, the TFDS dataset, bad input."""

import dataclasses
import os
import re
import subprocess
import sys
import tempfile

import cv2
import jax
import jax.numpy as jnp
import numpy as np
import pytest
from array_record.python import array_record_data_source

from conftest import BATCH, ROOT
from conftest import run_entry_point
from conftest import subprocess_env
from poke_jax import prefetch
from poke_jax.configs import default
from poke_jax.data import collect
from poke_jax.data import dataset
from poke_jax.data import labels
from poke_jax.data import shards
from poke_jax.sim import batched
from poke_jax.sim import cpu_physics
from poke_jax.sim import world as world_lib

TINY = f'--config={ROOT}/poke_jax/configs/default.py:tiny'


def test_step_count_of_lockstep_and_free_batches():
  """A lockstep batch (MJX) computes its slowest world's steps for every world; a batch of
  free worlds (the C engine) computes each world's own; only the worlds with work count as
  needed."""
  count = collect.StepCount()
  count.add(np.array([10, 4, 7]), np.array([True, False, True]), lockstep=True)
  assert (count.stepped, count.needed) == (30, 17)
  count.add(np.array([5, 3]), np.array([True, True]), lockstep=False)
  assert (count.stepped, count.needed) == (38, 25)
  assert count.share() == pytest.approx(25 / 38)
  assert collect.StepCount().share() == 0.0


def test_label_bins():
  bins = labels.Bins(length_range=(0.04, 0.12))
  assert int(labels.location_bin(bins, jnp.array([0.0, 0.0]), 64, 64)) == 0
  assert int(labels.location_bin(bins, jnp.array([63.0, 63.0]), 64, 64)) == 399
  assert int(labels.location_bin(bins, jnp.array([3.3, 40.0]), 64, 64)) == 1 * 20 + 12
  assert int(labels.angle_bin(bins, jnp.array(2 * np.pi - 1e-4))) == 35
  assert int(labels.angle_bin(bins, jnp.array(-0.01))) == 35
  assert int(labels.length_bin(bins, jnp.array(0.04))) == 0
  assert int(labels.length_bin(bins, jnp.array(0.1199))) == 9
  assert bins.no_poke == 10
  index = jnp.arange(400)
  centres = labels.location_centre(bins, index, 64, 64)
  np.testing.assert_array_equal(labels.location_bin(bins, centres, 64, 64), index)
  np.testing.assert_array_equal(labels.angle_bin(bins, labels.angle_centre(bins, jnp.arange(36))),
                                np.arange(36))
  np.testing.assert_array_equal(
      labels.length_bin(bins, labels.length_centre(bins, jnp.arange(10))), np.arange(10))


def test_sampler_pokes_object_pixels(world, fns):
  state = fns['reset'](jax.random.split(jax.random.key(11), BATCH))
  frame = fns['render'](state)
  keys = jax.random.split(jax.random.key(12), BATCH)
  action, pixel, found = jax.jit(jax.vmap(lambda f, k: collect.sample_poke(world, f, k)))(
      frame, keys)
  assert np.all(np.asarray(found))
  r, c = np.asarray(pixel, int).T
  ids = np.asarray(frame.object_id)[np.arange(BATCH), r, c]
  assert np.all(ids >= 0)
  # p lies on the object seen at that pixel, within its footprint radius.
  pos, _ = fns['pose'](state)
  centre = np.asarray(pos)[np.arange(BATCH), ids, :2]
  gap = np.linalg.norm(np.asarray(action)[:, :2] - centre, axis=1)
  assert np.all(gap <= world.object_radius[ids] + 1e-3)
  lo, hi = world.config.poke_length
  assert np.all((np.asarray(action)[:, 3] >= lo) & (np.asarray(action)[:, 3] <= hi))


def _assert_same_motion(dm, dc):
  """Object displacements [M, 2] of two physics runs of the same pokes: mean displacement
  within 15%, directions consistent (the issue's agreement criterion)."""
  mean_m, mean_c = np.linalg.norm(dm, axis=1).mean(), np.linalg.norm(dc, axis=1).mean()
  assert mean_m > 0.01
  assert abs(mean_c - mean_m) / mean_m < 0.15, (mean_m, mean_c)
  both = (np.linalg.norm(dm, axis=1) > 0.01) & (np.linalg.norm(dc, axis=1) > 0.01)
  cos = np.sum(dm[both] * dc[both], 1) / np.linalg.norm(dm[both], axis=1) / np.linalg.norm(dc[both], axis=1)
  assert both.sum() >= 8 and np.mean(cos > 0.7) > 0.8, cos


def test_backends_agree(world, fns):
  """Same initial states and pokes (mjx vs the C engine): mean displacement within 15%,
  same directions."""
  physics = cpu_physics.CpuPhysics(world)
  key = jax.random.key(21)
  moved_mjx, moved_c = [], []
  for round_ in range(2):
    state = fns['reset'](jax.random.split(jax.random.fold_in(key, round_), BATCH))
    action = fns['random_pokes'](state, jax.random.fold_in(key, 100 + round_))
    mask = np.asarray(state.object_mask)
    cpu = cpu_physics.CpuState(np.asarray(state.data.qpos, np.float64),
                               np.asarray(state.data.qvel, np.float64), mask, None)
    before = np.asarray(fns['pose'](state)[0])[..., :2]
    after_mjx = np.asarray(fns['pose'](fns['poke'](state, action))[0])[..., :2]
    after_c = physics.object_pose(physics.poke(cpu, action))[0][..., :2]
    moved_mjx.append((after_mjx - before)[mask])
    moved_c.append((after_c - before)[mask])
  _assert_same_motion(np.concatenate(moved_mjx), np.concatenate(moved_c))


@pytest.mark.usefixtures('warp_cpu_kernels')
def test_warp_kernels_agree_with_jax_kernels(fns, tiny_config):
  """MJX's Warp implementation (run here on the CPU) against its JAX one: the same scenes
  (settled by each) and pokes, the same criterion as the two backends'."""
  warp_fns = batched.jitted(world_lib.PokeWorld(tiny_config.sim, tiny_config.render, 0, 'warp'))
  key = jax.random.key(22)
  moved, moved_warp = [], []
  for round_ in range(2):
    keys = jax.random.split(jax.random.fold_in(key, round_), BATCH)
    state, state_warp = fns['reset'](keys), warp_fns['reset'](keys)
    mask = np.asarray(state.object_mask)
    np.testing.assert_array_equal(mask, np.asarray(state_warp.object_mask))
    action = fns['random_pokes'](state, jax.random.fold_in(key, 100 + round_))
    for f, s, out in ((fns, state, moved), (warp_fns, state_warp, moved_warp)):
      before = np.asarray(f['pose'](s)[0])[..., :2]
      after = np.asarray(f['pose'](f['poke'](s, action))[0])[..., :2]
      out.append((after - before)[mask])
  _assert_same_motion(np.concatenate(moved), np.concatenate(moved_warp))


def test_c_engine_reset_matches_mjx_layout(world, fns):
  keys = jax.random.split(jax.random.key(31), BATCH)
  physics = cpu_physics.CpuPhysics(world)
  c_state, mjx_state = physics.reset(keys), fns['reset'](keys)
  np.testing.assert_array_equal(c_state.object_mask, np.asarray(mjx_state.object_mask))
  mask = c_state.object_mask
  diff = physics.object_pose(c_state)[0] - np.asarray(fns['pose'](mjx_state)[0])
  assert np.abs(diff[mask]).max() < 2e-3


@pytest.mark.parametrize('backend', ['mujoco', pytest.param('mjx', marks=pytest.mark.slow)])
def test_a_diverged_poke_becomes_a_step_without_a_poke(backend, tmp_path, monkeypatch):
  """Either backend leaves a diverged world diverged (the C engine runs with MuJoCo's
  automatic reset to the model's initial positions off), and the collector undoes that
  world's poke: its step becomes one that executes no poke, labelled no-poke, while the
  other world's poke stands and the episode goes on. World 0's first object flies at 1e30
  m/s into its first poke, which overflows its physics (MuJoCo logs its warning to
  MUJOCO_LOG.TXT, here in tmp_path)."""
  monkeypatch.chdir(tmp_path)
  config = default.get_config('tiny')
  config.data.no_poke_fraction = 0.0
  collector = collect.Collector(config, 0, backend)
  real_poke, calls = collector.backend.poke, []
  def flinging_poke(state, actions, skip, *placing):
    if not calls:
      dof = collector.world.dof_adr[int(np.argmax(np.asarray(state.object_mask)[0]))]
      if backend == 'mujoco':
        qvel = state.qvel.copy()
        qvel[0, dof] = 1e30
        state = dataclasses.replace(state, qvel=qvel)
      else:
        state = state.replace(data=state.data.replace(
            qvel=state.data.qvel.at[0, dof].set(1e30)))
    calls.append(state)
    return real_poke(state, actions, skip, *placing)
  collector.backend.poke = flinging_poke
  examples = {(int(ex['episode_id']), int(ex['step'])): ex
              for ex in collector.episodes(np.array([0, 1]))}
  assert collector.diverged == 1
  flung, other = examples[0, 0], examples[1, 0]
  assert not flung['executed'] and flung['no_poke']
  assert flung['length_bin'] == labels.Bins.from_config(config).no_poke
  m = flung['object_mask']
  shift = np.linalg.norm(flung['object_pos_after'] - flung['object_pos_before'], axis=-1)[m]
  assert np.isfinite(shift).all() and shift.max() < config.data.no_poke_distance
  assert other['executed'] and examples[0, 1]['executed']
  assert all(np.isfinite(ex['object_pos_after']).all() for ex in examples.values())


def test_dataset_loads_with_all_features(tiny_dataset):
  config, data_dir, summary = tiny_dataset
  assert 'pairs/s' in summary and '% of pokes moved' in summary
  split = re.search(r'in ([\d.]+) s, .*\nsimulation ([\d.]+) s \([\d.]+ pairs/s\), of which '
                    r'([\d.]+) s making (\d+) program\(s\).*; writing ([\d.]+) s '
                    r'\([\d.]+ pairs/s\), waiting ([\d.]+) s', summary)
  assert split, summary
  builder, simulation, making, _, writing, waiting = map(float, split.groups())
  # One decimal each: the parts within 0.1 s (0.2 s for a sum) of what holds them.
  assert 0 < simulation <= builder + 0.1 and 0 <= making <= simulation + 0.1
  assert abs(writing + waiting - builder) <= 0.2
  sources = dataset.load(data_dir)
  splits = dataset.episode_splits(config)
  assert set(sources) == set(dataset.SPLITS)
  episodes = {}
  for name, source in sources.items():
    assert len(source) == len(splits[name]) * config.data.pokes_per_episode
    episodes[name] = {int(source[i]['episode_id']) for i in range(len(source))}
  assert not episodes['train'] & episodes['test'] and not episodes['train'] & episodes['validation']
  ex = sources['train'][0]
  h, w, k = config.render.height, config.render.width, config.sim.num_objects
  shapes = dict(image_before=(h, w, 3), image_after=(h, w, 3), poke=(4,), poke_pixel=(2,),
                object_pos_before=(k, 3), object_pos_after=(k, 3), object_quat_before=(k, 4),
                object_quat_after=(k, 4), object_id=(k,), object_mask=(k,))
  for name, shape in shapes.items():
    assert np.shape(ex[name]) == shape, name
  for name in ('location_bin', 'angle_bin', 'length_bin', 'episode_id', 'step'):
    assert np.ndim(ex[name]) == 0, name
  assert ex['image_before'].dtype == np.uint8


def test_dataset_pairs_chain_and_no_pokes(tiny_dataset):
  config, data_dir, _ = tiny_dataset
  source = dataset.load(data_dir)['train']
  examples = [source[i] for i in range(len(source))]
  by_step = {(int(e['episode_id']), int(e['step'])): e for e in examples}
  chained = 0
  for (episode, step), e in by_step.items():
    if (episode, step + 1) in by_step:
      np.testing.assert_array_equal(e['image_after'], by_step[episode, step + 1]['image_before'])
      np.testing.assert_array_equal(e['object_pos_after'],
                                    by_step[episode, step + 1]['object_pos_before'])
      chained += 1
  assert chained == len(examples) - len({e['episode_id'] for e in examples})
  shift = lambda e: collect.largest_shift(e['object_pos_before'][None],
                                          e['object_pos_after'][None], e['object_mask'][None])[0]
  tolerance = config.data.no_poke_distance
  no_pokes = [e for e in examples if e['no_poke']]
  assert no_pokes, 'tiny config should produce some no-poke pairs'
  for e in no_pokes:   # Nothing moved as far as the tolerance: the scene matches.
    assert e['length_bin'] == config.data.length_bins and shift(e) < tolerance
  skipped = [e for e in examples if not e['executed']]
  assert skipped and all(e['no_poke'] for e in skipped)
  # Most steps that poke nothing place the scene again, slightly moved: not the same image.
  replaced = [e for e in skipped if shift(e) > 0]
  assert len(replaced) >= len(skipped) / 2
  assert all(np.any(e['image_before'] != e['image_after']) for e in replaced)
  pokes = [e for e in examples if not e['no_poke']]
  assert pokes and all(e['executed'] and shift(e) >= tolerance for e in pokes)
  assert all(0 <= e['length_bin'] < config.data.length_bins for e in pokes)
  assert all(0 <= e['location_bin'] < 400 and 0 <= e['angle_bin'] < 36 for e in pokes)
  for e in examples:
    m = e['object_mask']
    assert m[0] and np.all(e['object_id'][m] >= 0) and np.all(e['object_id'][~m] == -1)


def test_same_config_same_dataset_whatever_the_compression_and_writers(tiny_dataset, tmp_path,
                                                                     monkeypatch):
  """zstd:3 shards written by two writer processes hold the records of the fixture's
  zstd:1 shards, written in the writing thread, in every split and order."""
  config, data_dir, _ = tiny_dataset
  assert config.data.compression == 'zstd:1'
  assert shards.auto_processes(config.data.writers) == 0 or os.cpu_count() >= 8
  scratch, again = tmp_path / 'scratch', tmp_path / 'data'
  scratch.mkdir()
  monkeypatch.setattr(tempfile, 'tempdir', str(scratch))   # The process's temporary dir.
  zstd = config.copy_and_resolve_references()
  zstd.data.compression = 'zstd:3'
  zstd.data.writers = 2
  summary = dataset.generate(zstd, again)
  assert 'writing in 2 processes' in summary
  assert not list(scratch.iterdir())   # The build leaves nothing behind there.
  for split, a in dataset.load(data_dir).items():
    b = dataset.load(again)[split]
    assert len(a) == len(b) > 0
    for i in range(len(a)):
      for key in a[i]:
        np.testing.assert_array_equal(a[i][key], b[i][key], err_msg=f'{split} {i} {key}')
  assert 'already complete' in dataset.generate(config, again)
  # The builder writes its shards with the config's compression.
  writer = dataset.builder(zstd, again)._example_writer()   # pylint: disable=protected-access
  assert writer.options == 'group_size:1,zstd:3'
  records = [bytes((np.arange(20_000) % 7).astype(np.uint8)) for _ in range(50)]  # 1 MB
  sizes = {}
  for compression in ('uncompressed', 'zstd:1', 'zstd:3'):
    path = tmp_path / f'{compression}.array_record'
    dataset.CompressedExampleWriter(compression).write(path, enumerate(records))
    sizes[compression] = path.stat().st_size
    assert array_record_data_source.ArrayRecordDataSource([str(path)]).__getitems__(
        list(range(len(records)))) == records
  assert sizes['zstd:3'] <= sizes['zstd:1'] < sizes['uncompressed'] / 4   # 64 KB blocks


def test_writer_processes():
  assert [shards.auto_processes(-1, cpus) for cpus in (1, 2, 4, 8, 16, 64)] == [0, 0, 0, 4, 8, 8]
  assert shards.auto_processes(3, 2) == 3 and shards.auto_processes(0, 64) == 0
  config = default.get_config('tiny')
  config.data.writers = -2
  with pytest.raises(ValueError, match='data.writers=-2'):
    dataset.validate(config)
  config.data.writers = 0
  config.data.concurrent_pools = 0
  with pytest.raises(ValueError, match='data.concurrent_pools=0'):
    dataset.validate(config)
  config.data.backend, config.data.mjx_impl, config.data.concurrent_pools = 'mjx', 'warp', 2
  with pytest.raises(ValueError, match="concurrent_pools=2 with MJX's Warp kernels"):
    dataset.validate(config)


def test_different_config_is_refused(tiny_dataset):
  config, data_dir, _ = tiny_dataset
  info = data_dir / dataset.NAME / str(dataset.PokeDataset.VERSION) / 'dataset_info.json'
  before = info.read_bytes()
  other = default.get_config('tiny')
  with other.unlocked():
    other.data.backend = 'mujoco'
    other.seed = 7
  with pytest.raises(FileExistsError, match='different config'):
    dataset.generate(other, data_dir)
  assert info.read_bytes() == before


def test_incomplete_generation_is_not_loaded(tmp_path):
  junk = tmp_path / dataset.NAME / f'incomplete.ABC123_{dataset.PokeDataset.VERSION}'
  junk.mkdir(parents=True)
  (junk / 'poke_dataset-train.array_record-00000-of-00001').write_bytes(b'half')
  config = default.get_config('tiny')
  with config.unlocked():
    config.data.backend = 'mujoco'
  assert not dataset.check_existing(config, tmp_path)
  with pytest.raises(Exception):
    dataset.load(tmp_path)
  dataset.generate(config, tmp_path)  # Rebuilds, and clears the leftover.
  assert not junk.exists()
  assert len(dataset.load(tmp_path)['train']) > 0


def _generate(*args):
  return run_entry_point('generate', TINY, *args)


@pytest.mark.parametrize('flag, message', [
    ('--config.data.num_pokes=0', 'data.num_pokes=0'),
    ('--config.sim.objects=cube,teapot', 'teapot'),
    ('--config.render.height=8', 'image size 8x32'),
    ('--config.data.backend=bullet', "unknown data.backend 'bullet'"),
    ('--config.data.compression=lz4', "unknown data.compression 'lz4'"),
    ('--config.data.compression=zstd:40', "unknown data.compression 'zstd:40'"),
])
def test_generate_bad_input(tmp_path, flag, message):
  result = _generate(flag, '--workdir', str(tmp_path / 'w'))
  assert result.returncode == 1, result.stderr[-1000:]
  [line] = [l for l in result.stderr.splitlines() if l.startswith('error:')]
  assert message in line
  assert not (tmp_path / 'w' / 'data' / dataset.NAME).exists()


def test_generate_unwritable_workdir(tmp_path):
  blocker = tmp_path / 'file'
  blocker.write_text('keep me')
  result = _generate('--workdir', str(blocker / 'w'))
  assert result.returncode == 1
  [line] = [l for l in result.stderr.splitlines() if l.startswith('error:')]
  assert line.startswith(f'error: cannot create workdir {blocker / "w"}')
  assert blocker.read_text() == 'keep me'


def test_show_data_writes_pictures(tiny_dataset, tmp_path):
  _, data_dir, _ = tiny_dataset
  (tmp_path / 'data').symlink_to(data_dir)
  env = subprocess_env()
  result = subprocess.run([sys.executable, '-m', 'poke_jax.experiments.show_data', '--workdir',
                           str(tmp_path), '--num_pairs', '6'],
                          capture_output=True, text=True, cwd=ROOT, env=env, timeout=600)
  assert result.returncode == 0, result.stderr[-2000:]
  pairs = cv2.imread(str(tmp_path / 'data_train_pairs.png'))
  hist = cv2.imread(str(tmp_path / 'data_train_histograms.png'))
  assert pairs is not None and pairs.shape[0] > 3 * 64 and pairs.std() > 10
  assert hist is not None and hist.std() > 10


def test_show_data_without_dataset(tmp_path):
  result = subprocess.run([sys.executable, '-m', 'poke_jax.experiments.show_data', '--workdir',
                           str(tmp_path)], capture_output=True, text=True, cwd=ROOT, timeout=600)
  assert result.returncode == 1
  assert 'no complete poke dataset' in result.stderr
  # A dataset of another version is named as such: this code does not read it.
  old = tmp_path / 'data' / dataset.NAME / '1.3.0'
  old.mkdir(parents=True)
  (old / 'dataset_info.json').write_text('{}')
  assert dataset.other_versions(tmp_path / 'data') == ['1.3.0']
  reads = re.escape(str(dataset.PokeDataset.VERSION))
  with pytest.raises(FileNotFoundError, match=rf'holds poke_dataset version 1\.3\.0, and this code '
                     rf'reads {reads}: run generate again'):
    dataset.stored_config(tmp_path / 'data')


def test_shards_hold_the_pairs_in_the_order_they_are_made(tmp_path, monkeypatch):
  """Two object pools in batches of 4 episodes, simulated side by side: the pools take turns
  batch by batch, each split's pairs are stored in that order over the shards
  `shard_sizes` gives, and nothing imports TensorFlow."""
  config = default.get_config('tiny')
  with config.unlocked():
    config.data.backend = 'mujoco'
    config.data.batch_size = 4
    config.sim.pool_size = 2          # cube, block | can, hammer
  assert dataset.concurrent_pools(config) == 1   # The default: one at a time.
  config.data.concurrent_pools = 2
  pair_bytes = 2 * 3 * config.render.height * config.render.width
  monkeypatch.setattr(dataset, 'SHARD_BYTES', 5 * pair_bytes)   # 5 pairs a shard at most
  assert '2 pools side by side' in dataset.generate(config, tmp_path)
  assert 'tensorflow' not in sys.modules
  splits, per_episode = dataset.episode_splits(config), config.data.pokes_per_episode
  made = []   # (episode, step) in the order they are made: pool 0's batch, pool 1's, ...,
  ids = np.sort(np.concatenate(list(splits.values())))   # each batch step by step.
  by_pool = [ids[ids % 2 == pool] for pool in range(2)]
  for turn in range(max(len(p) for p in by_pool) // 4 + 1):
    for pool_ids in by_pool:
      made += [(int(e), s) for s in range(per_episode) for e in pool_ids[4 * turn:4 * turn + 4]]
  version_dir = tmp_path / dataset.NAME / str(dataset.PokeDataset.VERSION)
  for name, source in dataset.load(tmp_path).items():
    split_ids = set(splits[name].tolist())
    want = [(e, s) for e, s in made if e in split_ids]
    got = [(int(source[i]['episode_id']), int(source[i]['step'])) for i in range(len(source))]
    assert got == want, name
    assert [int(source[i]['pool']) for i in range(len(source))] == [e % 2 for e, _ in want]
    sizes = dataset.shard_sizes(config, len(want))
    assert max(sizes) <= 5 and sum(sizes) == len(want)
    assert len(list(version_dir.glob(f'{dataset.NAME}-{name}.array_record-*'))) == len(sizes)
  train_pools = [e % 2 for e, _ in made if e in set(splits['train'].tolist())]
  assert set(train_pools[:len(train_pools) // 2]) == {0, 1}   # Both pools in each half.


@pytest.mark.slow
def test_mjx_generation_sharded_over_four_devices_matches_one(tmp_path):
  """`generate` with the mjx backend spreads worlds over all local devices (batches padded
  to a multiple of the device count) and writes the same dataset as on one device, up to
  floating-point rounding of the physics (other per-device batch shapes vectorize
  differently), which contact dynamics amplify over an episode's pokes."""
  sources = {}
  for devices in (1, 4):
    env = subprocess_env(XLA_FLAGS=f'--xla_force_host_platform_device_count={devices}')
    work = tmp_path / f'd{devices}'
    result = subprocess.run(
        [sys.executable, '-m', 'poke_jax.experiments.generate',
         f'--config={ROOT}/poke_jax/configs/default.py:tiny', f'--workdir={work}',
         '--config.data.backend=mjx', '--config.data.num_pokes=30',
         '--config.data.batch_size=6'],
        capture_output=True, text=True, cwd=ROOT, env=env, timeout=900)
    assert result.returncode == 0, result.stderr[-2000:]
    assert f'{devices} device' in result.stdout, result.stdout[-1000:]
    sources[devices] = dataset.load(work / 'data')
  same_location = []
  for split, one in sources[1].items():
    four = sources[4][split]
    assert len(one) == len(four) > 0
    for i in range(len(one)):
      a, b = one[i], four[i]
      for name in ('episode_id', 'step', 'angle_bin', 'length_bin'):
        np.testing.assert_array_equal(a[name], b[name], err_msg=f'{split}[{i}].{name}')
      np.testing.assert_array_equal(a['poke'][2:], b['poke'][2:])   # theta, length
      if a['step'] == 0:
        np.testing.assert_allclose(a['object_pos_before'], b['object_pos_before'], atol=1e-3)
      same_location.append(a['location_bin'] == b['location_bin'])
  assert np.mean(same_location) >= 0.75


def test_background_iterator_keeps_order_raises_and_stops():
  """`prefetch.Background` (the generator's simulation thread, the trainer's batches):
  items in order, the producer's exception raised where it occurred, `close` ending an
  endless producer."""
  assert list(prefetch.Background(iter(range(50)), depth=3)) == list(range(50))

  def failing():
    yield 1
    raise RuntimeError('simulation failed')
  items = prefetch.Background(failing())
  assert next(items) == 1
  with pytest.raises(RuntimeError, match='simulation failed'):
    next(items)

  made = []
  def endless():
    while True:
      made.append(len(made))
      yield made[-1]
  items = prefetch.Background(endless(), depth=2)
  assert [next(items) for _ in range(5)] == list(range(5))
  items.close()
  assert not items.running and len(made) <= 5 + 3
  with pytest.raises(ValueError, match='depth 0'):
    prefetch.Background(iter(()), depth=0)
