"""Closed-loop evaluation: tasks, planners in vmapped episodes, metrics and outputs."""

import gzip
import json
import pathlib

import jax
import jax.numpy as jnp
import numpy as np
import orbax.checkpoint as ocp
import pytest

from poke_jax import paper_figures
from poke_jax.configs import default
from poke_jax.evaluation import checkpoints
from poke_jax.evaluation import metrics
from poke_jax.evaluation import runner
from poke_jax.planning import episodes
from poke_jax.planning import planners
from poke_jax.planning import tasks as tasks_lib
from poke_jax.sim import actions
from poke_jax.sim import geometry
from poke_jax.sim import mjx_impl
from poke_jax.sim import world as world_lib
from poke_jax.training import trainer

PLANNERS = ('oracle', 'greedy', 'random', 'blob')


@pytest.fixture(scope='session')
def eval_config():
  return default.get_config('tiny')


@pytest.fixture(scope='session')
def evaluation(eval_config, tmp_path_factory):
  """(results, out_dir) of every planner but forward_search on one near and one far task,
  untrained: the two suites share a poke budget, so they run as one batch of 2, the batch
  size the tests below run their episodes at."""
  out = tmp_path_factory.mktemp('eval')
  params = planners.dummy_params(eval_config)
  results = runner.evaluate(eval_config, params, out, ('near', 'far'), PLANNERS, 1,
                            verbose=False, release=False)   # Later tests reuse them.
  return results, out


def test_several_models_share_tasks_and_programs(evaluation, eval_config):
  """Each parameter set gets its own greedy results; the model-free planners run once; a
  set equal to the fixture's reproduces its episodes."""
  results, _ = evaluation
  params = planners.dummy_params(eval_config)
  other = jax.tree_util.tree_map(lambda x: -x, params)
  both = runner.evaluate_models(eval_config, {'a': params, 'b': other}, None, ('near', 'far'),
                                ('greedy', 'random'), 1, verbose=False, release=False)
  assert list(both['near']) == ['greedy@a', 'greedy@b', 'random']
  for suite in ('near', 'far'):
    assert both[suite]['greedy@a']['episodes'] == results[suite]['greedy']['episodes']
    assert both[suite]['random']['episodes'] == results[suite]['random']['episodes']
  with pytest.raises(ValueError, match='at least one'):
    runner.evaluate_models(eval_config, {}, None, ('near',), ('greedy',), 2)


def test_paper_figures_compare_seeds_of_both_models_with_blob_on_the_same_tasks(
    evaluation, eval_config, tmp_path):
  """Runs named {joint,inverse}_sSEED evaluated together give Figure 5b's columns (every
  seed's values) and claims, written as markdown, JSON and a chart; a suite with results
  for no run gives nothing."""
  params = planners.dummy_params(eval_config)
  other = jax.tree_util.tree_map(lambda x: -x, params)
  models = {'joint_s0': params, 'joint_s1': other, 'inverse_s0': other, 'inverse_s1': params}
  results = runner.evaluate_models(eval_config, models, None, ('far',), ('greedy', 'blob'),
                                   2, verbose=False, release=False)
  rep = paper_figures.report(results, seeds=(0, 1))
  cols = rep['far']['columns']
  assert list(cols) == ['blob', 'greedy joint', 'greedy inverse']
  assert (cols['greedy joint']['seeds'], cols['greedy joint']['tasks']) == (2, 2)
  assert cols['blob']['seeds'] == 1
  # The same parameters on the same tasks give the same episodes, whatever the name.
  joint = np.mean(results['far']['greedy@joint_s0']['episodes']['relative_location_error']
                  + results['far']['greedy@joint_s1']['episodes']['relative_location_error'])
  assert cols['greedy joint']['mean'] == pytest.approx(joint)
  assert cols['greedy joint']['mean'] == pytest.approx(cols['greedy inverse']['mean'])
  claims = {c['claim']: c for c in rep['far']['claims']}
  assert len(claims) == 2
  assert all(c['verdict'] for c in claims.values())
  paper_figures.write(tmp_path, rep, ['test header'])
  text = (tmp_path / 'paper_figures.md').read_text()
  assert 'test header' in text and '| greedy joint | 2 x 2 |' in text
  assert (tmp_path / 'fig5b.png').stat().st_size > 0
  assert json.loads((tmp_path / 'paper_figures.json').read_text())['report']['far']
  # The report from stored results, plain or the gzipped copy a results folder keeps.
  (tmp_path / 'metrics.json').write_text(json.dumps(results))
  (tmp_path / 'metrics.json.gz').write_bytes(gzip.compress(json.dumps(results).encode()))
  stored = paper_figures.load_results([tmp_path / 'metrics.json.gz'])
  assert stored == metrics.read_results(tmp_path / 'metrics.json') == json.loads(json.dumps(results))
  assert paper_figures.report(stored, seeds=(0, 1)) == paper_figures.report(
      paper_figures.load_results([tmp_path / 'metrics.json']), seeds=(0, 1))
  with pytest.raises(FileNotFoundError, match='no evaluation results at'):
    metrics.read_results(tmp_path / 'none.json.gz')
  assert paper_figures.report({'near': results['far']}, seeds=(0, 1)) == {}
  assert rep['far']['diverged'] == {} and 'diverged' not in text
  # A run whose physics diverged on an episode is named under its table.
  flagged = {'far': dict(results['far'], **{'greedy@joint_s1': dict(
      results['far']['greedy@joint_s1'], diverged=1)})}
  rep = paper_figures.report(flagged, seeds=(0, 1))
  assert rep['far']['diverged'] == {'greedy@joint_s1': 1}
  assert 'for greedy@joint_s1 on 1 of the tasks' in paper_figures.markdown(rep)


