#!/usr/bin/env bash
# Reproduces the paper's four simulation tables with the command line: for each
# paper scenario, simulate 500 trajectories, estimate the unknown parameter(s) with
# the given estimators, regenerate the trajectories with the estimate on the same
# layouts (fresh detection draws) and report the normalised Frechet distance.
#
#   scripts/reproduce_paper.sh [WORKDIR] [OBS_ESTIMATOR] [PROB_ESTIMATOR]
# defaults: a temporary folder, cem, cem. Prints Markdown tables on stdout.
set -euo pipefail
# Resolved before the cd below, so a relative WORKDIR is relative to where it was given.
work=$(realpath -m "${1:-$(mktemp -d)}")
cd "$(dirname "$0")/.."
obs_estimator=${2:-cem}
prob_estimator=${3:-cem}
glimpse=build/glimpse
mkdir -p "$work"

field() { python3 -c "import json,sys; j=json.load(open(sys.argv[1])); print($2)" "$1"; }
# Each command's errors go to a .log beside its output; a failure says which.
run() {
  local log=$1; shift
  "$@" 2>"$log" || { echo "reproduce_paper.sh: $1 ${2:-} failed; see $log" >&2; exit 1; }
}

echo "| scenario | truth | estimate ($obs_estimator / $prob_estimator) | error | normalised Frechet (mean +/- std) |"
echo "|---|---|---|---|---|"
for s in paper-obs-1 paper-obs-2 paper-obs-3 paper-obs-4 paper-prob-1 paper-prob-2 paper-prob-3 paper-prob-4; do
  data="$work/$s"
  [ -d "$data" ] || run "$data.log" "$glimpse" simulate --scenario "$s" --trajectories 500 --seed 1 \
    --out "$data" >/dev/null
  case $s in
    paper-obs-*) params=r_obs,theta_obs; estimator=$obs_estimator ;;
    *) params=p_obs; estimator=$prob_estimator ;;
  esac
  run "$work/$s.fit.log" "$glimpse" estimate --data "$data" --estimator "$estimator" \
    --params "$params" --seed 1 --json --out "$work/$s.fit.json" --force >/dev/null
  # The evaluation seed as the README's figures had it (evaluate's default), written out.
  run "$work/$s.eval.log" "$glimpse" evaluate --data "$data" --estimate "$work/$s.fit.json" \
    --seed 1000003 --json >"$work/$s.eval.json"
  truth=$(field "$work/$s.fit.json" "', '.join('%g' % j['truth'][k] for k in j['estimate'])")
  est=$(field "$work/$s.fit.json" "', '.join('%.6g' % v for v in j['estimate'].values())")
  err=$(field "$work/$s.fit.json" "', '.join(('%+.4f%%' % (100*(v/j['truth'][k]-1))) if k != 'p_obs' else ('%+.5f' % (v-j['truth'][k])) for k, v in j['estimate'].items())")
  fr=$(field "$work/$s.eval.json" "'%.2f +/- %.2f' % (j['frechet_normalized']['mean'], j['frechet_normalized']['std'])")
  echo "| $s | ($truth) | ($est) | $err | $fr |"
done
