#!/usr/bin/env bash
# Every run behind summary.md, in the order they were recorded. About 1 h 40 min: the two
# halves of the accuracy runs go in parallel (one torch thread each, about 25 min, then
# Avalanche with Adam, about 15 min), then the timing session (ROUNDS=5, about 40 min).
# The timing session must run alone on an otherwise idle machine, and its Avalanche half
# needs the separate venv described in README.md (AVALANCHE_PYTHON; skipped if absent).
set -euo pipefail
cd "$(dirname "$0")/../.."
B=benchmarks/strategies
SHARED_PENALTIES='{"ewc": {"ewc_lambda": 1000}, "si": {"si_lambda": 1000}}'

accuracy_a() {
    python $B/run.py  # the issue's setting: SGD lr 1e-3, defaults, sensitivity, plain loops
    python $B/run.py --optimizer adam --rehearsal-pool all --no-extra --out $B/adam_all_pool
    for seed in 1 2; do
        python $B/run.py --seed $seed --optimizer adam --rehearsal-pool all --head shared \
            --strategies none,ewc,si,gem,replay,noise,prospective \
            --strategy-params "$SHARED_PENALTIES" --no-extra --no-plain \
            --out $B/adam_shared_head/seed$seed
        python $B/run.py --seed $seed --optimizer adam --rehearsal-pool all --strategies pnn \
            --no-extra --no-plain --out $B/adam_all_pool/seed$seed
    done
}

accuracy_b() {
    python $B/run.py --optimizer adam --no-extra --out $B/adam
    python $B/run.py --optimizer adam --rehearsal-pool all --head shared --out $B/adam_shared_head
    python $B/run.py --optimizer sgd --lr 0.0791 --rehearsal-pool all --head shared \
        --strategies none,replay,gem,ewc --strategy-params '{"ewc": {"ewc_lambda": 1000}}' \
        --no-extra --no-plain --out $B/sgd_scaled_shared_head
    python $B/ewc_scale.py > $B/ewc_scale.md
    # The converted λ for this optimiser (ewc_scale.md), beside the round 1000 above.
    python $B/run.py --optimizer sgd --lr 0.0791 --rehearsal-pool all --head shared \
        --strategies ewc --strategy-params '{"ewc": {"ewc_lambda": 400}}' \
        --no-extra --no-plain --out $B/sgd_scaled_shared_head/ewc_lambda400
}

avalanche_adam() {  # Avalanche with our default optimiser: the like-for-like accuracy
    local avalanche=${AVALANCHE_PYTHON:-/tmp/avvenv214/bin/python}
    [ -x "$avalanche" ] || { echo "no Avalanche venv: skipping avalanche_adam" >&2; return; }
    for seed in 0 1 2; do
        "$avalanche" $B/avalanche_anchor.py --optimizer adam --seed $seed \
            --out $B/avalanche_adam/seed$seed.json
        # Avalanche's hand-written loop with one optimiser kept vs a new one per task.
        python $B/avalanche_anchor.py --plain-only --optimizer adam --seed $seed \
            --out $B/avalanche_adam/plain_seed$seed.json
        python $B/avalanche_anchor.py --plain-only --optimizer adam --seed $seed \
            --fresh-optimizer --out $B/avalanche_adam/plain_fresh_seed$seed.json
    done
}

timing() {
    local avalanche=${AVALANCHE_PYTHON:-/tmp/avvenv214/bin/python}
    local rounds=${ROUNDS:-5}
    for round in $(seq 1 "$rounds"); do
        python $B/run.py --optimizer sgd --head shared --rehearsal-pool all \
            --strategies none,replay,gem --no-extra --out $B/timing/ours_round$round
        if [ -x "$avalanche" ]; then
            "$avalanche" $B/avalanche_anchor.py --out $B/timing/avalanche_round$round.json
        fi
    done
    for round in $(seq 1 "$rounds"); do
        python $B/run.py --optimizer sgd --head shared --rehearsal-pool all --strategies ewc \
            --strategy-params '{"ewc": {"ewc_lambda": 1000}}' --no-extra --no-plain \
            --out $B/timing/ours_ewc_round$round
    done
}

case "${1:-all}" in
    a) accuracy_a ;;
    b) accuracy_b ;;
    avalanche_adam) avalanche_adam ;;
    timing) timing ;;
    all) accuracy_a & { accuracy_b; avalanche_adam; }; wait; timing ;;
    *) echo "usage: $0 [a|b|avalanche_adam|timing|all]" >&2; exit 2 ;;
esac
python $B/summary.py > /dev/null