def test_single_poke_figure_stands_the_start_beside_the_planners():
  """Figure 5a's columns hold the start's pose error as `NO_POKE`, and its claims ask of
  each model whether its poke ends nearer the goal's heading than none, and whether the
  joint model turns objects more accurately than the inverse one."""
  def result(pose, start):
    return dict(episodes=dict(pose_error_deg=pose, initial_pose_error_deg=start,
                              relative_location_error=[0.5, 0.5, 0.5]))
  start = [10.0, 20.0, 30.0]
  by_planner = {'blob': result([12.0, 18.0, 40.0], start),
                **{f'greedy@{m}_s{s}': result([5.0, 10.0, 15.0], start)
                   for m in ('joint', 'inverse') for s in (0, 1)}}
  cols = paper_figures.columns(by_planner, 'pose_error_deg', (0, 1), ('greedy',), ('blob',))
  assert list(cols) == [paper_figures.NO_POKE, 'blob', 'greedy joint', 'greedy inverse']
  np.testing.assert_array_equal(cols[paper_figures.NO_POKE], [start])
  found = {c['worse']: c for c in paper_figures.claims('single', cols)
           if c['better'] == 'greedy joint'}
  assert set(found) == {'blob', paper_figures.NO_POKE, 'greedy inverse'}
  assert found[paper_figures.NO_POKE]['difference'] == pytest.approx(10.0)
  assert found['greedy inverse']['difference'] == pytest.approx(0.0)
  assert paper_figures.NO_POKE not in paper_figures.columns(
      by_planner, 'relative_location_error', (0, 1), ('greedy',), ('blob',))


def _seeded_suite(world, suite: str, num: int, seed: int) -> tasks_lib.Task:
  """`num` tasks of `suite`, laid out twice: the same tasks, leaf by leaf."""
  a = tasks_lib.make_suite(world, suite, num, seed=seed, max_poke=0.12)
  b = tasks_lib.make_suite(world, suite, num, seed=seed, max_poke=0.12)
  for x, y in zip(jax.tree_util.tree_leaves(a), jax.tree_util.tree_leaves(b)):
    np.testing.assert_array_equal(x, y)
  return a


def test_suites_are_seeded_and_shaped(eval_config):
  world = runner.suite_world(eval_config, 'near')
  a = _seeded_suite(world, 'near', 3, seed=1)
  t = np.asarray(a.target)
  shift = np.linalg.norm(np.asarray(a.goal_xy)[np.arange(3), t] - np.asarray(a.xy)[np.arange(3), t],
                         axis=-1)
  assert np.all((shift >= 0.03) & (shift <= 0.08))
  far = tasks_lib.make_suite(world, 'far', 2, seed=1, max_poke=0.12)
  t = np.asarray(far.target)
  shift = np.linalg.norm(np.asarray(far.goal_xy)[np.arange(2), t] -
                         np.asarray(far.xy)[np.arange(2), t], axis=-1)
  assert np.all(shift >= 0.36)
  with pytest.raises(ValueError, match='unknown task suite'):
    tasks_lib.make_suite(world, 'nearby', 2, seed=0, max_poke=0.12)


