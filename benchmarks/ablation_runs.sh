#!/usr/bin/env bash
# The training runs behind results/ablation/ (issue 7), as a queue that N workers share.
#   bash benchmarks/ablation_runs.sh [WORKERS]      (default 2: one per core, 1 torch thread each)
# Run folders go to ${SIEGE_RUNS:-~/siege-runs}/ablation/NAME; a worker skips a run whose
# summary.json exists and resumes one that has a checkpoint, so re-running the script continues.
set -euo pipefail
cd "$(dirname "$0")/.."
RUNS="${SIEGE_RUNS:-$HOME/siege-runs}/ablation"
mkdir -p "$RUNS"

# NAME ALGO CONFIG SEED, in priority order
QUEUE=(
  "sac_seed1 sac baselines/sac.toml 1"
  "sac_seed2 sac baselines/sac.toml 2"
  "attn_sac_seed0 attn_sac baselines/attn_sac.toml 0"
  "01_paper_literal attn_sac baselines/ablation/01_paper_literal.toml 0"
  "02_bearing attn_sac baselines/ablation/02_bearing.toml 0"
  "03_reward_fix attn_sac baselines/ablation/03_reward_fix.toml 0"
  "07_curriculum attn_sac baselines/ablation/07_curriculum.toml 0"
  "04_demos attn_sac baselines/ablation/04_demos.toml 0"
  "08_kinematic attn_sac baselines/ablation/08_kinematic.toml 0"
  "05_bc attn_sac baselines/ablation/05_bc.toml 0"
  "09_entity attn_sac baselines/ablation/09_entity.toml 0"
  "sac_seed0 sac baselines/sac.toml 0"
)

worker() {
  for item in "${QUEUE[@]}"; do
    read -r name algo config seed <<<"$item"
    out="$RUNS/$name"
    # mkdir is atomic: the first worker to create the claim takes the run
    mkdir "$RUNS/.claim_$name" 2>/dev/null || continue
    [[ -f "$out/summary.json" ]] && continue
    resume=()
    [[ -d "$out/checkpoints" ]] && resume=(--resume)
    echo "[worker $1] $(date +%T) $name"
    siege-mj train "$algo" --config "$config" --seed "$seed" --out "$out" --no-progress \
      "${resume[@]}" >"$RUNS/$name.log" 2>&1 || echo "[worker $1] $name failed (see $RUNS/$name.log)"
  done
}

rm -rf "$RUNS"/.claim_*
for w in $(seq 1 "${1:-2}"); do worker "$w" & done
wait
