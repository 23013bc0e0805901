#!/usr/bin/env bash
# The checks a CUDA machine runs once, in one command: the tests that do not depend on the backend (all but the
# end-to-end `slow` ones), then every benchmark, all with CLAYBENCH_BACKEND=cuda, each benchmark's JSON and every
# log into one folder (default $OUT, else out/device). Each step has its own time limit and a failed step does not
# stop the next; the exit status is the number of failed steps. Quote the figures with the card's name, which
# device.txt records.
#
#   bash scripts/device_check.sh [FOLDER]
set -uo pipefail
cd "$(dirname "$0")/.."
dest="${1:-${OUT:-out/device}}"
mkdir -p "$dest"
export CLAYBENCH_BACKEND=cuda
py="${PYTHON:-.venv/bin/python}"
[ -x "$py" ] || py=python3
failed=0

step() {  # step NAME SECONDS COMMAND...: run it under its limit, its output in NAME.log
    local name="$1" limit="$2"
    shift 2
    local start=$SECONDS
    timeout "$limit" "$@" >"$dest/$name.log" 2>&1
    local rc=$?
    echo "$name: exit $rc in $((SECONDS - start)) s" | tee -a "$dest/summary.txt"
    [ "$rc" -eq 0 ] || failed=$((failed + 1))
}

{ nvidia-smi --query-gpu=name,memory.total,driver_version --format=csv,noheader 2>&1; "$py" -c \
    "from shared_scene.backend import select; print('backend:', select().name)" 2>&1; } >"$dest/device.txt"
cat "$dest/device.txt"
step tests 300 "$py" -m pytest -q -p no:cacheprovider -m "not slow" --durations=15
step bench_frame 240 "$py" scripts/bench_frame.py --json "$dest/bench_frame.json"
step bench_splat 120 "$py" scripts/bench_splat.py --json "$dest/bench_splat.json"
step bench_ism 120 "$py" scripts/bench_ism.py --json "$dest/bench_ism.json"
step bench_bricks 180 "$py" scripts/bench_bricks.py --json "$dest/bench_bricks.json"
step bench_gt 240 "$py" scripts/bench_gt.py --json "$dest/bench_gt.json"
step bench_evaluator 300 "$py" scripts/bench_evaluator.py --json "$dest/bench_evaluator.json"
step bench_tune 240 "$py" scripts/bench_tune.py --trials 2 --json "$dest/bench_tune.json"
exit "$failed"
