#!/usr/bin/env bash
# Every run behind summary.md and README.md, in the order they were recorded, each into the
# folder it is read from: benchmarks/strategies/<setting>/seed<N>/, the timing session's
# benchmarks/strategies/timing/<what>/round<N>/, benchmarks/strategies_avalanche/<setting>/
# seed<N>/ and benchmarks/ewc_scale/. About 1 h 10 min: the two halves of the accuracy runs
# go in parallel (one torch thread each, about 25 min, then Avalanche with Adam, about
# 15 min), then the timing session (ROUNDS=3 interleaved rounds, as recorded, about 20 min,
# and the issue's setting's replay alone, about 1 min). The timing session must run alone
# on an otherwise idle machine, and its Avalanche half needs the separate venv described in
# README.md (AVALANCHE_PYTHON; skipped if absent).
#
#     bash benchmarks/strategies/rerun_all.sh [a|b|avalanche_adam|timing|all]
set -euo pipefail
cd "$(dirname "$0")/../.."
B=benchmarks/strategies
AV=benchmarks/strategies_avalanche
SHARED_PENALTIES='{"ewc": {"ewc_lambda": 1000}, "si": {"si_lambda": 1000}}'

accuracy_a() {
    # the issue's setting: SGD lr 1e-3, defaults, sensitivity, plain loops
    python $B/run.py --out $B/sgd_task_head/seed0
    python $B/run.py --optimizer adam --rehearsal-pool all --no-extra \
        --out $B/adam_task_head_all_pool/seed0
    for seed in 1 2; do
        python $B/run.py --seed $seed --optimizer adam --rehearsal-pool all --head shared \
            --strategies none,ewc,si,gem,replay,noise,prospective \
            --strategy-params "$SHARED_PENALTIES" --no-extra --no-plain \
            --out $B/adam_shared_head_all_pool/seed$seed
        python $B/run.py --seed $seed --optimizer adam --rehearsal-pool all --strategies pnn \
            --no-extra --no-plain --out $B/adam_task_head_all_pool/seed$seed
    done
}

accuracy_b() {
    python $B/run.py --optimizer adam --no-extra --out $B/adam_task_head/seed0
    python $B/run.py --optimizer adam --rehearsal-pool all --head shared \
        --out $B/adam_shared_head_all_pool/seed0
    python $B/run.py --optimizer sgd --lr 0.0791 --rehearsal-pool all --head shared \
        --strategies none,replay,gem,ewc --strategy-params '{"ewc": {"ewc_lambda": 1000}}' \
        --no-extra --no-plain --out $B/sgd_lr0.0791_shared_head_all_pool/seed0
    python benchmarks/ewc_scale/run.py  # writes benchmarks/ewc_scale/results.{json,md}
    # The converted λ for this optimiser (benchmarks/ewc_scale), beside the round 1000 above.
    python $B/run.py --optimizer sgd --lr 0.0791 --rehearsal-pool all --head shared \
        --strategies ewc --strategy-params '{"ewc": {"ewc_lambda": 400}}' \
        --no-extra --no-plain --out $B/sgd_lr0.0791_shared_head_all_pool_ewc_lambda400/seed0
}

avalanche_adam() {  # Avalanche with our default optimiser: the like-for-like accuracy
    local avalanche=${AVALANCHE_PYTHON:-/tmp/avvenv214/bin/python}
    [ -x "$avalanche" ] || { echo "no Avalanche venv: skipping avalanche_adam" >&2; return; }
    for seed in 0 1 2; do
        "$avalanche" $AV/run.py --optimizer adam --seed $seed --out $AV/adam/seed$seed
        # Avalanche's hand-written loop with one optimiser kept vs a new one per task.
        python $AV/run.py --plain-only --optimizer adam --seed $seed \
            --out $AV/adam_plain/seed$seed
        python $AV/run.py --plain-only --optimizer adam --seed $seed --fresh-optimizer \
            --out $AV/adam_plain_fresh/seed$seed
    done
}

timing() {
    local avalanche=${AVALANCHE_PYTHON:-/tmp/avvenv214/bin/python}
    local rounds=${ROUNDS:-3}
    for round in $(seq 1 "$rounds"); do
        python $B/run.py --optimizer sgd --head shared --rehearsal-pool all \
            --strategies none,replay,gem --no-extra --out $B/timing/ours/round$round
        if [ -x "$avalanche" ]; then
            "$avalanche" $AV/run.py --out $B/timing/avalanche/round$round
        fi
    done
    for round in $(seq 1 "$rounds"); do
        python $B/run.py --optimizer sgd --head shared --rehearsal-pool all --strategies ewc \
            --strategy-params '{"ewc": {"ewc_lambda": 1000}}' --no-extra --no-plain \
            --out $B/timing/ours_ewc/round$round
    done
    # The issue's setting's replay against its hand-written loop, alone (README.md, time).
    python $B/run.py --strategies replay --no-extra --out $B/timing/default_setting_replay/round1
}

case "${1:-all}" in
    a) accuracy_a ;;
    b) accuracy_b ;;
    avalanche_adam) avalanche_adam ;;
    timing) timing ;;
    all) accuracy_a & { accuracy_b; avalanche_adam; }; wait; timing ;;
    *) echo "usage: $0 [a|b|avalanche_adam|timing|all]" >&2; exit 2 ;;
esac
python $B/run.py --summary > /dev/null
