"""The main job and the evaluation entry point, as users run them (tiny config)."""

import gzip
import json
import shutil
import subprocess
import sys

import numpy as np
import pytest

from conftest import ROOT
from conftest import run_entry_point
from conftest import subprocess_env

TINY = '--config=poke_jax/configs/default.py:tiny'


def _run(*args):
  env = subprocess_env(JAX_PERSISTENT_CACHE_MIN_COMPILE_TIME_SECS='1')
  return subprocess.run([sys.executable, '-m', *args], cwd=ROOT, env=env, capture_output=True,
                        text=True, timeout=1200)


def test_pipeline_generates_trains_evaluates_then_evaluate_loads_it(tmp_path):
  """The whole experiment in one command (tiny config), then the
  evaluation entry point on its run. One task a suite: `near` and `far` run as one batch of
  2, whose episode programs the evaluation tests compile into the shared cache."""
  work = tmp_path / 'run'
  out = _run('poke_jax.experiments.pipeline', TINY, f'--workdir={work}',
             '--config.data.backend=mujoco', '--config.eval.num_episodes=1',
             '--config.eval.suites=near,far', '--config.eval.planners=greedy,blob')
  assert out.returncode == 0, out.stderr[-3000:]
  assert 'greedy' in out.stdout and 'blob' in out.stdout and '| total |' in out.stdout
  summary = json.loads((work / 'pipeline.json').read_text())
  assert set(summary['stages_s']) == {'generate', 'train', 'evaluate'}
  assert all(s > 0 for s in summary['stages_s'].values())
  assert summary['train']['step'] == 6 and 'location_acc' in summary['train']['validation']
  assert {(r['suite'], r['planner']) for r in summary['evaluation']} == {
      (s, p) for s in ('near', 'far') for p in ('greedy', 'blob')}
  stored = json.loads((work / 'eval' / 'metrics.json').read_text())
  assert set(stored) == {'near', 'far'} and set(stored['near']) == {'greedy', 'blob'}
  assert (work / 'data').is_dir() and (work / 'pipeline.md').is_file()
  # Two evaluations of one task set, planner by planner; another task set is refused.
  compare = lambda *a: subprocess.run(
      [sys.executable, str(ROOT / 'experiments' / 'compare_planners.py'), *map(str, a)],
      cwd=ROOT, capture_output=True, text=True, timeout=300)
  metrics_json = work / 'eval' / 'metrics.json'
  out = compare(metrics_json, '--against', metrics_json)
  assert out.returncode == 0, out.stderr[-3000:]
  lines = out.stdout.splitlines()
  assert len(lines) == 4 and all('this / other = 1.000' in l for l in lines)
  # A results folder's gzipped copy reads as the file itself.
  packed = tmp_path / 'metrics.json.gz'
  packed.write_bytes(gzip.compress(metrics_json.read_bytes()))
  assert compare(packed, '--against', metrics_json).stdout == out.stdout
  moved = json.loads(metrics_json.read_text())
  moved['far']['greedy']['episodes']['distance_curve'][0][0] += 1e-6   # float32's last digits
  (tmp_path / 'moved.json').write_text(json.dumps(moved))
  assert compare(metrics_json, '--against', tmp_path / 'moved.json').returncode == 0
  moved['far']['greedy']['episodes']['distance_curve'][0][0] += 0.01
  (tmp_path / 'moved.json').write_text(json.dumps(moved))
  out = compare(metrics_json, '--against', tmp_path / 'moved.json')
  assert out.returncode == 1 and 'different tasks' in out.stderr.strip().splitlines()[-1]
  # An evaluation without blob against one with it: greedy also against the other's blob,
  # the same figures as the other's own greedy / blob.
  greedy_only = json.loads(metrics_json.read_text())
  for by_planner in greedy_only.values():
    del by_planner['blob']
  (tmp_path / 'greedy.json').write_text(json.dumps(greedy_only))
  out = compare(tmp_path / 'greedy.json', '--against', metrics_json)
  assert out.returncode == 0, out.stderr[-3000:]
  across = [l.split(' = ')[1] for l in out.stdout.splitlines() if 'greedy / other blob' in l]
  own = [l.split(' = ')[1] for l in compare(metrics_json).stdout.splitlines()
         if 'greedy / blob' in l]
  assert len(across) == 2 and across == own
  # On `single` every planner also against not poking: the start's pose error.
  single = {'single': json.loads(metrics_json.read_text())['near']}
  (tmp_path / 'single.json').write_text(json.dumps(single))
  lines = compare(tmp_path / 'single.json').stdout.splitlines()
  assert [l.split()[2] for l in lines if '/ no poke = ' in l] == list(single['single']), lines
  # Seeds pooled task by task, the reference pooled too; a reference seed of other tasks
  # is refused.
  pool = lambda *a: subprocess.run(
      [sys.executable, str(ROOT / 'experiments' / 'pool_seeds.py'), *map(str, a)],
      cwd=ROOT, capture_output=True, text=True, timeout=300)
  tripled = json.loads(metrics_json.read_text())
  for suite in ('near', 'far'):
    errors = tripled[suite]['greedy']['episodes']['relative_location_error']
    tripled[suite]['greedy']['episodes']['relative_location_error'] = [3 * e for e in errors]
  (tmp_path / 'tripled.json').write_text(json.dumps(tripled))
  # Reference per task (e + 3e) / 2 = 2e, the model's seeds (e + e) / 2 = e: 0.500.
  out = pool('--reference', f'{metrics_json},{tmp_path / "tripled.json"}', '--reference_planner',
             'greedy', '--suites', 'near,far', f'same={metrics_json},{metrics_json}')
  assert out.returncode == 0, out.stderr[-3000:]
  assert [l.split(' = ')[1][:5] for l in out.stdout.splitlines()[1:]] == ['0.500'] * 2
  # A one-poke suite on pose error, or with --same_metric on --metric (greedy's relative
  # errors tripled, its pose errors not).
  (tmp_path / 'tripled_single.json').write_text(json.dumps({'single': tripled['near']}))
  for flags, ratio in (([], '1.000'), (['--same_metric'], '3.000')):
    out = pool('--reference', tmp_path / 'single.json', '--reference_planner', 'greedy',
               '--suites', 'single', *flags, f'tripled={tmp_path / "tripled_single.json"}')
    assert out.returncode == 0, out.stderr[-3000:]
    assert out.stdout.splitlines()[1].split(' = ')[1][:5] == ratio, out.stdout
  # Pose error after the pokes against the start's, on the same tasks; an evaluation
  # without the start's is named.
  out = pool('--reference', metrics_json, '--reference_planner', 'greedy', '--metric',
             'pose_error_deg', '--reference_metric', 'initial_pose_error_deg', '--suites',
             'near', f'same={metrics_json}')
  assert out.returncode == 0, out.stderr[-3000:]
  episodes = json.loads(metrics_json.read_text())['near']['greedy']['episodes']
  ratio = np.mean(episodes['pose_error_deg']) / np.mean(episodes['initial_pose_error_deg'])
  assert float(out.stdout.splitlines()[1].split(' = ')[1][:5]) == pytest.approx(ratio, abs=1e-3)
  del greedy_only['near']['greedy']['episodes']['initial_pose_error_deg']
  (tmp_path / 'greedy.json').write_text(json.dumps(greedy_only))
  out = pool('--reference', tmp_path / 'greedy.json', '--reference_planner', 'greedy',
             '--reference_metric', 'initial_pose_error_deg', '--suites', 'near',
             f'same={metrics_json}')
  assert out.returncode != 0
  assert "near episodes hold no 'initial_pose_error_deg'" in out.stderr.strip().splitlines()[-1]
  out = pool('--reference', f'{metrics_json},{tmp_path / "moved.json"}', '--reference_planner',
             'greedy', '--suites', 'far', f'same={metrics_json}')
  assert out.returncode != 0
  assert 'moved.json: far has other tasks' in out.stderr.strip().splitlines()[-1]
  # Two runs evaluated together (here the same run twice): the model's planner per run.
  # In this process, whose tiny world's episode programs the evaluation tests compiled.
  twin = tmp_path / 'twin'
  shutil.copytree(work, twin)
  evals = tmp_path / 'evals'
  out = run_entry_point('evaluate', TINY, f'--workdirs={work},{twin}', f'--out={evals}',
                        '--config.eval.suites=near', '--config.eval.planners=greedy,oracle',
                        '--config.eval.num_episodes=2')
  assert out.returncode == 0, out.stderr[-3000:]
  stored = json.loads((evals / 'metrics.json').read_text())
  assert set(stored['near']) == {'greedy@run', 'greedy@twin', 'oracle'}
  assert stored['near']['oracle']['num_episodes'] == 2
  assert stored['near']['greedy@run']['episodes'] == stored['near']['greedy@twin']['episodes']
  assert (evals / 'relative_location_error.png').is_file()
  # Their seeds pooled from one file, each entry naming its planner: the same run twice
  # against itself is 1.000; a plain reference file takes --reference_planner beside
  # them, and each line names the planners it compares; a planner the file lacks is named.
  both = f'{evals / "metrics.json"}:greedy@run,{evals / "metrics.json"}:greedy@twin'
  out = pool('--reference', f'{evals / "metrics.json"}:greedy@run', '--suites', 'near',
             f'twins={both}')
  assert out.returncode == 0, out.stderr[-3000:]
  assert out.stdout.splitlines()[1].split(' = ')[1][:5] == '1.000'
  out = pool('--reference', evals / 'metrics.json', '--reference_planner', 'oracle',
             '--suites', 'near', f'twins={both}', f'oracle={evals / "metrics.json"}:oracle')
  assert out.returncode == 0, out.stderr[-3000:]
  lines = out.stdout.splitlines()
  assert 'greedy / oracle = ' in lines[1] and 'oracle / oracle = 1.000' in lines[2], lines
  out = pool('--reference', evals / 'metrics.json', '--reference_planner', 'oracle',
             '--suites', 'near', f'twins={evals / "metrics.json"}:greedy@nobody')
  assert out.returncode != 0 and "no 'greedy@nobody' on 'near'" in out.stderr.strip().splitlines()[-1]


