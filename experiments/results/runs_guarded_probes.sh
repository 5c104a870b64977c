#!/usr/bin/env bash
# Hostile-user probes of runs (tiny config): command, exit code, last line of stderr;
# results in experiments/results/runs_guarded.md. Works in /tmp/probe.
cd "$(dirname "$0")/../.."
T="--config=poke_jax/configs/default.py:tiny --config.data.backend=mujoco"
P=/tmp/probe/w; rm -rf $P; mkdir -p $P
probe() { local name=$1; shift; "$@" > $P/out.txt 2> $P/err.txt; local rc=$?;
  echo "[$name] rc=$rc | $(grep -v -E '^(W|I)[0-9]{4}|Warning|warn|^\s*$' $P/err.txt | tail -1)"; }
export JAX_COMPILATION_CACHE_DIR=$PWD/.jax_cache
python -m poke_jax.experiments.train $T --workdir $P/run > /dev/null 2>&1; echo "trained $P/run rc=$?"
cp $P/run/config.json $P/config.before
probe "1 incompatible resume" python -m poke_jax.experiments.train $T --workdir $P/run --config.model.inverse_hidden=32
cmp -s $P/config.before $P/run/config.json && echo "   config.json unchanged"
probe "1b compatible but different resume" python -m poke_jax.experiments.train $T --workdir $P/run --config.train.learning_rate=5e-4
cmp -s $P/config.before $P/run/config.json && echo "   config.json unchanged"
probe "2a lr=nan" python -m poke_jax.experiments.train $T --workdir $P/nan --config.train.data_dir=$P/run/data --config.train.learning_rate=nan
echo "   checkpoints: $(ls $P/nan/checkpoints | tr '\n' ' ')"
probe "2b lr=1e9" python -m poke_jax.experiments.train $T --workdir $P/big --config.train.data_dir=$P/run/data --config.train.learning_rate=1e9
echo "   checkpoints: $(ls -a $P/big/checkpoints | tr '\n' ' '); stderr lines: $(grep -c . $P/err.txt)"
python -m poke_jax.experiments.train $T --workdir $P/two --config.train.data_dir=$P/run/data --config.train.num_steps=200 > $P/first.txt 2>&1 &
sleep 3
probe "3a second train on one workdir" python -m poke_jax.experiments.train $T --workdir $P/two --config.train.data_dir=$P/run/data --config.train.num_steps=200
wait; echo "   first train rc=$?; metrics rows: $(grep -c -v split $P/two/metrics.jsonl)"
python -m poke_jax.experiments.generate $T --workdir $P/gen --config.data.num_pokes=300 > /dev/null 2>&1 &
sleep 4
probe "3b second generate" python -m poke_jax.experiments.generate $T --workdir $P/gen --config.data.num_pokes=300
wait; echo "   first generate rc=$?"
cp -r $P/run $P/trunc
f=$(find $P/trunc/checkpoints/6 -type f -printf '%s %p\n' | sort -n | tail -1 | cut -d' ' -f2); head -c 100 $f > $f.x && mv $f.x $f
probe "4a truncated chunk, evaluate" python -m poke_jax.experiments.evaluate $T --workdir $P/trunc --config.eval.checkpoint=latest --config.eval.suites=near --config.eval.planners=random --config.eval.num_episodes=2
probe "4a truncated chunk, train resumes" python -m poke_jax.experiments.train $T --workdir $P/trunc --config.eval.after_training.num_episodes=0
grep -E "corrupt|cannot be read|resumed" $P/out.txt | sed 's/^/   /'
cp -r $P/run $P/rand
f=$(find $P/rand/checkpoints/6 -type f -printf '%s %p\n' | sort -n | tail -1 | cut -d' ' -f2)
python -c "import os,sys; f=open(sys.argv[1],'r+b'); n=os.path.getsize(sys.argv[1]); f.seek(n//2); f.write(os.urandom(4096)); f.close()" $f
probe "4b random bytes, evaluate" python -m poke_jax.experiments.evaluate $T --workdir $P/rand --config.eval.checkpoint=latest --config.eval.suites=near --config.eval.planners=random --config.eval.num_episodes=2
probe "5a mistyped field" python -m poke_jax.experiments.train $T --workdir $P/typo --config.sim.num_objectz=2
probe "5b reversed poke_length" python -m poke_jax.experiments.generate $T --workdir $P/rev --config.sim.poke_length='(0.1,0.02)'
probe "5c poke-length mismatch" python -m poke_jax.experiments.train $T --workdir $P/mis --config.train.data_dir=$P/run/data --config.sim.poke_length='(0.05,0.12)'
if mkdir -p /tmp/probe/small && mount -t tmpfs -o size=1m tmpfs /tmp/probe/small 2>/dev/null; then
  probe "5d full disk" python -m poke_jax.experiments.generate $T --workdir /tmp/probe/small/gen --config.data.num_pokes=600
  echo "   left: $(find /tmp/probe/small/gen -mindepth 2 | head -3 | tr '\n' ' ')"; umount /tmp/probe/small
else echo "[5d full disk] no tmpfs here"; fi
probe "5e non-finite step numbering" python -m poke_jax.experiments.train $T --workdir $P/inf --config.train.data_dir=$P/run/data --config.train.learning_rate=1e38 --config.train.grad_clip=1e38 --config.train.warmup_steps=0 --config.train.schedule=constant
