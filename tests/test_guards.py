"""Runs that cannot be corrupted: workdir locks, finite and verified checkpoints, and the
cleanup of a dataset the disk could not hold."""

import json
import pathlib
import subprocess
import sys

import jax
import numpy as np
import orbax.checkpoint as ocp
import pytest

from conftest import ROOT
from conftest import run_entry_point
from conftest import tiny_train_config
from poke_jax import checkpointing
from poke_jax import locks
from poke_jax.configs import default
from poke_jax.data import dataset
from poke_jax.evaluation import checkpoints
from poke_jax.training import trainer

HOLD = """
import sys, time
from poke_jax import locks
with locks.hold(sys.argv[1], 'train'):
  print('held', flush=True)
  time.sleep(120)
"""


def _holder(workdir):
  """A process holding `workdir`'s lock (started and holding when this returns)."""
  proc = subprocess.Popen([sys.executable, '-c', HOLD, str(workdir)], stdout=subprocess.PIPE,
                          text=True, cwd=ROOT)
  assert proc.stdout.readline().strip() == 'held'
  return proc


def test_a_held_workdir_is_refused_and_a_dead_holder_frees_it(tiny_dataset, tmp_path):
  _, data_dir, _ = tiny_dataset
  proc = _holder(tmp_path)
  try:
    with pytest.raises(locks.WorkdirBusy, match=f'in use by train \\(pid {proc.pid} on '):
      trainer.train_and_evaluate(tiny_train_config(data_dir), tmp_path)
    with pytest.raises(locks.WorkdirBusy):
      dataset.generate(tiny_train_config(data_dir), tmp_path)
    assert not (tmp_path / 'checkpoints').exists() and not (tmp_path / 'metrics.jsonl').exists()
  finally:
    proc.kill()
    proc.wait()
  # The killed holder's lock file is left behind, naming it, but holds nothing.
  assert locks.holder(tmp_path)['pid'] == proc.pid
  with locks.hold(tmp_path, 'test'):
    with locks.hold(tmp_path, 'nested'):   # Re-entrant within a process.
      assert locks.holder(tmp_path)['what'] == 'test'
  assert locks.holder(tmp_path) == {}


def test_train_entry_point_on_a_held_workdir_is_one_line(tmp_path):
  proc = _holder(tmp_path)
  try:
    result = run_entry_point('train', f'--config={ROOT}/poke_jax/configs/default.py:tiny',
                             f'--workdir={tmp_path}')
  finally:
    proc.kill()
    proc.wait()
  assert result.returncode == 1
  [line] = result.stderr.strip().splitlines()
  assert line.startswith(f'error: {tmp_path} is in use by train (pid {proc.pid}')


def test_non_finite_parameters_are_never_checkpointed(tiny_dataset, tmp_path):
  _, data_dir, _ = tiny_dataset
  config = tiny_train_config(data_dir, learning_rate=float('nan'), warmup_steps=0,
                             schedule='constant')
  with pytest.raises(trainer.NonFiniteLoss, match='after step 1: not checkpointed'):
    trainer.train_and_evaluate(config, tmp_path)
  assert not list((tmp_path / 'checkpoints').iterdir())   # Nor any orbax temporary.


def test_evaluate_refuses_non_finite_parameters(tmp_path):
  config = default.get_config('tiny')
  state = trainer.create_train_state(config, jax.random.PRNGKey(0))
  state = state.replace(params=jax.tree_util.tree_map(lambda x: x * np.nan, state.params))
  with ocp.CheckpointManager((tmp_path / 'checkpoints').absolute()) as manager:
    manager.save(1, args=ocp.args.StandardSave(state))
  (tmp_path / 'config.json').write_text(config.to_json())
  with pytest.raises(ValueError, match=f'step 1 in {tmp_path} are not finite'):
    checkpoints.load_params(config, tmp_path)


