"""The plane world of the 2-D study: force pokes, its dataset, and the study around it."""

import json

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from conftest import run_entry_point
from poke_jax import sim_study
from poke_jax import studies
from poke_jax.configs import default
from poke_jax.data import dataset
from poke_jax.sim import batched
from poke_jax.sim import plane
from poke_jax.sim import rotations
from poke_jax.sim import worlds


@pytest.fixture(scope='module')
def plane_world():
  config = default.get_config('sim2d_cpu')
  world = worlds.make(config.sim, config.render)
  return config, world, batched.jitted(world)


def _yaw(quat):
  return np.asarray(rotations.yaw_from_quat(jnp.asarray(quat)))


def test_a_force_at_the_centre_moves_the_rectangle_its_length_off_centre_turns_it_beside_nothing(
    plane_world):
  config, world, fns = plane_world
  assert isinstance(world, plane.PlaneWorld) and world.POKE == 'force'
  xy = jnp.array([[[0.0, 0.0]], [[0.1, -0.05]], [[-0.1, 0.1]], [[0.05, 0.1]]])
  yaw = jnp.array([[0.0], [0.5], [-1.0], [0.0]])
  state = fns['place'](jnp.ones((4, 1), bool), xy, yaw)
  pos, quat = (np.asarray(a)[:, 0] for a in fns['pose'](state))
  np.testing.assert_allclose(pos[:, :2], xy[:, 0], atol=1e-6)   # Nothing moves it at rest.
  np.testing.assert_allclose(_yaw(quat), yaw[:, 0], atol=1e-6)
  # 0: at the centre, along 0.3 rad; 1: 3 cm out along its long axis, pushed across it
  # (+90 deg from the axis: a positive torque); 2: 20 cm beside the rectangle; 3: 1.5 cm
  # beside its long side (within sim.poke_reach), pushing towards it.
  assert config.sim.poke_reach == 0.02
  along = np.array([np.cos(0.5), np.sin(0.5)])
  pokes = jnp.array([[0.0, 0.0, 0.3, 0.05],
                     [*(xy[1, 0] + 0.03 * along), 0.5 + np.pi / 2, 0.04],
                     [-0.1, 0.3, 0.0, 0.08],
                     [0.05, 0.1 + 0.025 + 0.015, -np.pi / 2, 0.03]])
  after = fns['poke'](state, pokes)
  pos2, quat2 = (np.asarray(a)[:, 0] for a in fns['pose'](after))
  moved = pos2[:, :2] - pos[:, :2]
  turned = _yaw(quat2) - _yaw(quat)
  # A force's impulse is length x damping: at the centre it moves the rectangle its length
  # (short of it by the rest threshold's tail, under 1 mm) along theta, without turning.
  np.testing.assert_allclose(moved[0], 0.05 * np.array([np.cos(0.3), np.sin(0.3)]), atol=1e-3)
  assert abs(turned[0]) < 1e-4
  # Off the centre the same translation, and a turn of torque x time / yaw damping.
  np.testing.assert_allclose(np.linalg.norm(moved[1]), 0.04, atol=1e-3)
  impulse = 0.04 * world.slide_damping[0]
  expected_turn = 0.03 * impulse / world.mj_model.dof_damping[world.dof_adr[0] + 2]
  assert turned[1] == pytest.approx(expected_turn, rel=0.05)
  # A poke beside every object does nothing; one within reach pushes at the nearest
  # point of the outline (here the middle of the side: no turn).
  np.testing.assert_array_equal(moved[2], 0.0)
  assert turned[2] == 0.0
  np.testing.assert_allclose(moved[3], [0.0, -0.03], atol=1e-3)
  assert abs(turned[3]) < 1e-4
  steps = np.asarray(after.num_steps)
  assert steps[2] == config.sim.push_steps + config.sim.min_settle_steps
  assert (steps[[0, 1, 3]] < config.sim.push_steps + config.sim.settle_steps).all()  # At rest.


