#!/usr/bin/env bash
# Issue 30's clients, as their users meet them: the table's rows in the project's venv, and a few
# training iterations through the clients whose pins clash with the project's, each in a venv of
# its own: RLlib (ray[rllib] pins gymnasium==1.2.2) and BenchMARL (pins torchrl<0.12, so
# tensordict<0.12, and torchvision). Outside `make test`: the venvs take minutes to build. Its
# output is committed in reports/clients/client_checks.txt. Run with --help for the options.
set -euo pipefail

usage() {
  cat <<'EOF'
usage: scripts/client_checks.sh [--rebuild] [CHECK ...]

CHECK: project, rllib, benchmarl (default: all three).

  project    in the project's own venv ($PROJECT_VENV, default .venv): issue 30's table row by
             row (scripts/client_checks/table_rows.py), then the client tests that make test
             runs (tests/test_clients.py, test_integrations.py, test_conformance.py), verbose,
             with their durations.

rllib and benchmarl each build (or reuse) a venv under $CLIENT_VENVS (default
~/siege-client-venvs) with a CPU build of torch and siege-mj installed editable from this
checkout, then train 2-3 iterations on CPU and print what they measured:

  rllib      PPO with one remote env runner on the module-prefixed id
             siege_mj:siege_mj/SiegeKinematic-v1 (the runner process imports siege_mj itself), in
             gym_env_vectorize_mode="vector_entry_point" with autoreset_mode=NEXT_STEP through
             env_config, and for comparison SAME_STEP; every episode's length as RLlib counts it
             against the env's own step count (info["siege_steps"]).
  benchmarl  MAPPO on siege_mj.integrations.benchmarl's task for 3 iterations.

--rebuild  delete and rebuild the venvs of the named checks.

Environment: CLIENT_VENVS (venv folder), PYTHON (base interpreter, default python3),
TORCH_SPEC (default torch==2.13.0: the CPU build this project's machines hold in pip's
find-links; elsewhere set PIP_EXTRA_INDEX_URL to PyTorch's CPU index or pass a spec that pip
resolves to a CPU wheel).
EOF
}

ROOT="$(cd "$(dirname "$0")/.." && pwd)"
VENVS="${CLIENT_VENVS:-$HOME/siege-client-venvs}"
PYTHON="${PYTHON:-python3}"
TORCH_SPEC="${TORCH_SPEC:-torch==2.13.0}"
export MUJOCO_GL="${MUJOCO_GL:-egl}"

# What each venv holds. Why these pins:
# - rllib: ray[rllib]==2.61.0 pins gymnasium==1.2.2; siege-mj allows gymnasium>=1.0,<2, and the
#   check runs it on 1.2.2 as RLlib's users get it.
#   pytest: the project's client tests (tests/test_clients.py) run there too, on gymnasium 1.2.2.
# - benchmarl: benchmarl 1.5.2 needs torchrl>=0.10,<0.12 (so tensordict 0.11) and lists
#   torchvision, whose newest release (0.29.x) pins torch==2.14.1, a CUDA build of several GB.
#   PyPI has no CPU torchvision: even 0.28.0 (torch==2.13.0, met by the CPU build) links
#   libtorch_cuda and fails at import ("operator torchvision::nms does not exist"). BenchMARL never
#   imports torchvision (only torchrl's video logging would), so benchmarl goes in with --no-deps
#   and its other requirements by name: no torchvision and no CUDA libraries.
RLLIB_REQS=("ray[rllib]==2.61.0" "pytest")
BENCHMARL_NODEPS="benchmarl==1.5.2"
BENCHMARL_REQS=("torchrl==0.11.1" "tensordict==0.11.0" "hydra-core" "tqdm" "av<14")

pip_quiet() {  # pip install -q, without the notes on this machine's absent local index folders
  "$@" 2>&1 | sed '/Location .* is ignored: it is neither a file nor a directory/d'
}

