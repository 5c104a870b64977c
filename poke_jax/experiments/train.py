"""The main job: generate the dataset if needed, train the joint model, evaluate it.

  python -m poke_jax.experiments.train [--workdir runs/default] [--config=...:VARIANT]
      [--config.model.fwd_weight=0]   # inverse-only model

Resumes from the latest checkpoint in the workdir. With
`--config.eval.after_training.num_episodes=N` (default 0) a finished run ends with a short
closed-loop evaluation (greedy and blob on N near and N far tasks) written to
WORKDIR/eval/after_training/; `poke_jax.experiments.evaluate` runs the full one.

Several hosts (or processes): run the same command on each with `--distributed`, which
calls `jax.distributed.initialize`; its settings come from `--coordinator_address`,
`--num_processes`, `--process_id` or, left out, from the cluster (SLURM, Open MPI, ...).
The batch is sharded over every process's devices; the workdir must be shared. The
closed-loop evaluation is left to `poke_jax.experiments.evaluate` on one host.
"""

import json

import jax
from absl import flags

from poke_jax import pipeline
from poke_jax.evaluation import figures
from poke_jax.evaluation import metrics
from poke_jax.experiments import cli
from poke_jax.training import trainer

cli.define_flags(default_workdir='runs/default')
flags.DEFINE_bool('distributed', False, 'Multi-process run: call jax.distributed.initialize.')
flags.DEFINE_string('coordinator_address', None, 'host:port of process 0 (--distributed).')
flags.DEFINE_integer('num_processes', None, 'Number of processes (--distributed).')
flags.DEFINE_integer('process_id', None, 'This process\'s index (--distributed).')
FLAGS = flags.FLAGS


def main(argv):
  del argv
  if FLAGS.distributed:
    jax.config.update('jax_cpu_collectives_implementation', 'gloo')  # For CPU processes.
    jax.distributed.initialize(FLAGS.coordinator_address, FLAGS.num_processes,
                               FLAGS.process_id)
  workdir = cli.workdir(FLAGS.workdir)
  config = FLAGS.config
  summary = trainer.train_and_evaluate(config, workdir)
  if jax.process_index() > 0:
    return
  print(json.dumps(summary, indent=2))
  short = config.eval.after_training
  if jax.process_count() > 1:
    print('closed-loop evaluation: run poke_jax.experiments.evaluate --workdir '
          f'{workdir} on one host')
  elif 'validation' in summary and short.num_episodes > 0:  # Training finished.
    print(f'closed-loop evaluation: {short.num_episodes} episodes per suite')
    results = pipeline.closed_loop(config, workdir, workdir / 'eval' / 'after_training',
                                   short.suites, short.planners, short.num_episodes)
    print(figures.table(results, metrics.METRICS))
    print(f'evaluation written to {workdir / "eval" / "after_training"}')


if __name__ == '__main__':
  cli.run(main)