def test_oracle_solves_near_and_far(evaluation):
  results, _ = evaluation
  for suite in ('near', 'far'):
    assert results[suite]['oracle']['relative_location_error']['mean'] < 0.2, results[suite]


def test_random_pokes_do_not_reach_goals(evaluation):
  results, _ = evaluation
  assert results['near']['random']['relative_location_error']['mean'] > 0.5


def test_metrics_and_pictures_are_written(evaluation):
  results, out = evaluation
  stored = json.loads((out / 'metrics.json').read_text())
  assert set(stored) == {'near', 'far'}
  for suite in stored.values():
    assert set(suite) == set(PLANNERS)
    for r in suite.values():
      assert r['num_episodes'] == 1 and sum(r['pokes_histogram']) == 1
      for m in metrics.METRICS:
        assert set(r[m]) == {'mean', 'mean_ci', 'median', 'median_ci'}
        assert np.isfinite(r[m]['mean']) and len(r['episodes'][m]) == 1
      # Every planner starts from the same scenes: the start's pose error is the tasks'.
      assert (r['episodes']['initial_pose_error_deg']
              == suite['random']['episodes']['initial_pose_error_deg'])
      assert r['initial_pose_error_deg']['mean'] >= 0
      names = r['episodes']['object']
      assert sum(o['num_episodes'] for o in r['per_object'].values()) == 1
      assert set(r['per_object']) == set(names)
  for name in ('relative_location_error.png', 'pose_error.png', 'episodes/near_greedy_0.png',
               'episodes/far_blob_0.mp4'):
    assert (out / name).stat().st_size > 1000, name


def test_forward_search_runs_and_stops_or_pokes(eval_config):
  params = planners.dummy_params(eval_config)
  results = runner.evaluate(eval_config, params, None, ('near',), ('forward_search',), 2,
                            verbose=False, release=False)
  r = results['near']['forward_search']
  assert 0 <= r['num_pokes']['mean'] <= eval_config.eval.max_pokes


def test_metrics_fold_axes():
  traj = dict(goal_pos=np.zeros((2, 3)), start_pos=np.array([[0.1, 0, 0], [0.2, 0, 0]]),
              final_pos=np.array([[0.01, 0, 0], [0.2, 0, 0]]), num_pokes=np.array([3, 10]),
              goal_quat=np.tile([1.0, 0, 0, 0], (2, 1)), budget=np.array([10, 10]),
              final_quat=np.array([[0.0, 0, 0, 1.0], [np.cos(0.4), 0, 0, np.sin(0.4)]]),
              start_quat=np.array([[np.cos(0.1), 0, 0, np.sin(0.1)], [1.0, 0, 0, 0]]))
  m = metrics.episode_metrics(traj, np.array([True, False]), 0.03)
  np.testing.assert_allclose(m['relative_location_error'], [0.1, 1.0])
  np.testing.assert_allclose(m['pose_error_deg'], [0.0, 90 - np.degrees(0.8)], atol=1e-4)
  # The start's heading error folds the same way: 11.5 deg off, and level with the goal.
  np.testing.assert_allclose(m['initial_pose_error_deg'], [np.degrees(0.2), 0.0], atol=1e-4)
  np.testing.assert_allclose(m['success_rate'], [1.0, 0.0])
  np.testing.assert_allclose(m['stopped'], [1.0, 0.0])
  summary = metrics.summarize(m, ['cube', 'can'])
  assert summary['stopped_when_solved'] == dict(rate=1.0, solved=1)
  assert summary['initial_pose_error_deg']['mean'] == pytest.approx(np.degrees(0.1), abs=1e-4)
  assert summary['diverged'] == 0
  # An episode ended early by diverged physics did not stop by itself.
  m = metrics.episode_metrics(dict(traj, diverged=np.array([True, False])),
                              np.array([True, False]), 0.03)
  np.testing.assert_allclose(m['stopped'], [0.0, 0.0])
  assert metrics.summarize(m)['diverged'] == 1
  assert summary['pokes_histogram'][3] == 1 and summary['pokes_histogram'][10] == 1
  assert summary['per_object']['can']['relative_location_error']['mean'] == 1.0


