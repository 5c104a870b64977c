"""Training seeds pooled task by task: per task, the mean over seeds of a planner's error,
against a reference planner's error on the same tasks (ratio of means with a paired
bootstrap 95% interval over tasks, `metrics.paired_ratio`).

  python experiments/pool_seeds.py --reference EVAL/metrics.json \
      NAME=SEED0/metrics.json,SEED1/metrics.json,... [NAME=...]

Each NAME is one model evaluated once per training seed on the same task set as the
--reference file (checked task by task, as `compare_planners.py` does); `single` is
compared on pose error, the other suites on --metric. One line per NAME and suite.
--reference may name several files (FILE,FILE,...: a learned reference planner's
training seeds), pooled per task the same way. A file may name its own planner as
FILE:PLANNER, for an evaluation of several runs together (`evaluate --workdirs`, whose
planners are greedy@RUN):

  python experiments/pool_seeds.py --reference EVAL/metrics.json \
      joint=EVAL/metrics.json:greedy@joint_s0,EVAL/metrics.json:greedy@joint_s1

--reference_metric takes the reference's values from another per-episode field: with
initial_pose_error_deg, the models' pose error after their poke is compared with the
start's on the same tasks (what not poking scores).
--same_metric compares the one-poke suites (`single`, `poked`) on --metric as well, say
how far from the goal's position one poke left the target (relative_location_error).
"""

import argparse
import pathlib
import sys

import numpy as np

sys.path.insert(0, str(pathlib.Path(__file__).parent))
import compare_planners  # pylint: disable=g-import-not-at-top,wrong-import-position
from poke_jax.evaluation import metrics  # pylint: disable=g-import-not-at-top,wrong-import-position


def _entries(spec: str, planner: str) -> tuple[list, list]:
  """The files of FILE[:PLANNER],FILE[:PLANNER],... and each one's planner (`planner`
  where it names none)."""
  files, planners = [], []
  for entry in spec.split(','):
    path, colon, own = entry.rpartition(':')
    files.append(path if colon and own else entry)
    planners.append(own if colon and own else planner)
  return files, planners


def _label(planners: list) -> str:
  """The planner the entries share, without their runs' `@RUN` (else the entries joined)."""
  bases = sorted({p.partition('@')[0] for p in planners})
  return bases[0] if len(bases) == 1 else '+'.join(bases)


def _seed_episodes(files: list, runs: list, suite: str, planners: list, tasks=None,
                   against: str = '') -> list:
  """Each seed's episodes of its planner on `suite`, every seed checked to hold `tasks` (a
  `compare_planners.task_set`; default the first seed's, `against` names their file)."""
  episodes = []
  for f, run, planner in zip(files, runs, planners):
    if planner not in run.get(suite, {}):
      raise SystemExit(f'{f}: no {planner!r} on {suite!r}')
    mine = run[suite][planner]['episodes']
    if tasks is None:
      tasks, against = compare_planners.task_set(suite, planner, mine), f
    elif not compare_planners.same_tasks(compare_planners.task_set(suite, planner, mine), tasks):
      raise SystemExit(f'{f}: {suite} has other tasks than {against}')
    episodes.append(mine)
  return episodes


def main(argv=None):
  parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
  parser.add_argument('models', nargs='+', help='NAME=FILE,FILE,...: one file a seed')
  parser.add_argument('--reference', required=True,
                      help='The evaluation holding the reference (FILE,FILE,...: one a seed).')
  parser.add_argument('--reference_planner', default='blob',
                      help='The reference files\' planner where an entry names none.')
  parser.add_argument('--planner', default='greedy',
                      help='The models\' planner where an entry names none.')
  parser.add_argument('--metric', default='relative_location_error')
  parser.add_argument('--same_metric', action='store_true',
                      help='Compare the one-poke suites on --metric too (say, where one poke '
                           'brought the target), not on pose error.')
  parser.add_argument('--reference_metric', default='',
                      help="The reference's per-episode field, where not the models' metric "
                           '(initial_pose_error_deg: the start\'s pose error).')
  parser.add_argument('--suites', default='near,far,single')
  args = parser.parse_args(argv)
  suites = args.suites.split(',')
  ref_files, ref_planners = _entries(args.reference, args.reference_planner)
  ref_runs = [compare_planners.load(f) for f in ref_files]
  # Per suite: the reference's episodes, one list a seed, and their task set.
  references = {}
  for suite in suites:
    theirs = _seed_episodes(ref_files, ref_runs, suite, ref_planners)
    references[suite] = theirs, compare_planners.task_set(suite, ref_planners[0], theirs[0])
  reference = _label(ref_planners) + (f' ({args.reference_metric})' if args.reference_metric
                                      else '')
  for suite in suites:
    if args.reference_metric and any(args.reference_metric not in e
                                     for e in references[suite][0]):
      raise SystemExit(f'{args.reference}: {suite} episodes hold no {args.reference_metric!r}')
  print(f'training seeds pooled: per task the mean over seeds of each model\'s planner, '
        f'against {reference} on the same tasks')
  for spec in args.models:
    name, eq, files = spec.partition('=')
    if not eq or not files:
      raise SystemExit(f'{spec!r}: not NAME=FILE,FILE,...')
    files, planners = _entries(files, args.planner)
    mine = _label(planners)
    runs = [compare_planners.load(f) for f in files]
    for suite in suites:
      key = args.metric if args.same_metric else compare_planners.suite_metric(suite, args.metric)
      theirs, tasks = references[suite]
      episodes = [np.asarray(e[key], float) for e in _seed_episodes(
          files, runs, suite, planners, tasks, ref_files[0])]
      pooled = np.mean(episodes, 0)
      ref = np.mean([np.asarray(e[args.reference_metric or key], float) for e in theirs], 0)
      c = metrics.paired_ratio(pooled, ref)
      seeds = ', '.join(f'{e.mean():.3f}' for e in episodes)
      print(f'{name:<13} {suite:<7} {key:<24} {mine} {pooled.mean():.3f} (seed means '
            f'{seeds}), {reference} {ref.mean():.3f}; {mine} / {reference} = '
            f'{c["ratio"]:.3f} [{c["ratio_ci"][0]:.3f}, {c["ratio_ci"][1]:.3f}]')


if __name__ == '__main__':
  main()
