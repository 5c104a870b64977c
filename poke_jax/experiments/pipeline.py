"""The whole experiment in one command: generate -> train -> evaluate.

  python -m poke_jax.experiments.pipeline --workdir DIR [--config=...:VARIANT]
      [--config.data.num_pokes=100000] [--config.eval.num_episodes=64]

Generates the dataset (unless DIR/data holds it), trains (resuming a run in DIR), then
evaluates the parameters training kept on every suite of `eval.suites` with
`eval.planners`, and writes DIR/pipeline.json and DIR/pipeline.md: each stage's wall
time, the validation accuracies and the evaluation table (details in DIR/eval/).
"""

from absl import flags
from ml_collections import config_flags

from poke_jax import pipeline
from poke_jax.experiments import cli

cli.define_flags()
FLAGS = flags.FLAGS


def main(argv):
  del argv
  workdir = cli.workdir(FLAGS.workdir)
  name = config_flags.get_config_filename(FLAGS['config'])
  pipeline.run(FLAGS.config, workdir, name.rpartition(':')[2] if ':' in name else 'default')
  print((workdir / 'pipeline.md').read_text())
  print(f'wrote {workdir}/pipeline.json, pipeline.md and eval/')


if __name__ == '__main__':
  cli.run(main)
