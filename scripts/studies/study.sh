#!/usr/bin/env bash
# A small end-to-end study at the default (paper) settings: does the learned predictor beat
# the baselines? Usage: bash scripts/studies/study.sh [OUT_DIR] [N_TRAIN] [N_TEST] [WORKERS]
# Outputs land in OUT_DIR (default data/study); rerunning resumes every stage.
set -euo pipefail
cd "$(dirname "$0")/.."
OUT=${1:-data/study}
N_TRAIN=${2:-40}
N_TEST=${3:-10}
WORKERS=${4:-2}
CF=.venv/bin/cfplan
mkdir -p "$OUT"
$CF gen-scenes --n "$N_TRAIN" --seed 100 --out "$OUT/train.h5"
$CF gen-scenes --n "$N_TEST" --seed 200 --out "$OUT/test.h5"
$CF label --scenes "$OUT/train.h5" --out "$OUT/labels.h5" --workers "$WORKERS"
$CF label --scenes "$OUT/test.h5" --out "$OUT/test_labels.h5" --workers "$WORKERS"
$CF tune-fixed --scenes "$OUT/train.h5" --out "$OUT/fixed.yaml" --workers "$WORKERS"
$CF train --scenes "$OUT/train.h5" --labels "$OUT/labels.h5" --out "$OUT/model.pt" --device auto
$CF evaluate --scenes "$OUT/test.h5" --model "$OUT/model.pt" --fixed "$OUT/fixed.yaml" \
  --labels "$OUT/test_labels.h5" --out "$OUT/report"
cat "$OUT/report/report.md"
