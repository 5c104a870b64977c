#!/usr/bin/env bash
# One trunk for the three heads against a trunk of their own for the angle and length heads
# (model.split_trunk), same data and steps, seeds $SEEDS (default 0 1):
#   bash experiments/results/split_trunk/run.sh OUT
# (a) the 2-D world: 20,000 pairs of sim2d_cpu (32 x 32), 1,500 steps of 64;
# (b) the arena: the main job's dataset (15,000 pairs, 64 x 64), its 800 steps, seeds
# $ARENA_SEEDS (default 0 1).
# Each run's last validation (the whole split) goes to OUT/results.jsonl.
set -euo pipefail
out=${1:?usage: run.sh OUT}; mkdir -p "$out"
summary() {  # NAME WORKDIR: the run's last validation as one JSON line
  python - "$1" "$2" <<'P' | tee -a "$out/results.jsonl"
import json, sys
rows = [json.loads(l) for l in open(sys.argv[2] + '/metrics.jsonl')]
v = [r for r in rows if r.get('split') == 'validation'][-1]
keys = ('step', 'location_acc', 'angle_acc', 'length_acc', 'length_ce', 'no_poke_recall',
        'no_poke_false', 'no_poke_share', 'inverse_loss')
print(json.dumps({'run': sys.argv[1], **{k: v[k] for k in keys}}))
P
}
[ -d "$out/plane/data" ] || python -m poke_jax.experiments.generate --workdir "$out/plane" \
  --config=poke_jax/configs/default.py:sim2d_cpu --config.data.num_pokes=20000 | tail -1
[ -d "$out/arena/data" ] || python -m poke_jax.experiments.generate --workdir "$out/arena" \
    --config.data.no_poke_distance=0.015 | tail -1
for seed in ${SEEDS:-0 1}; do
  for split in True False; do
    name=plane_split${split}_s$seed
    python -m poke_jax.experiments.train --workdir "$out/$name" \
      --config=poke_jax/configs/default.py:sim2d_cpu --config.seed=$seed \
      --config.train.data_dir="$out/plane/data" --config.model.split_trunk=$split > "$out/$name.log" 2>&1
    summary $name "$out/$name"
  done
done
for seed in ${ARENA_SEEDS:-0 1}; do
  for split in True False; do
    name=arena_split${split}_s$seed
    python -m poke_jax.experiments.train --workdir "$out/$name" --config.seed=$seed \
      --config.train.data_dir="$out/arena/data" --config.model.split_trunk=$split \
      --config.model.location_map=False > "$out/$name.log" 2>&1
    summary $name "$out/$name"
  done
done
