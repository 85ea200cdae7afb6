#!/usr/bin/env bash
# The cluster path of `siege-mj sweep --address`, on one machine: start a Ray head with
# `ray start --head` (as a second machine would), run baselines/sweeps/tiny.toml against it, and
# aggregate the result. Output: results/sweep/loopback.txt.
#   bash benchmarks/sweep_loopback.sh [PORT]
# The head runs with --block in the background and is stopped by its pid, so Ray clusters that
# other sweeps on this machine started are left alone (`ray stop` would stop them all).
set -euo pipefail
cd "$(dirname "$0")/.."
PORT="${1:-6390}"
OUT="$(mktemp -d)/sweep"
ray start --head --port "$PORT" --num-cpus 2 --include-dashboard=false --block >"$OUT.head.log" 2>&1 &
HEAD=$!
trap 'kill $HEAD 2>/dev/null || true; wait $HEAD 2>/dev/null || true' EXIT
for _ in $(seq 60); do
  grep -q "Ray runtime started" "$OUT.head.log" && break
  kill -0 $HEAD 2>/dev/null || { tail -3 "$OUT.head.log"; exit 1; }
  sleep 1
done
grep -q "Ray runtime started" "$OUT.head.log" || { echo "ray head did not start"; exit 1; }
echo "ray head pid $HEAD on 127.0.0.1:$PORT"
time siege-mj sweep baselines/sweeps/tiny.toml --address "127.0.0.1:$PORT" --out "$OUT" 2>&1 |
  grep -E "connected|TERMINATED|ERROR|trials done" | sort -u
siege-mj bench --runs "$OUT" --out "$OUT/report" | grep -v "^wrote"