def test_bootstrap_intervals_cover_the_statistic_and_are_seeded():
  values = np.random.default_rng(1).lognormal(0.0, 1.0, 64)   # Heavy-tailed, as errors are.
  d = metrics.describe(values)
  assert d['mean_ci'][0] < d['mean'] < d['mean_ci'][1]
  assert d['median_ci'][0] <= d['median'] <= d['median_ci'][1]
  assert d['median'] < d['mean']
  assert metrics.describe(values) == d
  assert metrics.bootstrap_ci(np.full(8, 0.5)) == (0.5, 0.5)
  assert np.isnan(metrics.bootstrap_ci(np.ones(1))[0])
  # Wider for fewer episodes of the same spread.
  narrow, wide = metrics.bootstrap_ci(values), metrics.bootstrap_ci(values[:8])
  assert wide[1] - wide[0] > narrow[1] - narrow[0]


def test_paired_ratio_compares_the_same_tasks():
  rng = np.random.default_rng(2)
  reference = rng.lognormal(0.0, 1.0, 64)
  same = metrics.paired_ratio(reference, reference)
  assert same['ratio'] == 1.0 and same['ratio_ci'] == (1.0, 1.0) and same['lower'] == 0
  half = metrics.paired_ratio(reference / 2, reference)
  assert half['ratio'] == pytest.approx(0.5) and half['ratio_ci'][1] == pytest.approx(0.5)
  assert half['lower'] == 64 and half['tasks'] == 64
  # A planner 20% better up to small noise: a narrow paired interval around 0.8, though
  # the reference alone spreads widely.
  noisy = metrics.paired_ratio(0.8 * reference * rng.lognormal(0.0, 0.05, 64), reference)
  assert noisy['ratio_ci'][0] < noisy['ratio'] < noisy['ratio_ci'][1]
  assert abs(noisy['ratio'] - 0.8) < 0.05 and noisy['ratio_ci'][1] - noisy['ratio_ci'][0] < 0.1
  alone = metrics.describe(reference)['mean_ci']
  assert (alone[1] - alone[0]) / reference.mean() > 0.3
  with pytest.raises(ValueError, match='same tasks'):
    metrics.paired_ratio(reference[:8], reference)


def test_suites_spread_over_the_object_pools():
  config = default.get_config('default')
  assert runner.suite_pools(config, 'near') == (0, 1, 2, 3)
  assert runner.suite_pools(config, 'novel') == (0,)        # Four held-out objects, one pool.
  with config.unlocked():
    config.eval.pools = '1,3'
  assert runner.suite_pools(config, 'far') == (1, 3)
  assert runner.suite_pools(config, 'novel') == (0,)
  with config.unlocked():
    config.eval.pools = 'some'
  with pytest.raises(ValueError, match='eval.pools'):
    runner.suite_pools(config, 'near')


def test_obstacle_tasks_lay_out_for_the_largest_objects():
  """The default config's pool 2 (objects 7 to 12 cm in radius, two of which need more
  than 40 cm between start and goal): the obstacle stands half-way, clear of both ends."""
  config = default.get_config('default')
  world, tasks = runner.suite_tasks(config, 'obstacle', 3, pool=2)
  radius = np.asarray(world.object_radius)
  xy, goal, mask = (np.asarray(a) for a in (tasks.xy, tasks.goal_xy, tasks.mask))
  for i, slot in enumerate(np.asarray(tasks.target)):
    obstacle = [s for s in np.nonzero(mask[i])[0] if s != slot]
    assert len(obstacle) == 1
    obstacle = obstacle[0]
    np.testing.assert_allclose(xy[i, obstacle], (xy[i, slot] + goal[i, slot]) / 2, atol=1e-6)
    assert np.linalg.norm(goal[i, slot] - xy[i, slot]) >= 2 * (radius[slot] + radius[obstacle])


def test_single_poke_suite_allows_one_poke(eval_config):
  world = runner.suite_world(eval_config, 'single')
  tasks = tasks_lib.make_suite(world, 'single', 2, seed=0, max_poke=0.12, max_pokes=8)
  assert np.all(np.asarray(tasks.budget) == 1)
  assert np.all(geometry.elongation(world)[np.asarray(tasks.target)] > 1.5)
  params = planners.dummy_params(eval_config)
  for name in ('oracle', 'random', 'blob'):
    traj = episodes.run(world, name, eval_config, params, tasks)
    assert np.all(traj['num_pokes'] <= 1), name
  assert np.all(traj['num_pokes'] == 1)     # blob pokes near goals: they are over 1 cm off.


