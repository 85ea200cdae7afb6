#!/usr/bin/env bash
# Runs the training queue of benchmarks/ablation_queue.txt, PARALLEL at a time (default 2: one per
# core, 1 torch thread each):
#   bash benchmarks/ablation_runs.sh [PARALLEL]
# Run folders go to ${SIEGE_RUNS:-~/siege-runs}/ablation/NAME. A run whose summary.json exists is
# done; one already training (any process with its --out) is left alone; one with a checkpoint is
# resumed. So the script can be re-run at any time, and lines appended to the queue while it runs.
set -euo pipefail
cd "$(dirname "$0")/.."
QUEUE=benchmarks/ablation_queue.txt
RUNS="${SIEGE_RUNS:-$HOME/siege-runs}/ablation"
PARALLEL="${1:-2}"
mkdir -p "$RUNS"

running() { pgrep -fc "siege-mj train .*--out $RUNS/" || true; }

next_run() {  # the first queued run that is neither done nor training
  grep -v '^\s*#' "$QUEUE" | while read -r name algo config seed; do
    [[ -z "$name" || -f "$RUNS/$name/summary.json" ]] && continue
    pgrep -f -- "--out $RUNS/$name( |\$)" >/dev/null && continue
    echo "$name $algo $config $seed"
    break
  done
}

while item=$(next_run) && [[ -n "$item" ]]; do
  while (($(running) >= PARALLEL)); do sleep 20; done
  read -r name algo config seed <<<"$item"
  resume=()
  [[ -d "$RUNS/$name/checkpoints" ]] && resume=(--resume)
  echo "$(date +%T) start $name"
  nohup siege-mj train "$algo" --config "$config" --seed "$seed" --out "$RUNS/$name" \
    --no-progress "${resume[@]}" >"$RUNS/$name.log" 2>&1 &
  sleep 5  # let pgrep see it
done
wait
echo "$(date +%T) queue done"
