#!/usr/bin/env bash
# The shipped default policy, rtcn/pretrained/tcn_6arms: collect all six arms, train with the package defaults,
# pick the best checkpoint on held-out episodes, evaluate cross-robot on them and on freshly collected episodes
# of every arm, export with its model card.
#
#   bash recipes/make_default_policy.sh [WORK_DIR]
#   EMBODIMENT=own bash recipes/make_default_policy.sh [WORK_DIR]   # train on the six arms as robosuite builds them
#
# Stage times of the measured run on 2 CPU cores are in docs/learning.md, section "Six procedural arms".
set -euo pipefail
WORK=${1:-outputs/default_policy}
RTCN=${RTCN:-.venv/bin/rtcn}
DATA="$WORK/dataset"
ARMS="Panda Sawyer IIWA Jaco Kinova3 UR5e"
# Procedural arms by default: every training episode's arm has its links rescaled (`--embodiment scaled`), the
# set-up with the lowest unseen-arm error of docs/RESULTS.md ("Unseen-arm grid, UR5e left out: readers x
# procedural training arms").
EMBODIMENT=${EMBODIMENT:-scaled}

# shellcheck disable=SC2086  # ARMS is a word list
"$RTCN" collect --robots $ARMS --episodes 40 --frames 60 --image-size 128 --seed 7 --workers 2 \
  --embodiment "$EMBODIMENT" --root "$DATA" --repo-id local/rtcn_big
# The keypoint reader (per-camera heatmaps triangulated through the recorded cameras: docs/learning.md, stage
# `reader`), otherwise the package defaults, at batch 32 for 7200 steps (more than rtcn train's 3000: the
# held-out curve of this much data still falls there), the last 10% of each arm's episodes held out, a
# checkpoint and held-out evaluation every 900 steps.
"$RTCN" train --root "$DATA" --out "$WORK/train" --loss supervised --steps 7200 --eval-every 900 -- \
  --policy.reader=keypoint
"$RTCN" best-checkpoint --run-dir "$WORK/train"
"$RTCN" eval --policy "$WORK/train" --root "$DATA" --out "$WORK/eval" --workers 2
# Fresh episodes (another seed: new motions and randomization) of every arm as robosuite builds it, the arms
# users film, watched by the selected checkpoint; the card's per-arm table comes from them (prediction is per
# source arm, so two targets suffice for it).
# shellcheck disable=SC2086
"$RTCN" collect --robots $ARMS --episodes 4 --frames 60 --image-size 128 --seed 1007 --workers 2 \
  --root "$WORK/fresh" --repo-id local/rtcn_fresh
"$RTCN" eval --policy "$WORK/train" --root "$WORK/fresh" --out "$WORK/eval_fresh" --targets Panda UR5e --workers 2
"$RTCN" export-policy --checkpoint "$WORK/train" --metrics "$WORK/eval_fresh/metrics.json" --repo-id rtcn/tcn_6arms \
  --recipe "bash recipes/make_default_policy.sh" --out rtcn/pretrained/tcn_6arms
