"""The main job and the evaluation entry point, as users run them (tiny config)."""

import json
import os
import shutil
import subprocess
import sys

from conftest import ROOT

TINY = '--config=poke_jax/configs/default.py:tiny'


def _run(*args):
  env = dict(os.environ, JAX_COMPILATION_CACHE_DIR=os.environ.get(
      'JAX_CACHE_DIR', str(ROOT / '.jax_cache')), JAX_PERSISTENT_CACHE_MIN_COMPILE_TIME_SECS='1')
  return subprocess.run([sys.executable, '-m', *args], cwd=ROOT, env=env, capture_output=True,
                        text=True, timeout=1200)


def test_train_ends_with_a_short_evaluation_then_evaluate_loads_it(tiny_dataset, tmp_path):
  _, data_dir, _ = tiny_dataset
  work = tmp_path / 'run'
  out = _run('poke_jax.experiments.train', TINY, f'--workdir={work}',
             '--config.data.backend=mujoco', f'--config.train.data_dir={data_dir}')
  assert out.returncode == 0, out.stderr[-3000:]
  assert 'greedy' in out.stdout and 'blob' in out.stdout
  short = json.loads((work / 'eval' / 'after_training' / 'metrics.json').read_text())
  assert set(short) == {'near', 'far'} and set(short['near']) == {'greedy', 'blob'}
  # Two runs evaluated together (here the same run twice): the model's planner per run.
  twin = tmp_path / 'twin'
  shutil.copytree(work, twin)
  evals = tmp_path / 'evals'
  out = _run('poke_jax.experiments.evaluate', TINY, f'--workdirs={work},{twin}', f'--out={evals}',
             '--config.eval.suites=near', '--config.eval.planners=greedy,oracle',
             '--config.eval.num_episodes=2')
  assert out.returncode == 0, out.stderr[-3000:]
  stored = json.loads((evals / 'metrics.json').read_text())
  assert set(stored['near']) == {'greedy@run', 'greedy@twin', 'oracle'}
  assert stored['near']['oracle']['num_episodes'] == 2
  assert stored['near']['greedy@run']['episodes'] == stored['near']['greedy@twin']['episodes']
  assert (evals / 'relative_location_error.png').is_file()


def test_evaluate_several_runs_needs_out_and_distinct_names(tmp_path):
  out = _run('poke_jax.experiments.evaluate', TINY, f'--workdirs={tmp_path}/a,{tmp_path}/b')
  assert out.returncode == 1 and out.stderr.strip().splitlines()[-1].startswith('error: --workdirs needs --out')
  out = _run('poke_jax.experiments.evaluate', TINY, f'--workdirs={tmp_path}/a/x,{tmp_path}/b/x',
             f'--out={tmp_path}/o')
  assert out.returncode == 1 and 'must differ' in out.stderr.strip().splitlines()[-1]


def test_evaluate_without_a_run_names_the_workdir(tmp_path):
  out = _run('poke_jax.experiments.evaluate', TINY, f'--workdir={tmp_path}')
  assert out.returncode == 1
  lines = out.stderr.strip().splitlines()
  assert lines[-1].startswith('error: ') and str(tmp_path) in lines[-1] and 'config.json' in lines[-1]