def test_suites_of_one_poke_budget_run_as_one_batch_each_with_its_own_keys(eval_config):
  """`near` (8 pokes) and `single` (1) do not share a batch: each suite's episodes are the
  very ones `episodes.run` gives its tasks alone, random pokes drawn from the same keys."""
  params = planners.dummy_params(eval_config)
  results = runner.evaluate_models(eval_config, {None: params}, None, ('near', 'single'),
                                   ('random',), 2, verbose=False, release=False)
  for suite in ('near', 'single'):
    world, tasks = runner.suite_tasks(eval_config, suite, 2)
    alone = episodes.run(world, 'random', eval_config, params, tasks, seed=eval_config.eval.seed)
    got = results[suite]['random']['episodes']
    np.testing.assert_array_equal(got['num_pokes'], alone['num_pokes'])
    per_episode = metrics.episode_metrics(alone, geometry.elongation(world)[
        np.asarray(tasks.target)] > 1.5, eval_config.eval.success_distance)
    np.testing.assert_array_equal(got['relative_location_error'],
                                  per_episode['relative_location_error'])


def test_poked_goals_are_where_a_poke_left_the_target(eval_config):
  """`poked` tasks are seeded, allow one poke and move one long-axis target, which stands
  3 to 8 cm from its start in the settled goal scene, upright; the other objects keep their
  places. The plane world, which has no finger, is refused before any work."""
  world = runner.suite_world(eval_config, 'poked')
  tasks = _seeded_suite(world, 'poked', 2, seed=0)
  target = np.asarray(tasks.target)
  assert np.all(np.asarray(tasks.budget) == 1)
  assert np.all(geometry.elongation(world)[target] > 1.5)
  moved = np.any(np.asarray(tasks.goal_xy) != np.asarray(tasks.xy), -1)
  np.testing.assert_array_equal(moved, np.eye(world.num_slots, dtype=bool)[target])
  traj = episodes.run(world, 'random', eval_config, planners.dummy_params(eval_config), tasks)
  assert np.all(traj['num_pokes'] <= 1)
  shift = np.linalg.norm(traj['goal_pos'][:, :2] - traj['start_pos'][:, :2], axis=-1)
  assert np.all((shift > 0.025) & (shift < 0.085)), shift
  x, y = np.asarray(traj['goal_quat'])[:, 1:3].T
  assert np.all(1 - 2 * (x * x + y * y) > np.cos(np.radians(15)))
  with pytest.raises(ValueError, match="'poked' makes its goals with the arena's finger"):
    runner.validate(default.get_config('sim2d_cpu'), ('poked',), ('greedy',))


@pytest.mark.slow
@pytest.mark.usefixtures('warp_cpu_kernels')
def test_episodes_on_warp_kernels_agree_with_jax_kernels(eval_config):
  """The closed loop on MuJoCo Warp's kernels (`eval.mjx_impl`, run here on the CPU): the
  same tasks, the same greedy episodes within float rounding, the oracle reaching its goals;
  the physics of both agree within the backends' agreement tests, not bit for bit."""
  config = eval_config.copy_and_resolve_references()
  config.eval.mjx_impl = 'warp'
  world, tasks = runner.suite_tasks(config, 'near', 2)
  jax_world, jax_tasks = runner.suite_tasks(eval_config, 'near', 2)
  assert world.impl == 'warp' and jax_world.impl == 'jax'
  for a, b in zip(jax.tree_util.tree_leaves(tasks), jax.tree_util.tree_leaves(jax_tasks)):
    np.testing.assert_array_equal(a, b)
  params = planners.dummy_params(config)
  runs = {name: (episodes.run(world, name, config, params, tasks),
                 episodes.run(jax_world, name, eval_config, params, jax_tasks))
          for name in ('greedy', 'oracle', 'blob')}
  for warp_traj, jax_traj in runs.values():
    for key in ('start_pos', 'goal_pos'):
      np.testing.assert_allclose(warp_traj[key], jax_traj[key], atol=1e-4)
  np.testing.assert_allclose(runs['greedy'][0]['final_pos'], runs['greedy'][1]['final_pos'],
                             atol=1e-3)
  oracle = runs['oracle'][0]
  distance = lambda t, at: np.linalg.norm(t[at][:, :2] - t['goal_pos'][:, :2], axis=-1)
  assert np.all(distance(oracle, 'final_pos') < 0.2 * distance(oracle, 'start_pos'))
  assert np.all(runs['blob'][0]['num_pokes'] >= 1)


