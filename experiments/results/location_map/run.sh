#!/usr/bin/env bash
# The location head's map of cell logits (model.location_map), the square's symmetries as
# augmentation (train.augment=flips, dihedral) and as decoding views (eval.symmetry), on
# the main job's dataset and its 800 steps of 64, on 2 CPU cores (about 5 minutes a run
# alone), then greedy in closed loop on the 32 tasks a suite of poker_cpu.md (about 15
# minutes a run):
#   bash experiments/results/location_map/run.sh OUT
# The runs without the map (arena_splitTrue_s0 to _s2) have the config of split_trunk/run.sh's
# split-trunk runs (its results.jsonl holds seeds 0 and 1, this one's seed 2). Each run's
# validation (the whole split, teacher-forced as in training) is one JSON line in
# OUT/results.jsonl; the greedy decoding's own open-loop figures in OUT/decode.jsonl.
set -euo pipefail
out=${1:?usage: run.sh OUT}; mkdir -p "$out"
[ -d "$out/arena/data" ] || python -m poke_jax.experiments.generate --workdir "$out/arena" \
    --config.data.no_poke_distance=0.015 | tail -1
sweep() { python experiments/sweep.py --data_dir "$out/arena/data" --out "$out" "$@" \
  | grep '^{' | tee -a "$out/results.jsonl"; }
sweep --seeds 0,1,2 locmap:model.location_map=True
sweep --seeds 0,1 flips:train.augment=flips,model.location_map=False
sweep --seeds 0 dihedral:train.augment=dihedral,model.location_map=False
sweep --seeds 0,1,2 arena_splitTrue:model.location_map=False
sweep --seeds 0 goaloff:model.goal_offset=True
python experiments/decode_accuracy.py --views none "$out/locmap_s0" "$out/locmap_s1" \
  "$out/arena_splitTrue_s0" | tee -a "$out/decode.jsonl"
python experiments/decode_accuracy.py --views none,flips,dihedral "$out/arena_splitTrue_s0" \
  "$out/flips_s0" "$out/dihedral_s0" | tee -a "$out/decode.jsonl"
evaluate() {   # RUN OUT_NAME [overrides]: greedy on near, far, single, 32 tasks a suite.
  local run=$1 name=$2; shift 2
  python -m poke_jax.experiments.evaluate --workdir "$out/$run" --out "$out/eval_$name" \
    --config.eval.suites=near,far,single --config.eval.planners=greedy \
    --config.eval.num_episodes=32 "$@"
}
for seed in 0 1 2; do evaluate locmap_s$seed locmap_s$seed; done
evaluate arena_splitTrue_s2 base_s2
evaluate arena_splitTrue_s0 base_dihedral_views --config.eval.symmetry=dihedral
# Greedy against greedy of the main job without them and against blob on the same tasks
# (poker_cpu.md), task by task.
for name in locmap_s0 locmap_s1 base_dihedral_views; do
  python experiments/compare_planners.py "$out/eval_$name/metrics.json" \
    --against experiments/results/poker_cpu/joint_default_near_far_single.json
done
# Seed 2 with and without the map, each against the other and against blob on the same tasks.
python experiments/compare_planners.py "$out/eval_locmap_s2/metrics.json" \
  --against "$out/eval_base_s2/metrics.json"
python experiments/compare_planners.py "$out/eval_locmap_s2/metrics.json" \
  --against experiments/results/poker_cpu/joint_default_near_far_single.json | grep blob
python experiments/compare_planners.py "$out/eval_base_s2/metrics.json" \
  --against experiments/results/poker_cpu/joint_default_near_far_single.json | grep blob
# The three seeds pooled, per task, against blob (the files above as committed here).
python experiments/results/location_map/three_seeds.py