def test_path_and_order_digests_are_both_checked(tmp_path):
  """Checkpoints carry path digests (alike for a TrainState and the dict it is stored
  as) or order digests (in the saved pytree's leaf order): restoring checks either."""
  config = default.get_config('tiny')
  state = trainer.create_train_state(config, jax.random.PRNGKey(0))
  moved = state.replace(step=state.step + 1)
  for digest in (checkpointing.digest, checkpointing.order_digest):
    assert checkpointing.matches(state, digest(state))
    assert not checkpointing.matches(moved, digest(state))
  assert checkpointing.digest(state).startswith(checkpointing.PATH_DIGEST)
  assert checkpointing.matches(state, None)
  with ocp.CheckpointManager((tmp_path / 'checkpoints').absolute()) as manager:
    manager.save(1, args=ocp.args.StandardSave(state))
    manager.wait_until_finished()
    for digest in (checkpointing.digest, checkpointing.order_digest):
      checkpointing.restore(manager, 1, state, tmp_path, 'this config',
                            expected_digest=digest(state))
      with pytest.raises(checkpointing.CorruptCheckpoint, match='step 1 .* is corrupt'):
        checkpointing.restore(manager, 1, state, tmp_path, 'this config',
                              expected_digest=digest(moved))
    # The parameters alone, the rest restored in its stored layout: path digests checked.
    params = checkpointing.restore(manager, 1, state.params, tmp_path, 'this config',
                                   expected_digest=checkpointing.digest(state), part='params')
    assert checkpointing.digest(params) == checkpointing.digest(state.params)
    with pytest.raises(checkpointing.CorruptCheckpoint, match='is corrupt'):
      checkpointing.restore(manager, 1, state.params, tmp_path, 'this config',
                            expected_digest=checkpointing.digest(moved), part='params')


def _biggest_file(directory: pathlib.Path) -> pathlib.Path:
  return max((p for p in directory.rglob('*') if p.is_file()), key=lambda p: p.stat().st_size)


def test_corrupt_checkpoints_are_detected_and_training_falls_back(tiny_dataset, tmp_path,
                                                                  capsys):
  _, data_dir, _ = tiny_dataset
  config = tiny_train_config(data_dir, best_metric='')
  trainer.train_and_evaluate(config, tmp_path)
  digests = json.loads((tmp_path / checkpointing.DIGESTS_FILE).read_text())
  assert sorted(map(int, digests)) == [2, 4, 6]
  # Random bytes inside the latest checkpoint's largest chunk: caught by the digest where
  # the chunk still decodes, by the reader where it is a compressed one.
  chunk = _biggest_file(tmp_path / 'checkpoints' / '6')
  data = bytearray(chunk.read_bytes())
  middle = len(data) // 2
  data[middle:middle + 4096] = np.random.default_rng(0).bytes(len(data[middle:middle + 4096]))
  chunk.write_bytes(bytes(data))
  with pytest.raises(checkpointing.CorruptCheckpoint,
                     match=f'step 6 in {tmp_path} (is corrupt|cannot be read)'):
    checkpoints.load_params(config, tmp_path, which='latest')
  # A truncated chunk in the one before it.
  chunk = _biggest_file(tmp_path / 'checkpoints' / '4')
  chunk.write_bytes(chunk.read_bytes()[:100])
  with pytest.raises(checkpointing.CorruptCheckpoint, match=f'step 4 in {tmp_path}'):
    checkpoints.load_params(config, tmp_path, step=4, which='latest')
  capsys.readouterr()
  summary = trainer.train_and_evaluate(config, tmp_path)
  out = capsys.readouterr().out
  assert 'step 6' in out and 'step 4' in out and 'resumed from step 2' in out
  assert summary['step'] == 6
  assert sorted(p.name for p in (tmp_path / 'corrupt_checkpoints').iterdir()) == ['4', '6']
  # Training is deterministic: the retrained step 6 is the one that was corrupted.
  assert json.loads((tmp_path / checkpointing.DIGESTS_FILE).read_text())['6'] == digests['6']
  params, step = checkpoints.load_params(config, tmp_path, which='latest')
  assert step == 6 and checkpointing.all_finite(params)


