"""The paper's arena findings (its Figure 5a and 5b) with seeds: joint, inverse and blob.

  python -m poke_jax.experiments.paper_figures --workdir DIR [--config=...:VARIANT] \
      [--seeds 0,1,2] [--suites single,far,obstacle] [--planners greedy,forward_search] \
      [--baselines blob] [--episodes 64]
  python -m poke_jax.experiments.paper_figures --workdir OUT --metrics A.json,B.json [--seeds ...]

Generates the dataset (unless DIR/data holds it), trains the joint and inverse-only models
for every seed (DIR/runs/{joint,inverse}_sSEED, resumed where they are), evaluates every
run and the baselines on the same tasks, and writes DIR/paper_figures.json,
DIR/paper_figures.md (each column's mean, interval over seeds and tasks and median, and
the verdict on each claim) and one bar chart per suite (fig5a.png, fig5b.png,
obstacle.png). `--metrics` reports on evaluations already made (`evaluate --workdirs` of
runs named {joint,inverse}_sSEED) instead.
"""

from absl import flags
from ml_collections import config_flags

from poke_jax import paper_figures
from poke_jax.experiments import cli

cli.define_flags()
flags.DEFINE_list('seeds', ['0', '1', '2'], 'Training seeds of each model.')
flags.DEFINE_list('suites', list(paper_figures.SUITES), 'Task suites.')
flags.DEFINE_list('planners', list(paper_figures.PLANNERS), 'Planners that use a model.')
flags.DEFINE_list('baselines', list(paper_figures.BASELINES), 'Planners that use none.')
flags.DEFINE_integer('episodes', None, 'Tasks a suite (default: eval.num_episodes).')
flags.DEFINE_list('metrics', [], 'Report on these evaluation metrics.json files instead.')
FLAGS = flags.FLAGS


def main(argv):
  del argv
  workdir = cli.workdir(FLAGS.workdir)
  try:
    seeds = [int(s) for s in FLAGS.seeds]
  except ValueError:
    raise cli.UserError(f'--seeds={",".join(FLAGS.seeds)}: give whole numbers') from None
  if FLAGS.metrics:
    rep = paper_figures.report(paper_figures.load_results(FLAGS.metrics), seeds,
                               FLAGS.planners, FLAGS.baselines)
    if not rep:
      raise cli.UserError(f'{",".join(FLAGS.metrics)} hold none of the suites '
                          f'{", ".join(paper_figures.FIGURES)}')
    paper_figures.write(workdir, rep, [f'From {", ".join(FLAGS.metrics)}, seeds {seeds}.'],
                        sources=FLAGS.metrics, seeds=seeds)
  else:
    name = config_flags.get_config_filename(FLAGS['config'])
    paper_figures.run(FLAGS.config, workdir, seeds, FLAGS.suites, FLAGS.planners,
                      FLAGS.baselines, FLAGS.episodes,
                      name.rpartition(':')[2] if ':' in name else 'default')
  print((workdir / 'paper_figures.md').read_text())
  print(f'wrote {workdir}/paper_figures.json, paper_figures.md and the figures')


if __name__ == '__main__':
  cli.run(main)
