"""Training: a short real run, bitwise resume, data parallelism, and bad input."""

import json
import os
import subprocess
import sys

import jax
import numpy as np
import orbax.checkpoint as ocp
import pytest

from conftest import ROOT
from poke_jax.configs import default
from poke_jax.training import trainer


def _config(data_dir, **train):
  config = default.get_config('tiny')
  with config.unlocked():
    config.data.backend = 'mujoco'
    config.train.data_dir = str(data_dir)
    for k, v in train.items():
      config.train[k] = v
  return config


def _params(workdir):
  manager = ocp.CheckpointManager((workdir / 'checkpoints').absolute())
  restored = manager.restore(manager.latest_step())
  manager.close()
  return restored['params']


def test_short_run_logs_checkpoints_and_evaluates(tiny_dataset, tmp_path):
  _, data_dir, _ = tiny_dataset
  config = _config(data_dir)
  summary = trainer.train_and_evaluate(config, tmp_path)
  assert summary['step'] == config.train.num_steps
  rows = [json.loads(l) for l in (tmp_path / 'metrics.jsonl').read_text().splitlines()]
  train_rows = [r for r in rows if 'split' not in r]
  assert [r['step'] for r in train_rows] == list(range(2, 7, 2))
  assert all(np.isfinite(r['loss']) for r in rows)
  assert any(r.get('split') == 'validation' for r in rows)
  for head in ('location_acc', 'angle_acc', 'length_acc', 'forward_l1', 'loss'):
    assert head in summary['validation']
  assert json.loads((tmp_path / 'config.json').read_text())['train']['num_steps'] == 6
  assert list((tmp_path / 'tensorboard').iterdir())
  steps = sorted(int(p.name) for p in (tmp_path / 'checkpoints').iterdir() if p.name.isdigit())
  assert steps[-1] == 6 and len(steps) <= config.train.keep_checkpoints


@pytest.mark.parametrize('mode', ['device', 'host'])
def test_killed_run_resumes_to_the_same_parameters(tiny_dataset, tmp_path, mode):
  _, data_dir, _ = tiny_dataset
  config = _config(data_dir, data_on_device=mode)
  trainer.train_and_evaluate(config, tmp_path / 'whole')
  trainer.train_and_evaluate(config, tmp_path / 'killed', stop_after=3)
  summary = trainer.train_and_evaluate(config, tmp_path / 'killed')
  assert summary['step'] == config.train.num_steps
  a, b = _params(tmp_path / 'whole'), _params(tmp_path / 'killed')
  for x, y in zip(jax.tree_util.tree_leaves(a), jax.tree_util.tree_leaves(b)):
    np.testing.assert_array_equal(x, y)


def test_non_finite_loss_names_the_step(tiny_dataset, tmp_path):
  _, data_dir, _ = tiny_dataset
  config = _config(data_dir, learning_rate=1e38, grad_clip=1e38, warmup_steps=0,
                   schedule='constant')
  with pytest.raises(trainer.NonFiniteLoss, match=r'not finite at step \d+'):
    trainer.train_and_evaluate(config, tmp_path)


def test_dataset_that_does_not_fit_the_model(tiny_dataset, tmp_path):
  _, data_dir, _ = tiny_dataset
  config = _config(data_dir)
  with config.unlocked():
    config.render.height = 48
  with pytest.raises(ValueError, match='image_before'):
    trainer.train_and_evaluate(config, tmp_path)
  assert not (tmp_path / 'checkpoints').exists()


def test_four_devices_give_the_same_loss_as_one(tiny_dataset, tmp_path):
  _, data_dir, _ = tiny_dataset
  losses = {}
  for devices in (1, 4):
    env = dict(os.environ, XLA_FLAGS=f'--xla_force_host_platform_device_count={devices}',
               JAX_COMPILATION_CACHE_DIR=str(ROOT / '.jax_cache'))
    work = tmp_path / f'd{devices}'
    result = subprocess.run(
        [sys.executable, '-m', 'poke_jax.experiments.train',
         f'--config={ROOT}/poke_jax/configs/default.py:tiny', f'--workdir={work}',
         f'--config.train.data_dir={data_dir}', '--config.data.backend=mujoco',
         '--config.eval.after_training.num_episodes=0'],
        capture_output=True, text=True, cwd=ROOT, env=env, timeout=600)
    assert result.returncode == 0, result.stderr[-2000:]
    summary, _ = json.JSONDecoder().raw_decode(result.stdout[result.stdout.index('{'):])
    assert summary['devices'] == devices
    rows = [json.loads(l) for l in (work / 'metrics.jsonl').read_text().splitlines()]
    losses[devices] = [r['loss'] for r in rows if 'split' not in r]
  np.testing.assert_allclose(losses[1], losses[4], rtol=1e-4)
