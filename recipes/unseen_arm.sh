#!/usr/bin/env bash
# Unseen-arm benchmark: leave-one-arm-out over the six arms. For each left-out arm X in FOLDS, the default
# recipe (regression only, recipes/train_supervised.sh) trains on the other five arms' training episodes; then
# `rtcn eval` watches X's held-out episodes (X is the only source) and replays them on every target, and a second
# eval scores the same policy on its seen arms' held-out episodes (replayed on X). benchmarks/unseen_arm.py writes
# the table (unseen vs seen, raw and smoothed, imitation / floor) into docs/RESULTS.md. Sized for one session
# on 2 CPU cores: STEPS steps per fold (the table says so).
# benchmarks/unseen_arm_grid.py puts several runs (readers x training arms) side by side, fold by fold.
#
#   bash recipes/unseen_arm.sh
#   TRAIN_FLAGS="--policy.reader=keypoint" OUT=outputs/unseen_arm_keypoint bash recipes/unseen_arm.sh  # a reader
#   ROBOTS="Panda Sawyer IIWA Jaco Kinova3 UR5e Arx5 VX300S" DATA=outputs/arms8 OUT=... bash recipes/unseen_arm.sh
#   # eight training arms; TRAIN_ROBOTS="Panda Sawyer IIWA Jaco Kinova3 UR5e" on the same DATA trains on six of them
#   EMBODIMENT=scaled TRAIN_ROBOTS="Panda Sawyer IIWA Jaco Kinova3" FOLDS=UR5e DATA=... OUT=... bash recipes/unseen_arm.sh
#   # procedural arms: the folds train on TRAIN_DATA, TRAIN_ROBOTS collected with every episode's links rescaled;
#   # a third eval watches the training arms as robosuite builds them (those of them in DATA)
#   CAMERAS="front side diagonal" DATA=... OUT=... bash recipes/unseen_arm.sh  # a third camera (default front side)
#   TRAIN_RIG=random CAMERAS="front side diagonal" TRAIN_DATA=... DATA=... OUT=... bash recipes/unseen_arm.sh
#   # the folds train on TRAIN_DATA, every episode filmed by a random rig of as many cameras; the evals watch
#   # DATA's named cameras, read by the keypoint reader as its rig's (rtcn eval says which as which)
#   EPISODES=3 FRAMES=12 STEPS=2 FOLDS="UR5e Panda" RESULTS_TITLE= OUT=/tmp/unseen bash recipes/unseen_arm.sh  # smoke
#
set -euo pipefail
cd "$(dirname "$0")/.."

OUT=${OUT:-outputs/unseen_arm}
EPISODES=${EPISODES:-16}        # per arm
FRAMES=${FRAMES:-60}
IMAGE_SIZE=${IMAGE_SIZE:-128}
WORKERS=${WORKERS:-2}           # collection and eval processes
STEPS=${STEPS:-1200}
FOLDS=${FOLDS:-"UR5e Kinova3 Jaco Panda"}
ROBOTS=${ROBOTS:-"Panda Sawyer IIWA Jaco Kinova3 UR5e"}  # collected into DATA
TRAIN_ROBOTS=${TRAIN_ROBOTS:-$ROBOTS}  # a fold trains on these, less its left-out arm
TRAIN_FLAGS=${TRAIN_FLAGS:-}    # extra lerobot-train flags for every fold, e.g. "--policy.reader=keypoint"
# The arms that replay the left-out arm's predicted paths (unset: rtcn eval's default, the six); the prediction
# columns do not depend on them, the imitation columns do. One arm cuts the unseen eval's replays by six.
TARGETS=${TARGETS:-}
EMBODIMENT=${EMBODIMENT:-own}   # own: the folds train on DATA; scaled, random, mix: on TRAIN_DATA, TRAIN_ROBOTS so built
TRAIN_RIG=${TRAIN_RIG:-named}   # named: TRAIN_DATA filmed by CAMERAS; random: by a random rig per episode (TRAIN_DATA)
EVAL_SPLIT=0.1                  # rtcn train's split: the last ceil(EPISODES / 10) episodes of each arm are held out
# The left-out arm's episodes watched: the last ceil(EPISODES x UNSEEN_SPLIT) (no fold trains on that arm at all;
# 0.5: 8 of 16, where the seen arms' split gives 2 and single folds moved with them).
UNSEEN_SPLIT=${UNSEEN_SPLIT:-0.5}
# random and mix collections name their generated arms' episodes Generated: a fold trains on those too.
GENERATED=$([[ "$EMBODIMENT" = random || "$EMBODIMENT" = mix ]] && echo Generated || true)
ARMS_NOTE=$([ "$TRAIN_ROBOTS" = "Panda Sawyer IIWA Jaco Kinova3 UR5e" ] || echo ", training arms: $TRAIN_ROBOTS")
[ "$EMBODIMENT" = own ] || ARMS_NOTE="$ARMS_NOTE, --embodiment $EMBODIMENT"
[ "$TRAIN_RIG" = named ] || ARMS_NOTE="$ARMS_NOTE, trained on --camera-rig $TRAIN_RIG"
RESULTS_TITLE=${RESULTS_TITLE-"Unseen-arm benchmark (leave one arm out; ${EPISODES} episodes x ${FRAMES} frames per arm, ${STEPS} steps per fold${TRAIN_FLAGS:+, $TRAIN_FLAGS}$ARMS_NOTE)"}
REPO_ID=local/rtcn_unseen
PY=${PY:-.venv/bin/python}
RTCN=${RTCN:-.venv/bin/rtcn}
export MUJOCO_GL=${MUJOCO_GL:-egl}