def test_unknown_or_missing_mjx_kernels_are_refused(eval_config, monkeypatch):
  config = eval_config.copy_and_resolve_references()
  config.eval.mjx_impl = 'cuda'
  with pytest.raises(ValueError, match="eval.mjx_impl='cuda'"):
    runner.validate(config, ('near',), ('greedy',))
  config.eval.mjx_impl = 'warp'
  monkeypatch.setattr(mjx_impl, 'warp_installed', lambda: False)
  with pytest.raises(ValueError, match='warp'):
    runner.validate(config, ('near',), ('greedy',))


def test_stop_probability_outside_the_unit_interval_is_refused(eval_config):
  config = eval_config.copy_and_resolve_references()
  for bad in (0.0, 1.5):
    config.eval.stop_probability = bad
    with pytest.raises(ValueError, match='eval.stop_probability'):
      runner.validate(config, ('near',), ('greedy',))


def test_suites_batch_together_on_accelerators_unless_told(eval_config):
  """'auto' batches the suites of one budget off the CPU only; an unknown value is refused."""
  config = eval_config.copy_and_resolve_references()
  assert runner.batches_suites(config)                  # `tiny` says 'always'.
  config.eval.batch_suites = 'never'
  assert not runner.batches_suites(config)
  config.eval.batch_suites = 'auto'
  assert runner.batches_suites(config) == (jax.default_backend() != 'cpu')
  config.eval.batch_suites = 'sometimes'
  with pytest.raises(ValueError, match="eval.batch_suites='sometimes'"):
    runner.validate(config, ('near',), ('greedy',))


def test_missed_locations_are_kept_until_the_image_changes():
  before = np.zeros((3, 4, 4, 3), np.uint8)
  after = before.copy()
  after[1, 0, 0, 0] = 2        # Within the renderer's noise: unchanged.
  after[2, 1, 1, 1] = 40       # Changed: everything missed so far is forgotten.
  missed = np.zeros((3, 5), bool)
  missed[:, 4] = True
  out = np.asarray(planners.missed_after(missed, np.array([1, 2, 3]), before, after,
                                         np.array([True, True, True])))
  np.testing.assert_array_equal(out, [[0, 1, 0, 0, 1], [0, 0, 1, 0, 1], [0, 0, 0, 0, 0]])
  out = np.asarray(planners.missed_after(missed, np.array([-1, 2, 3]), before, before,
                                         np.array([True, False, True])))
  np.testing.assert_array_equal(out, [[0, 0, 0, 0, 1], [0, 0, 0, 0, 1], [0, 0, 0, 1, 1]])


def test_greedy_does_not_repeat_a_poke_that_changed_nothing(eval_config):
  """In a deterministic world the same pair decodes the same poke: greedy with
  `eval.retry_missed` pokes elsewhere after one that moved nothing."""
  config = eval_config.copy_and_resolve_references()
  config.eval.retry_missed = True
  world = runner.suite_world(config, 'near')
  tasks = runner.suite_tasks(config, 'near', 2)[1]
  params = planners.dummy_params(config)
  traj = episodes.run(world, 'greedy', config, params, tasks)
  images, actions, executed = traj['images'], traj['actions'], traj['executed']
  same = np.all(images[:, 1:-1] == images[:, :-2], (2, 3, 4))    # [B, max_pokes - 1]
  repeated = executed[:, 1:] & executed[:, :-1] & same
  assert repeated.any()       # The untrained model's pokes mostly meet nothing.
  moved = np.abs(actions[:, 1:, :2] - actions[:, :-1, :2]).max(-1)
  assert np.all(moved[repeated] > 1e-4)
  # The trajectory keeps the bins each step was told to skip: none at first, some after
  # a poke that moved nothing.
  assert not traj['missed'][:, 0].any()
  assert traj['missed'][:, 1:][same & executed[:, :-1]].any(-1).all()