def test_the_plane_dataset_labels_pokes_as_the_arena_does(tmp_path):
  config = default.get_config('sim2d_cpu')
  with config.unlocked():
    config.data.num_pokes = 60
    config.data.batch_size = 6
  summary = dataset.generate(config, tmp_path)
  assert '[mjx' in summary     # The backend the plane world runs on ('auto' on a CPU).
  source = dataset.load(tmp_path)['train']
  examples = [source[i] for i in range(len(source))]
  assert examples[0]['image_before'].shape == (32, 32, 3)
  no_poke = np.array([e['no_poke'] for e in examples])
  shift = np.array([np.linalg.norm(e['object_pos_after'][0, :2] - e['object_pos_before'][0, :2])
                    for e in examples])
  lengths = np.array([e['poke'][3] for e in examples])
  assert (np.array([e['location_bin'] for e in examples]) < 400).all()
  # A poke's point lies on the rectangle, so an executed poke that is not labelled
  # no-poke moved it about its length (less where the range's end stops it).
  moved = ~no_poke
  assert moved.sum() >= len(examples) // 2
  assert (shift[moved] <= lengths[moved] + 1e-3).all()
  assert np.median(shift[moved] / lengths[moved]) > 0.9
  assert (shift[no_poke] < config.data.no_poke_distance).all()


def test_auto_backend_is_the_c_engine_for_the_arena_and_mjx_for_the_plane(monkeypatch):
  # On an accelerator too: the C engine writes arena datasets faster end to end there.
  monkeypatch.setattr(jax, 'default_backend', lambda: 'gpu')
  assert dataset.resolve_backend(default.get_config('tiny')) == 'mujoco'
  assert dataset.resolve_backend(default.get_config('sim2d_cpu')) == 'mjx'


def test_the_plane_world_refuses_the_c_engine_and_scenes_it_cannot_stand():
  config = default.get_config('sim2d_cpu')
  with config.unlocked():
    config.data.backend = 'mujoco'
  with pytest.raises(ValueError, match="data.backend='mujoco' does not run sim.world='plane'"):
    dataset.validate(config)
  config = default.get_config('sim2d_cpu')
  with config.unlocked():
    config.sim.min_objects = 1
    config.sim.num_objects = 2
  with pytest.raises(ValueError, match='sim.num_objects=2 exceeds'):
    worlds.make(config.sim, config.render)
  with config.unlocked():
    config.sim.world = 'moon'
  with pytest.raises(ValueError, match="unknown sim.world 'moon'"):
    worlds.make(config.sim, config.render)


def test_two_level_intervals_cover_seeds_and_tasks_and_state_the_claim():
  constant = np.full((3, 20), 2.5)
  assert studies.two_level_ci(constant) == pytest.approx((2.5, 2.5))
  rng = np.random.default_rng(0)
  tasks = rng.normal(0, 1, 40)
  # Seeds that differ by an offset: the interval over seeds and tasks is wider than the
  # one over tasks alone, and holds the mean.
  values = np.stack([tasks + offset for offset in (-1.0, 0.0, 1.0)])
  lo, hi = studies.two_level_ci(values)
  lo1, hi1 = studies.two_level_ci(values[1:2])
  assert lo < values.mean() < hi
  assert hi - lo > hi1 - lo1
  low, high = values - 5.0, values + 5.0
  assert studies.compare(low, high, 'lower')['verdict'] == 'held'
  assert studies.compare(high, low, 'lower')['verdict'].startswith('did not hold')
  assert studies.compare(values, values + 0.01 * tasks, 'lower')['verdict'].startswith(
      'inconclusive')
  assert studies.compare(values, values + 0.01 * tasks, 'parity')['verdict'].startswith(
      'consistent with parity')
  assert studies.compare(low, high, 'parity')['verdict'].startswith('did not hold')
  # A baseline's tasks [T] against a model's seeds [S, T]: broadcast over the seeds.
  c = studies.compare(low, tasks + 5.0, 'lower')
  assert c['difference'] == pytest.approx(10.0) and c['verdict'] == 'held'
  assert sim_study.verdict(low, high, 10_000, (10_000,))['verdict'] == 'held'
  assert sim_study.verdict(low, high, 100_000, (10_000,))['verdict'].startswith('did not')


