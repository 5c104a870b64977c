"""Planners against a reference on the same tasks, from an evaluation's metrics.json.

  python experiments/compare_planners.py EVAL/metrics.json [--reference blob] \
      [--metric relative_location_error] [--against OTHER/metrics.json]

For every suite and every other planner: the ratio of its mean to the reference's, with
a paired bootstrap 95% interval over tasks (`metrics.paired_ratio`), and on how many
tasks it ends below the reference. The one-poke suites (`single`, `poked`) are compared
on pose error, and every planner there also with not poking (`initial_pose_error_deg`,
the start's). With
--against, the reference of every planner is the same planner in another evaluation of
the same tasks (two models, say, evaluated apart), which must match task for task; where
the evaluation lacks the --reference planner and the other has it, every planner is also
compared with the other's (greedy of a new model against blob, evaluated once).
"""

import argparse

from poke_jax.evaluation import metrics


def load(path: str) -> dict:
  """An evaluation's metrics.json, or the gzipped copy a results folder keeps (.gz)."""
  try:
    return metrics.read_results(path)
  except FileNotFoundError:
    raise SystemExit(f'{path}: no such file') from None


def print_ratio(suite: str, metric: str, label: str, values, reference) -> None:
  """One line: `label` = the ratio of the means of `values` and `reference` (the same tasks),
  its paired interval, and on how many tasks `values` is the lower."""
  c = metrics.paired_ratio(values, reference)
  print(f'{suite:<12} {metric:<24} {label} = {c["ratio"]:.3f} '
        f'[{c["ratio_ci"][0]:.3f}, {c["ratio_ci"][1]:.3f}], lower on {c["lower"]}/'
        f'{c["tasks"]} tasks')


def suite_metric(suite: str, metric: str) -> str:
  return 'pose_error_deg' if suite in metrics.POSE_SUITES else metric


def task_set(suite: str, planner: str, episodes: dict) -> tuple:
  """What identifies an evaluation's tasks: each task's object and start distance (m)."""
  if 'distance_curve' not in episodes:
    raise SystemExit(f'{suite}/{planner}: an evaluation without per-task distance '
                     f'curves, whose tasks cannot be matched; evaluate it again')
  return [c[0] for c in episodes['distance_curve']], episodes['object']


def same_tasks(mine: tuple, theirs: tuple, tolerance: float = 1e-4) -> bool:
  """Whether two `task_set`s are one task set: the same objects, and start distances
  within `tolerance` metres (the same scenes simulated on another processor differ in
  the last digits of float32)."""
  (start, objects), (their_start, their_objects) = mine, theirs
  return (objects == their_objects and len(start) == len(their_start)
          and all(abs(a - b) <= tolerance for a, b in zip(start, their_start)))


def compare_runs(results: dict, other: dict, metric: str, reference: str) -> None:
  """Every planner of `results` against the same planner of `other`, suite by suite, and
  against `other`'s `reference` planner where `results` has none of its own."""
  for suite, by_planner in results.items():
    for planner, r in by_planner.items():
      m = suite_metric(suite, metric)
      mine = r['episodes']
      pairs = [(planner, f'{planner}: this / other')]
      if (reference not in by_planner and planner != reference
          and reference in other.get(suite, {})):
        pairs.append((reference, f'{planner} / other {reference}'))
      for theirs_name, label in pairs:
        if theirs_name not in other.get(suite, {}):
          print(f'{suite}: no {theirs_name!r} in the other evaluation')
          continue
        theirs = other[suite][theirs_name]['episodes']
        if not same_tasks(task_set(suite, planner, mine), task_set(suite, theirs_name, theirs)):
          raise SystemExit(f'{suite}/{planner}: the two evaluations have different tasks '
                           f'(objects or start distances differ); compare runs of one task '
                           f'set')
        print_ratio(suite, m, label, mine[m], theirs[m])


def main():
  parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
  parser.add_argument('metrics_json')
  parser.add_argument('--reference', default='blob')
  parser.add_argument('--metric', default='relative_location_error')
  parser.add_argument('--against', help='another metrics.json of the same tasks')
  args = parser.parse_args()
  results = load(args.metrics_json)
  if args.against:
    compare_runs(results, load(args.against), args.metric, args.reference)
    return
  for suite, by_planner in results.items():
    if args.reference not in by_planner:
      print(f'{suite}: no {args.reference!r} planner to compare with')
      continue
    metric = suite_metric(suite, args.metric)
    reference = by_planner[args.reference]['episodes'][metric]
    for planner, r in by_planner.items():
      if planner != args.reference:
        print_ratio(suite, metric, f'{planner} / {args.reference}', r['episodes'][metric],
                    reference)
    if suite in metrics.POSE_SUITES:   # One poke against none: the start's pose error.
      for planner, r in by_planner.items():
        if 'initial_pose_error_deg' in r['episodes']:
          print_ratio(suite, metric, f'{planner} / no poke', r['episodes'][metric],
                      r['episodes']['initial_pose_error_deg'])


if __name__ == '__main__':
  main()