def test_missing_or_incompatible_checkpoints_name_the_workdir(tmp_path, eval_config):
  with pytest.raises(FileNotFoundError, match='no config.json'):
    checkpoints.load_config(tmp_path)
  (tmp_path / 'config.json').write_text(eval_config.to_json())
  config = checkpoints.load_config(tmp_path)
  with pytest.raises(FileNotFoundError, match=f'{tmp_path} has no checkpoints'):
    checkpoints.load_params(config, tmp_path)
  state = trainer.create_train_state(eval_config, jax.random.PRNGKey(0))
  with ocp.CheckpointManager((tmp_path / 'checkpoints').absolute()) as manager:
    manager.save(3, args=ocp.args.StandardSave(state))
  params, step = checkpoints.load_params(config, tmp_path)
  assert step == 3
  other = default.get_config('tiny')
  with other.unlocked():
    other.model.feature_dim = 48
  with pytest.raises(ValueError, match=f'step 3 in {tmp_path} does not fit'):
    checkpoints.load_params(other, tmp_path)
  with pytest.raises(FileNotFoundError, match=str(pathlib.Path('nowhere'))):
    checkpoints.load_config(tmp_path / 'nowhere')


def test_oracle_contact_and_slide_on_model(world):
  """The finger first touches a cube's face, edge-on or corner-on as turned, and a can's
  side between its apothem and radius whatever the heading; a push's stroke counts the slide-on."""
  m, fr = world.mj_model, world.finger_radius
  assert fr == pytest.approx(0.012)     # The finger capsule of arena.xml.
  outline = geometry.footprint_outline(world)
  touch = lambda slot, yaw, angle: float(geometry.first_touch(
      outline[slot], yaw, np.array([np.cos(angle), np.sin(angle)]), fr))
  names = world.object_names
  cube, can = names.index('cube'), names.index('can')
  half = m.geom_size[m.geom_bodyid == world.body_ids[cube]][0, 0]
  np.testing.assert_allclose(touch(cube, 0.0, 0.0), half + fr, atol=1e-6)
  np.testing.assert_allclose(touch(cube, np.pi / 4, 0.0), np.sqrt(2) * half + fr, atol=1e-6)
  np.testing.assert_allclose(touch(cube, 0.0, np.pi / 2), half + fr, atol=1e-6)
  g = np.nonzero(m.geom_bodyid == world.body_ids[can])[0][0]    # A prism of n sides.
  radius, sides = m.geom_size[g, 0], m.mesh_vertnum[m.geom_dataid[g]] // 2
  for yaw, angle in [(0.0, 0.3), (1.0, 2.0), (2.5, -1.2)]:
    assert radius * np.cos(np.pi / sides) + fr - 1e-6 < touch(can, yaw, angle) < radius + fr + 1e-6
  decel = geometry.slide_on_decel(world)
  assert np.all(decel > 1.0), decel   # Nothing rolls in the tiny world: all slide (g mu).

  xy, goal, contact, gain = np.zeros(2), np.array([0.06, 0.0]), 0.03, 1.0
  for a in (np.inf, 2.0):
    action, overshoots = planners.push_toward(xy, goal, 0.05, contact, (0.04, 0.12), gain,
                                              decel=a, push_time=0.4, finger_radius=fr)
    stroke, end = float(action[3]), float(action[0] + 0.5 * action[3])
    slide_on = 0.0 if np.isinf(a) else (stroke / 0.4) ** 2 / (2 * a)
    np.testing.assert_allclose(end - (-contact - fr) + slide_on, gain * 0.06, atol=1e-6)
    assert not overshoots


