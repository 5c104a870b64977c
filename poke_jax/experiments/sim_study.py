"""The paper's 2-D study (its Figure 5c): joint against inverse-only by training set size.

  python -m poke_jax.experiments.sim_study --workdir DIR \
      [--config=poke_jax/configs/default.py:sim2d_cpu] [--sizes 10000,20000,100000] \
      [--seeds 0,1,2] [--episodes 64] [--suite far]

Generates the plane world's dataset (unless DIR/data holds it), trains the joint
(lambda 0.1) and inverse-only (lambda 0) models on the first N pairs of its train split
for every size N and seed (runs in DIR/runs/, resumed where they are), evaluates every
run's greedy planner and the blob, random and oracle baselines on the same tasks, and
writes DIR/study.json, DIR/study.md (tables, intervals over seeds and tasks, the verdict
on the paper's claim) and DIR/distance_to_goal.png. The default config, `:sim2d`, is sized for a GPU;
`:sim2d_cpu` runs on a 2-core CPU in under 30 minutes (32 x 32 images, a narrower
encoder, 1,500 steps of batch 64).
"""

from absl import flags
from ml_collections import config_flags

from poke_jax import sim_study
from poke_jax.experiments import cli

cli.define_flags(variant='sim2d')
flags.DEFINE_list('sizes', ['10000', '20000', '100000'], 'Training set sizes (pairs).')
flags.DEFINE_list('small_sizes', ['10000', '20000'],
                  'Sizes at which the paper finds the joint model ahead (at par at the rest).')
flags.DEFINE_list('seeds', ['0', '1', '2'], 'Training seeds of every model and size.')
flags.DEFINE_integer('episodes', None, 'Tasks (default: eval.num_episodes).')
flags.DEFINE_string('suite', None, 'Task suite (default: the first of eval.suites).')
flags.DEFINE_list('baselines', list(sim_study.BASELINES), 'Planners that use no model.')
FLAGS = flags.FLAGS


def _ints(name: str, values) -> list[int]:
  try:
    return [int(v) for v in values]
  except ValueError:
    raise cli.UserError(f'--{name}={",".join(values)}: give whole numbers') from None


def main(argv):
  del argv
  workdir = cli.workdir(FLAGS.workdir)
  name = config_flags.get_config_filename(FLAGS['config'])
  report = sim_study.run(
      FLAGS.config, workdir, _ints('sizes', FLAGS.sizes), _ints('seeds', FLAGS.seeds),
      FLAGS.episodes, FLAGS.suite, FLAGS.baselines, _ints('small_sizes', FLAGS.small_sizes),
      name.rpartition(':')[2] if ':' in name else 'default')
  print((workdir / 'study.md').read_text())
  print(f'wrote {workdir}/study.json, study.md and distance_to_goal.png '
        f'({report["total_s"]:.0f} s)')


if __name__ == '__main__':
  cli.run(main)
