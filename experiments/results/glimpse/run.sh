#!/usr/bin/env bash
# The angle and length heads' pixel glimpse (model.glimpse=24: both images' 24 x 24 pixels
# around the location) on the main job's dataset and its 800 steps of 64, on 2 CPU cores
# (about 6 minutes a run alone), then greedy in closed loop on the 32 tasks a suite of
# poker_cpu.md (about 15 minutes a run alone), against the main job's model without it
# (location_map/'s locmap runs, the same config but for the glimpse) and blob:
#   bash experiments/results/glimpse/run.sh OUT [SEEDS]
# (The runs behind glimpse/'s files ran two at a time on the 2 cores: their training
# seconds in results.jsonl are not those of one run alone.)
# Each run's validation (the whole split, teacher-forced as in training) is one JSON line
# in OUT/results.jsonl; the greedy decoding's own open-loop figures in OUT/decode.jsonl.
set -euo pipefail
out=${1:?usage: run.sh OUT [SEEDS]}; seeds=${2:-0,1,2}; mkdir -p "$out"
results=experiments/results
[ -d "$out/arena/data" ] || python -m poke_jax.experiments.generate --workdir "$out/arena" \
    --config.data.no_poke_distance=0.015 | tail -1
for seed in ${seeds//,/ }; do
  python experiments/sweep.py --data_dir "$out/arena/data" --out "$out" --seeds $seed \
    glimpse:model.glimpse=24 | grep '^{' | tee -a "$out/results.jsonl"
  python experiments/decode_accuracy.py --views none "$out/glimpse_s$seed" | tee -a "$out/decode.jsonl"
  python -m poke_jax.experiments.evaluate --workdir "$out/glimpse_s$seed" \
    --out "$out/eval_glimpse_s$seed" --config.eval.suites=near,far,single \
    --config.eval.planners=greedy --config.eval.num_episodes=32
  # Task by task against the same seed without the glimpse, and against blob.
  python experiments/compare_planners.py "$out/eval_glimpse_s$seed/metrics.json" \
    --against $results/location_map/eval_locmap_s$seed.json
  python experiments/compare_planners.py "$out/eval_glimpse_s$seed/metrics.json" \
    --against $results/poker_cpu/joint_default_near_far_single.json | grep blob
done
# The glimpse with the goal offset (model.goal_offset), seed 0, against the glimpse alone.
python experiments/sweep.py --data_dir "$out/arena/data" --out "$out" --seeds 0 \
  glimpse_goaloff:model.glimpse=24,model.goal_offset=True | grep '^{' | tee -a "$out/results.jsonl"
python experiments/decode_accuracy.py --views none "$out/glimpse_goaloff_s0" | tee -a "$out/decode.jsonl"
python -m poke_jax.experiments.evaluate --workdir "$out/glimpse_goaloff_s0" \
  --out "$out/eval_glimpse_goaloff_s0" --config.eval.suites=near,far,single \
  --config.eval.planners=greedy --config.eval.num_episodes=32
python experiments/compare_planners.py "$out/eval_glimpse_goaloff_s0/metrics.json" \
  --against "$out/eval_glimpse_s0/metrics.json"
# The three seeds pooled per task against blob, with and without the glimpse.
python experiments/pool_seeds.py --reference $results/poker_cpu/joint_default_near_far_single.json \
  "glimpse=$(for s in 0 1 2; do echo -n "$out/eval_glimpse_s$s/metrics.json,"; done | sed 's/,$//')" \
  "without=$(for s in 0 1 2; do echo -n "$results/location_map/eval_locmap_s$s.json,"; done | sed 's/,$//')"
