#!/usr/bin/env bash
# The shipped default policy, rtcn/pretrained/tcn_4arms: collect, train with the package defaults, pick the
# best checkpoint on held-out episodes, evaluate cross-robot, export with its model card.
#
#   bash recipes/make_default_policy.sh [WORK_DIR]
#
# About 12 min of collection and 45 min of training on 2 CPU cores (docs/learning.md has the measured run).
set -euo pipefail
WORK=${1:-outputs/default_policy}
RTCN=${RTCN:-.venv/bin/rtcn}
DATA="$WORK/dataset"

"$RTCN" collect --robots Panda Sawyer IIWA Jaco --episodes 30 --frames 60 --image-size 128 --seed 1 --workers 2 \
  --root "$DATA" --repo-id local/rtcn_study
# rtcn train's defaults: 3000 steps of batch 32, the last 10% of each arm's episodes held out, a checkpoint
# and held-out evaluation every 375 steps.
"$RTCN" train --root "$DATA" --out "$WORK/train" --loss supervised
"$RTCN" best-checkpoint --run-dir "$WORK/train"
"$RTCN" eval --policy "$WORK/train" --root "$DATA" --out "$WORK/eval"
"$RTCN" export-policy --checkpoint "$WORK/train" --metrics "$WORK/eval/metrics.json" --repo-id rtcn/tcn_4arms \
  --recipe "bash recipes/make_default_policy.sh" --out rtcn/pretrained/tcn_4arms
