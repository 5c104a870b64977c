"""Entry points: they write what they say, and bad input is a one-line error, exit 1."""

import os
import subprocess
import sys

import cv2
import pytest

from conftest import ROOT
from conftest import run_entry_point
from conftest import subprocess_env

TINY = f'--config={ROOT}/poke_jax/configs/default.py:tiny'


def _run(module, *args):
  env = subprocess_env()
  return subprocess.run([sys.executable, '-m', f'poke_jax.experiments.{module}', *args],
                        capture_output=True, text=True, cwd=ROOT, env=env, timeout=900)


def _error_lines(result):
  return [l for l in result.stderr.splitlines() if l.startswith('error:')]


def test_show_world_writes_pictures(tmp_path):
  result = _run('show_world', TINY, '--workdir', str(tmp_path))
  assert result.returncode == 0, result.stderr[-2000:]
  pokes = cv2.imread(str(tmp_path / 'world_pokes.png'))
  overview = cv2.imread(str(tmp_path / 'world_overview.png'))
  assert pokes is not None and overview is not None
  assert pokes.shape[0] > 200 and pokes.std() > 10 and overview.std() > 10


def test_workdir_that_is_a_file(tmp_path):
  path = tmp_path / 'taken'
  path.write_text('keep me')
  result = run_entry_point('show_world', TINY, '--workdir', str(path))
  assert result.returncode == 1
  assert _error_lines(result) == [f'error: workdir {path} exists and is not a directory']
  assert path.read_text() == 'keep me'


def test_unknown_object(tmp_path):
  result = run_entry_point('show_world', TINY, '--config.sim.objects=cube,teapot',
                           '--workdir', str(tmp_path))
  assert result.returncode == 1
  [line] = _error_lines(result)
  assert 'teapot' in line
  assert not list(tmp_path.iterdir())


def test_mistyped_config_field(tmp_path):
  result = _run('show_world', TINY, '--config.sim.num_objcts=2', '--workdir', str(tmp_path))
  assert result.returncode == 1
  assert result.stderr.strip().splitlines() == [
      'error: no config field num_objcts Did you mean "num_objects" instead of "num_objcts"?']
  result = run_entry_point('show_world', TINY, '--config.sim.num_objects=two',
                           '--workdir', str(tmp_path))
  assert result.returncode == 1 and len(result.stderr.strip().splitlines()) == 1
  assert _error_lines(result)[0].startswith('error: flag --config.sim.num_objects=two')


def test_reversed_poke_length(tmp_path):
  result = run_entry_point('generate', TINY, '--config.sim.poke_length=(0.1,0.02)',
                           '--workdir', str(tmp_path))
  assert result.returncode == 1
  assert _error_lines(result) == ['error: sim.poke_length=(0.1, 0.02) must be (shortest, '
                                  'longest) with 0 < shortest <= longest']


@pytest.mark.parametrize('flag', ['--batch=0', '--repeats=-1'])
def test_benchmark_rejects_bad_sizes(flag):
  result = run_entry_point('benchmark', TINY, flag)
  assert result.returncode == 1
  assert _error_lines(result) == ['error: --batch and --repeats must be positive']


def test_write_benchmark_writes_every_pair():
  result = _run('benchmark', TINY, '--only=write', '--batch=30', '--sizes=32')
  assert result.returncode == 0, result.stderr[-2000:]
  [line] = [l for l in result.stdout.splitlines() if l.startswith('image: 32x32')]
  assert 'pairs: 30,' in line and float(line.rsplit('pairs_per_s: ', 1)[1].replace(',', '')) > 0


def _cache_settings(env, compilation_cache=True):
  """The compilation-cache folder and threshold that an entry point's `cli.run` sets up."""
  code = ('import jax; from poke_jax.experiments import cli\n'
          'cli.run(lambda argv: print(repr(jax.config.jax_compilation_cache_dir), '
          'jax.config.jax_persistent_cache_min_compile_time_secs), argv=["x"], '
          f'compilation_cache={compilation_cache})')
  result = subprocess.run([sys.executable, '-c', code], capture_output=True, text=True,
                          cwd=ROOT, env=env, timeout=120)
  assert result.returncode == 0, result.stderr[-2000:]
  return result.stdout.split()


def test_entry_points_keep_compiled_programs_in_a_cache(tmp_path):
  """By default under ~/.cache/poke_jax/jax ($XDG_CACHE_HOME), every program; the
  environment's JAX_COMPILATION_CACHE_DIR wins (still every program), and empty turns
  the cache off; `benchmark`'s opt-out leaves JAX's defaults."""
  env = {k: v for k, v in os.environ.items() if not k.startswith('JAX_')}
  env['XDG_CACHE_HOME'] = str(tmp_path / 'xdg')
  assert _cache_settings(env) == [repr(str(tmp_path / 'xdg' / 'poke_jax' / 'jax')), '0.0']
  assert (tmp_path / 'xdg' / 'poke_jax' / 'jax').is_dir()
  assert _cache_settings(env, compilation_cache=False) == ['None', '1.0']   # benchmark
  own = str(tmp_path / 'own')
  assert _cache_settings(dict(env, JAX_COMPILATION_CACHE_DIR=own)) == [repr(own), '0.0']
  assert _cache_settings(dict(env, JAX_COMPILATION_CACHE_DIR=own,
                              JAX_PERSISTENT_CACHE_MIN_COMPILE_TIME_SECS='2'))[1] == '2.0'
  assert _cache_settings(dict(env, JAX_COMPILATION_CACHE_DIR=''))[0] in ("''", 'None')