def test_a_poke_whose_physics_diverges_is_undone(evaluation, eval_config):
  """MJX's single-precision step can turn a violent state non-finite (in the arena, an
  object flung off the table and met by the descending finger): `advance` keeps such an
  episode's state as it was and flags it, and the other episodes poke on. Here episode
  0's target flies at 1e30 m/s, which overflows its step."""
  del evaluation  # Its programs (a batch of 2 episodes) are reused.
  world = runner.suite_world(eval_config, 'near')
  tasks = runner.suite_tasks(eval_config, 'near', 2)[1]
  fns = episodes.physics(world)
  states, _ = fns['begin'](tasks)
  dof = world.dof_adr[int(tasks.target[0])]
  flung = states.replace(data=states.data.replace(qvel=states.data.qvel.at[0, dof].set(1e30)))
  pokes = jax.vmap(lambda s, k, i: actions.random_object_poke(world, s, k, i))(
      states, jax.random.split(jax.random.key(0), 2), tasks.target)
  after, step = fns['advance'](flung, pokes, jnp.zeros(2, bool), tasks.target)
  assert np.asarray(step['diverged']).tolist() == [True, False]
  # The kept state holds no NaN; its 1e30 m/s lies beyond MuJoCo's bound, as `world.sound` says.
  assert np.isfinite(np.asarray(after.data.qpos)).all()
  assert np.isfinite(np.asarray(after.data.qvel)).all()
  sound = world_lib.sound(flung.data.qpos, flung.data.qvel)
  assert np.asarray(sound).tolist() == [False, True]
  np.testing.assert_array_equal(after.data.qpos[0], flung.data.qpos[0])
  np.testing.assert_array_equal(after.data.qvel[0], flung.data.qvel[0])
  assert np.abs(np.asarray(after.data.qpos[1] - states.data.qpos[1])).max() > 0
  stopped, step = fns['advance'](flung, pokes, jnp.ones(2, bool), tasks.target)
  np.testing.assert_array_equal(stopped.data.qvel, flung.data.qvel)
  assert not np.asarray(step['diverged']).any()    # Ended episodes are not poked.


def test_episode_compiles_once_per_batch_size(evaluation, eval_config):
  """One physics program pair serves every planner (blob too), one planner program every
  jittable planner, both suites of a world and weights trained with any lambda;
  `release` drops them (the evaluation does, world by world). Last in the module: the
  tests above reuse the evaluation's programs."""
  del evaluation  # Its programs are kept (release=False).
  world = runner.suite_world(eval_config, 'near')
  assert runner.suite_world(eval_config, 'far') is world
  params = planners.dummy_params(eval_config)
  inverse = default.get_config('tiny')
  with inverse.unlocked():
    inverse.model.fwd_weight = 0.0
    inverse.eval.num_episodes = 5
  for suite, config in (('near', eval_config), ('far', inverse)):
    tasks = runner.suite_tasks(config, suite, 2)[1]
    for name in ('oracle', 'greedy', 'random', 'blob'):
      episodes.run(world, name, config, params, tasks)
  physics, act = episodes.physics(world), episodes.act_fn(world, eval_config)
  assert episodes.act_fn(world, inverse) is act and act._cache_size() == 1
  assert physics['begin']._cache_size() == physics['advance']._cache_size() == 1
  episodes.release(world)
  assert episodes.act_fn(world, eval_config)._cache_size() == 0
  assert episodes.physics(world)['advance']._cache_size() == 0


def test_programs_compiled_early_serve_the_evaluation(evaluation, eval_config):
  """`runner.compile_episodes` (which the pipeline runs while it trains) compiles every
  program the evaluation then runs: the evaluation adds none, and its episodes are the
  fixture's. After `test_episode_compiles_once_per_batch_size`, which releases them."""
  results, _ = evaluation
  world = runner.suite_world(eval_config, 'near')
  episodes.release(world)
  params = planners.dummy_params(eval_config)
  physics, act = episodes.physics(world), episodes.act_fn(world, eval_config)
  sizes = lambda: (physics['begin']._cache_size(), physics['advance']._cache_size(),
                   act._cache_size())
  assert sizes() == (0, 0, 0)
  seconds = runner.compile_episodes(eval_config, params, ('near', 'far'), ('greedy', 'blob'), 1)
  assert seconds > 0 and sizes() == (1, 1, 1)
  again = runner.evaluate(eval_config, params, None, ('near', 'far'), ('greedy', 'blob'), 1,
                          verbose=False, release=False)
  assert sizes() == (1, 1, 1)
  for suite in ('near', 'far'):
    for planner in ('greedy', 'blob'):
      assert again[suite][planner]['episodes'] == results[suite][planner]['episodes']
  assert not runner.compiles_early(eval_config)   # 'auto' on a CPU.
  config = eval_config.copy_and_resolve_references()
  config.eval.compile_early = 'sometimes'
  with pytest.raises(ValueError, match="eval.compile_early='sometimes'"):
    runner.validate(config, ('near',), ('greedy',))