DATA=${DATA:-$OUT/dataset}
TRAIN_DATA=$([ "$EMBODIMENT" = own ] && [ "$TRAIN_RIG" = named ] && echo "$DATA" || echo "${TRAIN_DATA:-$OUT/train_dataset}")
TRAIN_CAMERA_FLAGS=$([ "$TRAIN_RIG" = named ] || echo "--camera-rig random --cameras-per-episode $(wc -w <<< "${CAMERAS:-front side}")")
source recipes/stage.sh
# shellcheck disable=SC2086  # ROBOTS is a word list
collect_once "$DATA" --robots $ROBOTS
# shellcheck disable=SC2086
[ "$TRAIN_DATA" = "$DATA" ] || CAMERA_FLAGS=$TRAIN_CAMERA_FLAGS collect_once "$TRAIN_DATA" --robots $TRAIN_ROBOTS \
  --embodiment "$EMBODIMENT"

for ARM in $FOLDS; do
  RUN="$OUT/train/no_$ARM"
  OTHERS=$(for R in $TRAIN_ROBOTS; do [ "$R" = "$ARM" ] || echo "$R"; done)
  if [ ! -e "$RUN/best_checkpoint.json" ]; then
    rm -rf "$RUN"  # an unfinished run: start over
    # shellcheck disable=SC2086
    TRAIN=$("$RTCN" episodes --root "$TRAIN_DATA" --robots $OTHERS $GENERATED)
    # shellcheck disable=SC2086  # TRAIN_FLAGS is a word list
    STEPS=$STEPS RTCN=$RTCN stage "train no_$ARM" bash recipes/train_supervised.sh "$TRAIN_DATA" "$RUN" \
      "--dataset.episodes=[$TRAIN]" $TRAIN_FLAGS
  fi
  UNSEEN=$("$RTCN" episodes --root "$DATA" --robots "$ARM" --held-out "$UNSEEN_SPLIT")
  # shellcheck disable=SC2086
  SEEN=$("$RTCN" episodes --root "$TRAIN_DATA" --robots $OTHERS $GENERATED --held-out "$EVAL_SPLIT")
  [ -f "$OUT/eval/no_$ARM/unseen/metrics.json" ] || stage "eval no_$ARM, $ARM watched" \
    "$RTCN" eval --policy "$RUN" --root "$DATA" --out "$OUT/eval/no_$ARM/unseen" --holdout-robot "$ARM" \
    --workers "$WORKERS" --episodes ${UNSEEN//,/ } ${TARGETS:+--targets $TARGETS}
  [ -f "$OUT/eval/no_$ARM/seen/metrics.json" ] || stage "eval no_$ARM, seen arms watched" \
    "$RTCN" eval --policy "$RUN" --root "$TRAIN_DATA" --out "$OUT/eval/no_$ARM/seen" --targets "$ARM" \
    --workers "$WORKERS" --episodes ${SEEN//,/ }
  # Procedural arms or a random rig: the same policy on the arms drawn from, as robosuite builds them and filmed
  # by the named cameras (in DATA).
  BASE=$(for R in $OTHERS; do [[ " $ROBOTS " != *" $R "* ]] || echo "$R"; done)
  if [ "$TRAIN_DATA" != "$DATA" ] && [ -n "$BASE" ] && [ ! -f "$OUT/eval/no_$ARM/base/metrics.json" ]; then
    # shellcheck disable=SC2086
    BASE_EPISODES=$("$RTCN" episodes --root "$DATA" --robots $BASE --held-out "$EVAL_SPLIT")
    stage "eval no_$ARM, base arms watched" "$RTCN" eval --policy "$RUN" --root "$DATA" \
      --out "$OUT/eval/no_$ARM/base" --targets "$ARM" --workers "$WORKERS" --episodes ${BASE_EPISODES//,/ }
  fi
done

cat "$TIMES"
if [ -n "$RESULTS_TITLE" ]; then
  SETTINGS="EPISODES=$EPISODES FRAMES=$FRAMES IMAGE_SIZE=$IMAGE_SIZE WORKERS=$WORKERS STEPS=$STEPS FOLDS=\"$FOLDS\" OUT=$OUT"
  [ -z "$TRAIN_FLAGS" ] || SETTINGS="$SETTINGS TRAIN_FLAGS=\"$TRAIN_FLAGS\""
  [ -z "$TARGETS" ] || SETTINGS="$SETTINGS TARGETS=\"$TARGETS\""
  [ -z "${CAMERAS:-}" ] || SETTINGS="$SETTINGS CAMERAS=\"$CAMERAS\""
  [ "$ROBOTS" = "Panda Sawyer IIWA Jaco Kinova3 UR5e" ] || SETTINGS="$SETTINGS ROBOTS=\"$ROBOTS\""
  [ "$TRAIN_ROBOTS" = "$ROBOTS" ] || SETTINGS="$SETTINGS TRAIN_ROBOTS=\"$TRAIN_ROBOTS\""
  [ "$DATA" = "$OUT/dataset" ] || SETTINGS="$SETTINGS DATA=$DATA"
  [ "$EMBODIMENT" = own ] || SETTINGS="$SETTINGS EMBODIMENT=$EMBODIMENT"
  [ "$TRAIN_RIG" = named ] || SETTINGS="$SETTINGS TRAIN_RIG=$TRAIN_RIG"
  [ "$TRAIN_DATA" = "$DATA" ] || SETTINGS="$SETTINGS TRAIN_DATA=$TRAIN_DATA"
  # shellcheck disable=SC2086
  "$PY" benchmarks/unseen_arm.py --out "$OUT" --folds $FOLDS --title "$RESULTS_TITLE" \
    --command "$SETTINGS bash recipes/unseen_arm.sh" --train-flags="$TRAIN_FLAGS" --train-robots $TRAIN_ROBOTS \
    --embodiment "$EMBODIMENT"
fi
