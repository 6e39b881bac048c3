#!/usr/bin/env bash
# The smoke pipeline's outputs in one folder, to fingerprint before and after a refactor
# (scripts/tools/fingerprint_outputs.py): scenes, labels, a model, fixed gains, a report,
# plan --scenes and plan --depth on both shipped examples. Usage: smoke_outputs.sh OUT
set -euo pipefail
OUT=${1:?usage: smoke_outputs.sh OUT}
PY=${PY:-python}
cf() { "$PY" -c 'from cfplan.cli import main; main()' "$@"; }
task() { "$PY" -c "import yaml,sys; print(*yaml.safe_load(open(sys.argv[1]))[sys.argv[2]])" "$1" "$2"; }
S="--config configs/smoke.yaml"
EX=cfplan/assets/examples
mkdir -p "$OUT"
cf gen-scenes --n 6 --seed 0 --out "$OUT/train.h5" $S
cf gen-scenes --n 3 --seed 1 --out "$OUT/test.h5" $S
cf label --scenes "$OUT/train.h5" --out "$OUT/labels.h5" --evals 12 --batch 6 --workers 2 $S
cf train --scenes "$OUT/train.h5" --labels "$OUT/labels.h5" --out "$OUT/model.pt" --epochs 8 --batch 3 --device cpu $S
cf tune-fixed --scenes "$OUT/train.h5" --out "$OUT/fixed.yaml" --evals 12 --batch 6 $S
cf evaluate --scenes "$OUT/test.h5" --model "$OUT/model.pt" --fixed "$OUT/fixed.yaml" --out "$OUT/report" $S
cf plan --scenes "$OUT/test.h5" --index 0 --out "$OUT/plan_scene_0" $S || [ $? -eq 1 ]
for i in 0 1; do
  cf plan --depth $EX/depth_$i.png --camera $EX/camera_$i.yaml --candidates 8 --pick first \
    --goal $(task $EX/task_$i.yaml goal) --start-q $(task $EX/task_$i.yaml start_q) \
    --out "$OUT/plan_depth_$i" || [ $? -eq 1 ]
done
