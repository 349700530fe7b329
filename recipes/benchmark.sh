#!/usr/bin/env bash
# Accuracy benchmark: collect robosuite's six arms (the collector's default) x 20 episodes x 60 frames (2 cameras, 128 px, randomized every frame), train
# the default (regression only), single-view TCN and multi-view TCN on the training episodes (plus the default
# without one arm), evaluate all on the held-out episodes and leave-one-robot-out, and write the comparison
# table and wall times to docs/RESULTS.md. Sized for one session on 2 CPU cores: the training runs are the
# recipes at STEPS steps each; stage wall times are written beside the table.
#
#   bash recipes/benchmark.sh
#   EPISODES=2 FRAMES=24 STEPS=2 RESULTS_TITLE= OUT=/tmp/bench bash recipes/benchmark.sh  # smoke
#
set -euo pipefail
cd "$(dirname "$0")/.."

OUT=${OUT:-outputs/benchmark}
EPISODES=${EPISODES:-20}        # per arm
FRAMES=${FRAMES:-60}
IMAGE_SIZE=${IMAGE_SIZE:-128}
WORKERS=${WORKERS:-2}           # collection and eval processes
STEPS=${STEPS:-1200}
EVAL_SPLIT=0.1                  # rtcn train's split: the last ceil(EPISODES / 10) episodes of each arm are held out
HOLDOUT=${HOLDOUT:-Jaco}        # the arm left out for leave-one-robot-out
RESULTS_TITLE=${RESULTS_TITLE-"Benchmark: cross-robot imitation (${EPISODES} episodes x ${FRAMES} frames per arm, ${STEPS} steps)"}
REPO_ID=local/rtcn_benchmark
PY=${PY:-.venv/bin/python}
RTCN=${RTCN:-.venv/bin/rtcn}
export MUJOCO_GL=${MUJOCO_GL:-egl}

DATA="$OUT/dataset"
source recipes/stage.sh
collect_once "$DATA"

# Episode lists from LeRobot's own split rule: held out (every arm), and training episodes without $HOLDOUT.
HELDOUT=$("$RTCN" episodes --root "$DATA" --held-out "$EVAL_SPLIT")
NO_HOLDOUT=$("$RTCN" episodes --root "$DATA" --exclude-robot "$HOLDOUT")

train() {  # train NAME RECIPE [EPISODES]: one recipe run (rtcn train + best-checkpoint; train.log kept)
  local name=$1 recipe=$2 episodes=${3:-}
  [ -e "$OUT/train/$name/best_checkpoint.json" ] && { echo "=== train $name: done before, kept"; return; }
  rm -rf "${OUT:?}/train/$name"  # an unfinished run: start over
  # rtcn train's defaults hold out the last 10% of each arm and checkpoint every 375 steps (and at the end).
  STEPS=$STEPS RTCN=$RTCN stage "train $name" bash "recipes/$recipe.sh" "$DATA" "$OUT/train/$name" \
    ${episodes:+"--dataset.episodes=[$episodes]"}
}

train supervised train_supervised
train tcn train_tcn
train mv_tcn train_mvtcn
train "supervised_no_$HOLDOUT" train_supervised "$NO_HOLDOUT"

stage "eval (all runs)" "$RTCN" compare --root "$DATA" --out "$OUT/eval" --workers "$WORKERS" \
  --episodes ${HELDOUT//,/ } \
  --policy "tcn=$OUT/train/tcn" --policy "mv_tcn=$OUT/train/mv_tcn" --policy "supervised=$OUT/train/supervised" \
  --loo "$HOLDOUT=supervised=$OUT/train/supervised_no_$HOLDOUT"

cat "$TIMES"
if [ -n "$RESULTS_TITLE" ]; then
  SETTINGS="EPISODES=$EPISODES FRAMES=$FRAMES IMAGE_SIZE=$IMAGE_SIZE WORKERS=$WORKERS STEPS=$STEPS"
  SETTINGS="$SETTINGS EVAL_SPLIT=$EVAL_SPLIT HOLDOUT=$HOLDOUT OUT=$OUT"
  printf '%s\n' "Held-out episodes: LeRobot's split, the last $(echo "$EVAL_SPLIT * 100" | bc)% of each arm." \
    "Leave-one-robot-out rows: policies trained without that arm, evaluated with it as the only source on" \
    "the same held-out episodes." \
    "Policies: supervised = recipes/train_supervised.sh (regression only); tcn = recipes/train_tcn.sh (single-view" \
    "triplet at weight 0.4, 7-frame stacks); mv_tcn = recipes/train_mvtcn.sh (multi-view n-pairs at weight 0.4," \
    "colour channels shuffled per image)." > "$OUT/settings.md"
  printf 'Wall times:\n' > "$OUT/wall_times_title.md"
  "$PY" benchmarks/results.py --title "$RESULTS_TITLE" --command "$SETTINGS bash recipes/benchmark.sh" \
    "$OUT/settings.md" "$OUT/eval/comparison.md" "$OUT/wall_times_title.md" "$TIMES"
fi