def test_the_study_summary_counts_successes_and_compares_failure_rates():
  # Two seeds x 8 tasks a model, one size: the joint model succeeds everywhere, the
  # inverse-only model on half the tasks; the distances (cm) end at 1 and at 1 or 20.
  ok, half = [0.5, 0.01], [0.5, 0.2]
  def episodes(curves):
    final = np.array([c[-1] for c in curves])
    return dict(episodes=dict(distance_curve=curves, relative_location_error=final / 0.5,
                              stopped=[1.0] * len(curves),
                              success_rate=(final < 0.03).astype(float).tolist()))
  results = {'far': {f'greedy@{sim_study.run_name(m, 100, s)}': episodes(c)
                     for s in (0, 1) for m, c in (('joint', [ok] * 8),
                                                  ('inverse', [ok, half] * 4))}}
  results['far']['blob'] = episodes([half] * 8)
  summary = sim_study.summarize(results, 'far', (100,), (0, 1), ('blob',), (100,))
  assert [(r['model'], r['success']) for r in summary['table']] == [
      ('joint', 1.0), ('inverse', 0.5)]
  assert summary['baselines']['blob']['success'] == 0.0
  c = summary['comparisons'][0]
  assert c['inverse_minus_joint_cm'] == pytest.approx(9.5)
  assert c['inverse_minus_joint_failures'] == pytest.approx(0.5)
  assert c['failures_verdict'] == 'held'


def test_the_study_refuses_the_arena_and_bad_sizes(tmp_path):
  result = run_entry_point('sim_study', f'--workdir={tmp_path}',
                           '--config=poke_jax/configs/default.py:default', '--sizes=10,20')
  assert result.returncode != 0
  assert 'the 2-D study runs in the plane world' in result.stderr
  result = run_entry_point('sim_study', f'--workdir={tmp_path}',
                           '--config=poke_jax/configs/default.py:sim2d_cpu', '--sizes=10,x')
  assert result.returncode != 0 and '--sizes=10,x: give whole numbers' in result.stderr
  result = run_entry_point('sim_study', f'--workdir={tmp_path}',
                           '--config=poke_jax/configs/default.py:sim2d_cpu', '--sizes=200000')
  assert result.returncode != 0 and 'exceeds the train split' in result.stderr
  assert not any(tmp_path.iterdir())   # Nothing written before the settings are checked.


@pytest.mark.slow
def test_the_study_trains_both_models_at_every_size_and_writes_its_verdict(tmp_path):
  result = run_entry_point(
      'sim_study', f'--workdir={tmp_path}', '--config=poke_jax/configs/default.py:sim2d_cpu',
      '--config.data.num_pokes=400', '--config.data.batch_size=40', '--sizes=100,200',
      '--small_sizes=100', '--seeds=0,1', '--episodes=3', '--baselines=oracle',
      '--config.train.num_steps=6', '--config.train.eval_every=3',
      '--config.train.checkpoint_every=3', '--config.train.warmup_steps=2',
      '--config.train.eval_batches=1', '--config.train.batch_size=8',
      '--config.train.eval_batch_size=8')
  assert result.returncode == 0, result.stderr
  report = json.loads((tmp_path / 'study.json').read_text())
  assert sorted(report['validation']) == sorted(
      f'{m}_{n}_s{s}' for m in ('joint', 'inverse') for n in (100, 200) for s in (0, 1))
  rows = report['summary']['table']
  assert [(r['model'], r['size']) for r in rows] == [
      ('joint', 100), ('inverse', 100), ('joint', 200), ('inverse', 200)]
  assert all(len(r['per_seed_final_cm']) == 2 for r in rows)
  curve = report['summary']['curves']['joint 100']
  assert len(curve) == default.get_config('sim2d_cpu').eval.max_pokes + 1
  oracle = report['summary']['baselines']['oracle']
  assert oracle['curve'][-1] < oracle['curve'][0]      # The oracle closes in on the goal.
  assert [c['size'] for c in report['summary']['comparisons']] == [100, 200]
  assert (tmp_path / 'distance_to_goal.png').stat().st_size > 0
  assert '| 200 |' in (tmp_path / 'study.md').read_text()