def test_evaluate_several_runs_needs_out_and_distinct_names(tmp_path):
  out = run_entry_point('evaluate', TINY, f'--workdirs={tmp_path}/a,{tmp_path}/b')
  assert out.returncode == 1 and out.stderr.strip().splitlines()[-1].startswith('error: --workdirs needs --out')
  out = run_entry_point('evaluate', TINY, f'--workdirs={tmp_path}/a/x,{tmp_path}/b/x',
                        f'--out={tmp_path}/o')
  assert out.returncode == 1 and 'must differ' in out.stderr.strip().splitlines()[-1]


def test_evaluate_without_a_run_names_the_workdir(tmp_path):
  out = _run('poke_jax.experiments.evaluate', TINY, f'--workdir={tmp_path}')
  assert out.returncode == 1
  lines = out.stderr.strip().splitlines()
  assert lines[-1].startswith('error: ') and str(tmp_path) in lines[-1] and 'config.json' in lines[-1]


def test_paper_figures_name_missing_or_unusable_results(tmp_path):
  out = run_entry_point('paper_figures', f'--workdir={tmp_path}', f'--metrics={tmp_path}/no.json')
  assert out.returncode == 1 and 'no evaluation results at' in out.stderr.strip().splitlines()[-1]
  other = tmp_path / 'other.json'
  other.write_text(json.dumps({'near': {}}))
  out = run_entry_point('paper_figures', f'--workdir={tmp_path}', f'--metrics={other}')
  assert out.returncode == 1 and 'hold none of the suites' in out.stderr.strip().splitlines()[-1]
  out = run_entry_point('paper_figures', f'--workdir={tmp_path}', '--seeds=0,one')
  assert out.returncode == 1 and '--seeds=0,one' in out.stderr.strip().splitlines()[-1]
  assert sorted(p.name for p in tmp_path.iterdir()) == ['other.json']


@pytest.mark.slow
def test_paper_figures_train_both_models_per_seed_and_report(tmp_path):
  out = _run('poke_jax.experiments.paper_figures', TINY, f'--workdir={tmp_path}',
             '--config.data.backend=mujoco', '--seeds=0,1', '--suites=far,single',
             '--planners=greedy', '--episodes=2')
  assert out.returncode == 0, out.stderr[-3000:]
  report = json.loads((tmp_path / 'paper_figures.json').read_text())
  assert sorted(report['validation']) == ['inverse_s0', 'inverse_s1', 'joint_s0', 'joint_s1']
  assert list(report['report']['far']['columns']) == ['blob', 'greedy joint', 'greedy inverse']
  assert (tmp_path / 'fig5a.png').is_file() and (tmp_path / 'fig5b.png').is_file()
