#!/usr/bin/env bash
# The shipped default policy, rtcn/pretrained/tcn_6arms: collect all six arms from three cameras, train the
# keypoint reader with the best set-up of docs/RESULTS.md ("Unseen-arm: the best set-up on four folds"), pick the
# best checkpoint on held-out episodes, evaluate cross-robot on them, on freshly collected episodes of every
# arm and on two arms it never trained on (Arx5, VX300S), export with its model card.
#
#   bash recipes/make_default_policy.sh [WORK_DIR]
#   STEPS=7200 EMBODIMENT=own bash recipes/make_default_policy.sh [WORK_DIR]   # more steps; only the arms as built
#
# Stage times of the measured run are in its WORK_DIR/wall_times.md (docs/learning.md says where they went).
set -euo pipefail
cd "$(dirname "$0")/.."
WORK=${1:-outputs/default_policy}
OUT=$WORK  # recipes/stage.sh writes its stage times under OUT
RTCN=${RTCN:-.venv/bin/rtcn}
DATA="$WORK/dataset"
ARMS="Panda Sawyer IIWA Jaco Kinova3 UR5e"
UNSEEN_ARMS="Arx5 VX300S"  # robosuite-models' arms: never in the training set, the card's unseen-arm row
CAMERAS="front side diagonal"
# The six arms mixed (mix): a third of the episodes as robosuite builds them, a third rescaled, a third generated arms.
# With this reader it read every unseen arm better than the arms as built alone, at a small cost on those
# (docs/RESULTS.md "Unseen-arm benchmark of record" and "Shipped default policy: every arm").
EMBODIMENT=${EMBODIMENT:-mix}
STEPS=${STEPS:-3600}
# The best set-up of the unseen-arm folds: the encoder-decoder trunk, a learned confidence per view, every joint's
# heatmap supervised, and at inference a view that disagrees with the others reweighted (4 px Cauchy scale).
TRAIN_FLAGS="--policy.reader=keypoint --policy.backbone=encdec --policy.view_confidence=true
  --policy.joint_keypoints=true --policy.robust_triangulation_px=4"
export MUJOCO_GL=${MUJOCO_GL:-egl}
source recipes/stage.sh

# shellcheck disable=SC2086  # ARMS, CAMERAS and TRAIN_FLAGS are word lists
[ -f "$DATA/meta/rtcn_collection.json" ] || stage "collect" "$RTCN" collect --robots $ARMS --episodes 40 --frames 60 \
  --image-size 128 --cameras $CAMERAS --seed 7 --workers 2 --embodiment "$EMBODIMENT" --root "$DATA" \
  --repo-id local/rtcn_big
# Batch 32, the last 10% of each arm's episodes held out, a checkpoint and held-out evaluation every STEPS/4.
# shellcheck disable=SC2086
[ -f "$WORK/train/best_checkpoint.json" ] || {
  stage "train" "$RTCN" train --root "$DATA" --out "$WORK/train" --loss supervised --steps "$STEPS" \
    --eval-every $((STEPS / 4)) -- $TRAIN_FLAGS
  stage "best-checkpoint" "$RTCN" best-checkpoint --run-dir "$WORK/train"
}
# Prediction is per source arm, so two imitating arms suffice for every table below.
stage "eval held-out" "$RTCN" eval --policy "$WORK/train" --root "$DATA" --out "$WORK/eval" --targets Panda UR5e \
  --workers 2
# Fresh episodes (another seed: new motions and randomization) of every arm as robosuite builds it, the arms
# users film, watched by the selected checkpoint; the card's per-arm table comes from them.
# shellcheck disable=SC2086
[ -f "$WORK/fresh/meta/rtcn_collection.json" ] || stage "collect fresh" "$RTCN" collect --robots $ARMS --episodes 4 \
  --frames 60 --image-size 128 --cameras $CAMERAS --seed 1007 --workers 2 --root "$WORK/fresh" \
  --repo-id local/rtcn_fresh
stage "eval fresh" "$RTCN" eval --policy "$WORK/train" --root "$WORK/fresh" --out "$WORK/eval_fresh" \
  --targets Panda UR5e --workers 2
# shellcheck disable=SC2086
[ -f "$WORK/unseen/meta/rtcn_collection.json" ] || stage "collect unseen" "$RTCN" collect --robots $UNSEEN_ARMS \
  --episodes 4 --frames 60 --image-size 128 --cameras $CAMERAS --seed 1007 --workers 2 --root "$WORK/unseen" \
  --repo-id local/rtcn_unseen_arms
stage "eval unseen" "$RTCN" eval --policy "$WORK/train" --root "$WORK/unseen" --out "$WORK/eval_unseen" \
  --targets Panda UR5e --workers 2
"$RTCN" export-policy --checkpoint "$WORK/train" --metrics "$WORK/eval_fresh/metrics.json" \
  --unseen-metrics "$WORK/eval_unseen/metrics.json" --repo-id rtcn/tcn_6arms \
  --recipe "bash recipes/make_default_policy.sh" --out rtcn/pretrained/tcn_6arms