venv_for() {  # venv_for NAME NODEPS REQ...: build (or reuse) $VENVS/NAME with torch, the REQs,
  # NODEPS (a spec installed without its requirements, or "") and siege-mj
  local name="$1" nodeps="$2"
  shift 2
  local venv="$VENVS/$name"
  local stamp
  stamp="$(printf '%s\n' "$TORCH_SPEC" "$nodeps" "$@" | sha256sum | cut -c1-16)"
  if [ -f "$venv/.installed" ] && [ "$(cat "$venv/.installed")" = "$stamp" ]; then
    echo "[$name] reusing $venv" >&2
    return
  fi
  echo "[$name] building $venv" >&2
  # Every step checked by hand: the checks run as `if run_X`, where set -e does not apply.
  rm -rf "$venv" && "$PYTHON" -m venv "$venv" || return 1
  pip_quiet "$venv/bin/python" -m pip install -q --upgrade pip || return 1
  # torch first, alone: siege-mj's torch>=2.3 is then met by the CPU build.
  pip_quiet "$venv/bin/python" -m pip install -q "$TORCH_SPEC" || return 1
  pip_quiet "$venv/bin/python" -m pip install -q "$TORCH_SPEC" "$@" -e "$ROOT" || return 1
  if [ -n "$nodeps" ]; then
    pip_quiet "$venv/bin/python" -m pip install -q --no-deps "$nodeps" || return 1
  fi
  echo "$stamp" >"$venv/.installed"
}

versions() {  # versions VENV PACKAGE...: one line of installed versions
  "$1/bin/python" - "${@:2}" <<'EOF'
import sys
from importlib.metadata import version

print("versions:", ", ".join(f"{name} {version(name)}" for name in sys.argv[1:]))
EOF
}

run_project() {
  local venv="${PROJECT_VENV:-$ROOT/.venv}"
  versions "$venv" gymnasium stable_baselines3 torchrl supersuit pettingzoo dm-control torch \
    || return 1
  (cd "$ROOT" && "$venv/bin/python" scripts/client_checks/table_rows.py) || return 1
  (cd "$ROOT" && "$venv/bin/python" -m pytest -v -p no:cacheprovider -p no:randomly \
    --durations=0 tests/test_clients.py tests/test_integrations.py tests/test_conformance.py \
    2>&1 | sed -n '/ PASSED\| FAILED\| SKIPPED\| ERROR\|slowest\|s call\|passed\|failed/p')
}

run_rllib() {
  venv_for rllib "" "${RLLIB_REQS[@]}" || return 1
  local venv="$VENVS/rllib"
  versions "$venv" ray gymnasium torch numpy siege-mj || return 1
  echo "[rllib] the project's client tests on this venv's gymnasium: tests/test_clients.py"
  (cd "$ROOT" && "$venv/bin/python" -m pytest -q -p no:cacheprovider tests/test_clients.py \
    2>&1 | tail -n 3) || return 1
  (cd "$ROOT" && "$venv/bin/python" scripts/client_checks/rllib_ppo.py)
}

run_benchmarl() {
  venv_for benchmarl "$BENCHMARL_NODEPS" "${BENCHMARL_REQS[@]}" || return 1
  local venv="$VENVS/benchmarl"
  versions "$venv" benchmarl torchrl tensordict torch gymnasium pettingzoo siege-mj || return 1
  (cd "$ROOT" && "$venv/bin/python" scripts/client_checks/benchmarl_mappo.py)
}

REBUILD=0
CHECKS=()
for arg in "$@"; do
  case "$arg" in
    -h | --help) usage; exit 0 ;;
    --rebuild) REBUILD=1 ;;
    project | rllib | benchmarl) CHECKS+=("$arg") ;;
    *) echo "unknown argument: $arg (see --help)" >&2; exit 2 ;;
  esac
done
[ ${#CHECKS[@]} -gt 0 ] || CHECKS=(project rllib benchmarl)

mkdir -p "$VENVS"
status=0
for check in "${CHECKS[@]}"; do
  [ "$REBUILD" = 0 ] || [ "$check" = project ] || rm -rf "${VENVS:?}/$check"
  echo "== $check"
  start=$SECONDS
  if "run_$check"; then
    echo "[$check] passed in $((SECONDS - start)) s"
  else
    echo "[$check] FAILED after $((SECONDS - start)) s"
    status=1
  fi
done
exit $status
