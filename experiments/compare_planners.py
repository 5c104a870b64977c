"""Planners against a reference on the same tasks, from an evaluation's metrics.json.

  python experiments/compare_planners.py EVAL/metrics.json [--reference blob] \
      [--metric relative_location_error] [--against OTHER/metrics.json]

For every suite and every other planner: the ratio of its mean to the reference's, with
a paired bootstrap 95% interval over tasks (`metrics.paired_ratio`), and on how many
tasks it ends below the reference. The `single` suite is compared on pose error. With
--against, the reference of every planner is the same planner in another evaluation of
the same tasks (two models, say, evaluated apart), which must match task for task.
"""

import argparse
import json
import pathlib

from poke_jax.evaluation import metrics


def load(path: str) -> dict:
  path = pathlib.Path(path)
  if not path.is_file():
    raise SystemExit(f'{path}: no such file')
  return json.loads(path.read_text())


def compare_runs(results: dict, other: dict, metric: str) -> None:
  """Every planner of `results` against the same planner of `other`, suite by suite."""
  for suite, by_planner in results.items():
    for planner, r in by_planner.items():
      if planner not in other.get(suite, {}):
        print(f'{suite}: no {planner!r} in the other evaluation')
        continue
      mine, theirs = r['episodes'], other[suite][planner]['episodes']
      if any('distance_curve' not in e for e in (mine, theirs)):
        raise SystemExit(f'{suite}/{planner}: an evaluation without per-task distance '
                         f'curves, whose tasks cannot be matched; evaluate it again')
      start = lambda e: ([c[0] for c in e['distance_curve']], e['object'])
      if start(mine) != start(theirs):
        raise SystemExit(f'{suite}/{planner}: the two evaluations have different tasks '
                         f'(objects or start distances differ); compare runs of one task set')
      m = 'pose_error_deg' if suite == 'single' else metric
      c = metrics.paired_ratio(mine[m], theirs[m])
      print(f'{suite:<12} {m:<24} {planner}: this / other = {c["ratio"]:.3f} '
            f'[{c["ratio_ci"][0]:.3f}, {c["ratio_ci"][1]:.3f}], lower on {c["lower"]}/'
            f'{c["tasks"]} tasks')


def main():
  parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
  parser.add_argument('metrics_json')
  parser.add_argument('--reference', default='blob')
  parser.add_argument('--metric', default='relative_location_error')
  parser.add_argument('--against', help='another metrics.json of the same tasks')
  args = parser.parse_args()
  results = load(args.metrics_json)
  if args.against:
    compare_runs(results, load(args.against), args.metric)
    return
  for suite, by_planner in results.items():
    if args.reference not in by_planner:
      print(f'{suite}: no {args.reference!r} planner to compare with')
      continue
    metric = 'pose_error_deg' if suite == 'single' else args.metric
    reference = by_planner[args.reference]['episodes'][metric]
    for planner, r in by_planner.items():
      if planner == args.reference:
        continue
      c = metrics.paired_ratio(r['episodes'][metric], reference)
      print(f'{suite:<12} {metric:<24} {planner} / {args.reference} = {c["ratio"]:.3f} '
            f'[{c["ratio_ci"][0]:.3f}, {c["ratio_ci"][1]:.3f}], lower on {c["lower"]}/'
            f'{c["tasks"]} tasks')


if __name__ == '__main__':
  main()
