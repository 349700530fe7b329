#!/usr/bin/env bash
# The shipped default policy, rtcn/pretrained/tcn_4arms: collect, train with the package defaults, pick the
# best checkpoint on held-out episodes, evaluate cross-robot, export with its model card.
#
#   bash recipes/make_default_policy.sh [WORK_DIR]
#
# About 7 min of collection, 55 min of training and 10 min of evaluation on 2 CPU cores (docs/learning.md,
# section "More data", has the measured run).
set -euo pipefail
WORK=${1:-outputs/default_policy}
RTCN=${RTCN:-.venv/bin/rtcn}
DATA="$WORK/dataset"

"$RTCN" collect --robots Panda Sawyer IIWA Jaco --episodes 40 --frames 60 --image-size 128 --seed 7 --workers 2 \
  --root "$DATA" --repo-id local/rtcn_big
# The package defaults at batch 32 for 7200 steps (more than rtcn train's 3000: the held-out curve of this
# much data still falls there), the last 10% of each arm's episodes held out, a checkpoint and held-out
# evaluation every 900 steps.
"$RTCN" train --root "$DATA" --out "$WORK/train" --loss supervised --steps 7200 --eval-every 900
"$RTCN" best-checkpoint --run-dir "$WORK/train"
"$RTCN" eval --policy "$WORK/train" --root "$DATA" --out "$WORK/eval"
"$RTCN" export-policy --checkpoint "$WORK/train" --metrics "$WORK/eval/metrics.json" --repo-id rtcn/tcn_4arms \
  --recipe "bash recipes/make_default_policy.sh" --out rtcn/pretrained/tcn_4arms
