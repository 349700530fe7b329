#!/usr/bin/env bash
# Accuracy benchmark: collect 4 arms x 40 episodes x 120 frames (2 cameras, randomized every frame), train
# single-view TCN, multi-view TCN and the supervised-only baseline on the training episodes (plus TCN and
# supervised without one arm), evaluate all on the held-out episodes and leave-one-robot-out, and write the
# comparison table and wall times to docs/RESULTS.md.
#
#   bash recipes/benchmark.sh                                    # the real run, about 3-5 hours on 2 CPU cores
#   EPISODES=2 FRAMES=24 STEPS=2 EVAL_STEPS=1 RESULTS_TITLE= OUT=/tmp/bench bash recipes/benchmark.sh  # smoke
#
# Budget on 2 cores, measured on a run of 4 arms x 20 episodes x 60 frames (docs/RESULTS.md has its stage
# times): collection ~15 frames/s with 2 workers (64 px, randomized every frame), so the 19200 frames here take
# ~25 min; training 0.4-1 s per step (batch 8, 64 px; the multi-view loss is faster), so 5 runs x 3000 steps take
# ~2-3 h; the evals ~10 s per (episode, target) pair, 224 pairs: ~40 min. 600 steps per run were far too few: losses had barely
# moved from the mean-position level, so the default is 3000 (raise it if you have the time).
set -euo pipefail
cd "$(dirname "$0")/.."

OUT=${OUT:-outputs/benchmark}
EPISODES=${EPISODES:-40}        # per arm
FRAMES=${FRAMES:-120}
IMAGE_SIZE=${IMAGE_SIZE:-64}
WORKERS=${WORKERS:-2}
STEPS=${STEPS:-3000}
BATCH=${BATCH:-8}
EVAL_SPLIT=${EVAL_SPLIT:-0.1}   # the last ceil(EPISODES * EVAL_SPLIT) episodes of each arm are held out
EVAL_STEPS=${EVAL_STEPS:-500}   # held-out loss every this many training steps
HOLDOUT=${HOLDOUT:-Jaco}        # the arm left out for leave-one-robot-out
RESULTS_TITLE=${RESULTS_TITLE-"Benchmark: cross-robot imitation (${EPISODES} episodes x ${FRAMES} frames per arm, ${STEPS} steps)"}
REPO_ID=local/rtcn_benchmark
PY=${PY:-.venv/bin/python}
RTCN=${RTCN:-.venv/bin/rtcn}
export MUJOCO_GL=${MUJOCO_GL:-egl}

DATA="$OUT/dataset"
TIMES="$OUT/wall_times.md"
mkdir -p "$OUT"
[ -f "$TIMES" ] || printf '| stage | wall time (min) |\n|---|---|\n' > "$TIMES"  # a resumed run appends
stage() {  # stage NAME CMD...: run CMD, log its wall time
  local name=$1 start=$SECONDS
  shift
  echo "=== $name"
  "$@"
  printf '| %s | %.1f |\n' "$name" "$(echo "($SECONDS - $start) / 60" | bc -l)" >> "$TIMES"
}

if [ ! -f "$DATA/meta/rtcn_collection.json" ]; then
  rm -rf "$DATA"  # an unfinished collection: start over
  stage "collect" "$RTCN" collect --root "$DATA" --repo-id "$REPO_ID" --episodes "$EPISODES" --frames "$FRAMES" \
    --image-size "$IMAGE_SIZE" --cameras front side --randomize every-frame --workers "$WORKERS"
fi

# Episode lists from LeRobot's own split rule: held out (every arm), and training episodes without $HOLDOUT.
HELDOUT=$("$RTCN" episodes --root "$DATA" --held-out "$EVAL_SPLIT")
NO_HOLDOUT=$("$RTCN" episodes --root "$DATA" --exclude-robot "$HOLDOUT")

train() {  # train NAME LOSS [EPISODES]: one lerobot-train run of the tcn policy (`rtcn train` saves train.log)
  local name=$1 loss=$2 episodes=${3:-}
  [ -e "$OUT/train/$name/checkpoints/last" ] && { echo "=== train $name: done before, kept"; return; }
  rm -rf "${OUT:?}/train/$name"  # an unfinished run: start over
  stage "train $name" "$RTCN" train --root "$DATA" --repo-id "$REPO_ID" --out "$OUT/train/$name" \
    --loss "$loss" --steps "$STEPS" --batch-size "$BATCH" -- "--dataset.eval_split=$EVAL_SPLIT" \
    "--eval_steps=$EVAL_STEPS" "--log_freq=$(( STEPS < 20 ? 1 : STEPS / 20 ))" "--save_freq=$STEPS" \
    "--num_workers=1" ${episodes:+"--dataset.episodes=[$episodes]"}
}

train tcn triplet
train mv_tcn mv_triplet
train supervised supervised
train "tcn_no_$HOLDOUT" triplet "$NO_HOLDOUT"
train "supervised_no_$HOLDOUT" supervised "$NO_HOLDOUT"

stage "eval (all runs)" "$RTCN" compare --root "$DATA" --out "$OUT/eval" \
  --episodes ${HELDOUT//,/ } \
  --policy "tcn=$OUT/train/tcn" --policy "mv_tcn=$OUT/train/mv_tcn" --policy "supervised=$OUT/train/supervised" \
  --loo "$HOLDOUT=tcn=$OUT/train/tcn_no_$HOLDOUT" --loo "$HOLDOUT=supervised=$OUT/train/supervised_no_$HOLDOUT"

cat "$TIMES"
if [ -n "$RESULTS_TITLE" ]; then
  SETTINGS="EPISODES=$EPISODES FRAMES=$FRAMES IMAGE_SIZE=$IMAGE_SIZE WORKERS=$WORKERS STEPS=$STEPS BATCH=$BATCH"
  SETTINGS="$SETTINGS EVAL_SPLIT=$EVAL_SPLIT EVAL_STEPS=$EVAL_STEPS HOLDOUT=$HOLDOUT OUT=$OUT"
  printf '%s\n' "Held-out episodes: LeRobot's split, the last $(echo "$EVAL_SPLIT * 100" | bc)% of each arm." \
    "Leave-one-robot-out rows: policies trained without that arm, evaluated with it as the only source on" \
    "the same held-out episodes." > "$OUT/settings.md"
  printf 'Wall times:\n' > "$OUT/wall_times_title.md"
  "$PY" benchmarks/results.py --title "$RESULTS_TITLE" --command "$SETTINGS bash recipes/benchmark.sh" \
    "$OUT/settings.md" "$OUT/eval/comparison.md" "$OUT/wall_times_title.md" "$TIMES"
fi
