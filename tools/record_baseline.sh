#!/usr/bin/env bash
# Per-episode records of the shipped results on a tree (peg 8 mm and perfect, the tight
# condition, pick-and-place, screw, the front end's benchmark), to check a refactor changes
# no episode. About 8 minutes on one quiet core.
# usage: tools/record_baseline.sh TREE OUTDIR   (then tools/compare_records.py BASE_DIR NEW_DIR)
set -u
PY=${PY:-$(cd "$(dirname "$0")/.." && pwd)/.venv/bin/python}   # this checkout's venv
TREE=$1; mkdir -p "$2"; OUT=$(cd "$2" && pwd); cd "$TREE"
t() { echo "== $1"; /usr/bin/time -f "%e s" "${@:2}" > $OUT/$1.log 2>&1; echo "rc $?"; tail -1 $OUT/$1.log; }
t peg_8mm $PY -m apps.insert --policy nominal,spiral,residual:models/policies/residual.pt --episodes 20 --seed 100000 --hole-xy-error 0.008 --json $OUT/peg_8mm.json
t peg_perfect $PY -m apps.insert --policy nominal --episodes 5 --seed 1000 --json $OUT/peg_perfect.json
t tight $PY -m apps.insert --scenario models/scenarios/peg_in_hole_tight.yaml --policy nominal,spiral,residual:models/policies/residual_tight.pt --episodes 8 --seed 100000 --json $OUT/tight.json
t pick $PY -m apps.run_task pick_and_place --episodes 8 --seed 0 --pose-error 0.005 --yaw-error 0.0873 --json $OUT/pick.json
t screw $PY -m apps.run_task screw --episodes 4 --seed 0 --pose-error 0.002 --yaw-error 0.174533 --json $OUT/screw.json
t bench_reproduce $PY -m apps.bench_reproduce --per-class 2 --json $OUT/bench_reproduce.json