def test_a_full_disk_leaves_no_partial_dataset(tmp_path, monkeypatch):
  config = default.get_config('tiny')
  with config.unlocked():
    config.data.backend = 'mujoco'

  def fill_disk(self, *args, **kwargs):
    (tmp_path / dataset.NAME / f'incomplete.X_{dataset.PokeDataset.VERSION}').mkdir(parents=True)
    raise RuntimeError('array_record writer: No space left on device')

  monkeypatch.setattr(dataset.PokeDataset, 'download_and_prepare', fill_disk)
  with pytest.raises(OSError, match=f'no space left on the device of {tmp_path}'):
    dataset.generate(config, tmp_path)
  assert not list((tmp_path / dataset.NAME).iterdir())


def test_resuming_with_another_config_is_refused_unless_asked(tiny_dataset, tmp_path):
  _, data_dir, _ = tiny_dataset
  # The first run's config is the tiny one, whose training step the other tests compile.
  config = tiny_train_config(data_dir)
  assert config.train.num_steps == 6
  trainer.train_and_evaluate(config, tmp_path)
  written = (tmp_path / 'config.json').read_text()
  other = tiny_train_config(data_dir, num_steps=8, learning_rate=5e-4)
  with pytest.raises(ValueError, match=r"another config \(train.learning_rate 0.001 -> 0.0005, "
                                       r"train.num_steps 6 -> 8\)"):
    trainer.train_and_evaluate(other, tmp_path)
  assert (tmp_path / 'config.json').read_text() == written
  with other.unlocked():
    other.train.resume_with_changes = True
  assert trainer.train_and_evaluate(other, tmp_path)['step'] == 8
  [record] = [json.loads(l) for l in (tmp_path / trainer.CHANGES_FILE).read_text().splitlines()]
  assert record == dict(step=6, changes={'train.learning_rate': [0.001, 0.0005],
                                         'train.num_steps': [6, 8]})
  assert json.loads((tmp_path / 'config.json').read_text())['train']['num_steps'] == 8


def test_a_run_older_than_a_config_field_resumes_as_it_was_trained(tmp_path):
  """A config.json written before the fields of `trainer.ADDED_FIELDS` existed reads as
  their values then: a config at those values is no change, another value of one is."""
  config = default.get_config('tiny')
  stored = json.loads(config.to_json_best_effort())
  del stored['model']['conv1']   # The newest of them, by name: it must be listed.
  for field, value in trainer.ADDED_FIELDS.items():
    section, name = field.split('.')
    stored[section].pop(name, None)
    config[section][name] = value
  (tmp_path / 'config.json').write_text(json.dumps(stored))
  assert trainer._config_changes(config, tmp_path) == {}   # pylint: disable=protected-access
  config.model.conv1 = 'space_to_depth'
  with pytest.raises(ValueError, match=r"model.conv1 'direct' -> 'space_to_depth'"):
    trainer._config_changes(config, tmp_path)   # pylint: disable=protected-access


def test_train_entry_point_resume_that_does_not_fit_is_one_line(tiny_dataset, tmp_path):
  _, data_dir, _ = tiny_dataset
  trainer.train_and_evaluate(tiny_train_config(data_dir), tmp_path)
  written = (tmp_path / 'config.json').read_text()
  result = run_entry_point('train', f'--config={ROOT}/poke_jax/configs/default.py:tiny',
                           f'--workdir={tmp_path}', f'--config.train.data_dir={data_dir}',
                           '--config.data.backend=mujoco', '--config.model.inverse_hidden=32')
  assert result.returncode == 1
  lines = [l for l in result.stderr.splitlines() if l.strip() and not l[:1] in 'WI' or
           l.startswith('error')]
  assert len(lines) == 1 and lines[0].startswith(f'error: checkpoint at step 6 in {tmp_path} '
                                                 f'does not fit the model'), result.stderr[-2000:]
  assert (tmp_path / 'config.json').read_text() == written
