#!/usr/bin/env bash
# Reproduces the paper's imitation figures with the command line: simulate paper-policy
# (500 trajectories, seed 1), train the diffusion policy on it (unless MODEL exists),
# then roll it out on 100 new layouts (seed 1000), replanning after every action, with
# the training observation model
# and with the three observation models of the paper's modularity table, each next to
# the reference policy on the same layouts. Prints a Markdown table on stdout. Its
# last column is the yardstick of a policy that does not adapt at all: the reference
# policy still observing with the training model, against the reference with the new
# one, on the same layouts (a dash on the training model's row, where the two are
# the same policy). Each command's progress and errors go to a .log beside its output.
#
#   scripts/reproduce_policy.sh [WORKDIR] [MODEL] [SAMPLER] [STEPS] [TRAIN-POLICY FLAGS...]
# defaults: a temporary folder, WORKDIR/policy.gdp, the hybrid sampler (the paper's), the
# trainer's optimiser steps (train-policy --steps); further arguments go to
# train-policy (e.g. --frame agent). Two environment variables add flags to the other
# commands: SIMULATE_FLAGS to the demonstrations' simulate (e.g. "--sigma-v 0.1
# --sigma-omega 0.01", for --expert-labels), ROLLOUT_FLAGS to every rollout (e.g.
# "--samples 5"). The best model of the README:
#   SIMULATE_FLAGS="--sigma-v 0.1 --sigma-omega 0.01" ROLLOUT_FLAGS="--samples 5" \
#     scripts/reproduce_policy.sh WORKDIR "" hybrid 4000 --frame agent --goal-reached-only --expert-labels
set -euo pipefail
# Resolved before the cd below, so relative paths are relative to where they were given.
work=$(realpath -m "${1:-$(mktemp -d)}")
model=$(realpath -m "${2:-$work/policy.gdp}")
model_given=${2:-}
cd "$(dirname "$0")/.."
sampler=${3:-hybrid}
steps=${4:+--steps $4}
shift $(( $# < 4 ? $# : 4 ))
glimpse=build/glimpse
mkdir -p "$work"

simulate_flags=${SIMULATE_FLAGS:-}
rollout_flags=${ROLLOUT_FLAGS:-}
# Demonstrations simulated with other flags live in their own folder, so a WORKDIR
# reused with other flags never trains on the wrong data.
data="$work/paper-policy${simulate_flags:+$(printf %s "$simulate_flags" | tr -cs 'A-Za-z0-9.' '_')}"
[ -d "$data" ] || "$glimpse" simulate --scenario paper-policy --trajectories 500 --seed 1 $simulate_flags \
  --out "$data" >/dev/null 2>"$data.log"
# The default model is the recipe's: one WORKDIR/policy.gdp trained with other flags
# (a reused WORKDIR) is refused, not rolled out as if it were this recipe's.
recipe="data=$data $steps $* --seed 1"
if [ -e "$model" ]; then
  if [ -z "$model_given" ] && [ "$(cat "$model.recipe" 2>/dev/null)" != "$recipe" ]; then
    echo "reproduce_policy.sh: $model exists but was not trained with this recipe ($recipe);" \
      "remove it or use another WORKDIR" >&2
    exit 1
  fi
else
  resume=""; [ -e "$model.ckpt" ] && resume="--resume"
  "$glimpse" train-policy --data "$data" --out "$model" $steps "$@" --seed 1 $resume --json \
    >"$work/train.json" 2>"$work/train.log"
  printf '%s\n' "$recipe" >"$model.recipe"
fi

# The training model is the dataset's recorded truth, not a constant of this script.
python3 - "$data/meta.json" >"$work/training_cone.json" <<'PY'
import json, sys
t = json.load(open(sys.argv[1]))["truth"]
print(json.dumps({"estimate": {k: t[k] for k in ("r_obs", "theta_obs", "p_obs")}}))
PY
echo "| observation model (r_obs, theta_obs) | paper | Frechet mean +/- std | where the start is clear (layouts) | goal rate | collision rate | proximity rate | left the world | reference goal / collision / proximity / left the world | reference at the training model: Frechet mean |"
echo "|---|---|---|---|---|---|---|---|---|---|"
# Succeeds when (r_obs, theta_obs) = ($1, $2) is not the training model.
not_training_cone() {
  python3 -c 'import json, sys
c = json.load(open(sys.argv[1]))["estimate"]
sys.exit(abs(float(sys.argv[2]) - c["r_obs"]) < 1e-9 and abs(float(sys.argv[3]) - c["theta_obs"]) < 1e-9)' \
    "$work/training_cone.json" "$1" "$2"
}
for setting in "70 0.5236 3.47" "80 0.523 7.65" "70 0.785 9.79" "60 0.628 8.77"; do
  set -- $setting
  out="$work/rollout_$1_$2.json"
  "$glimpse" rollout --model "$model" --scenario paper-policy --trajectories 100 --seed 1000 \
    --r-obs "$1" --theta-obs "$2" --sampler "$sampler" --executed-actions 1 $rollout_flags --json >"$out" 2>"${out%.json}.log"
  # The yardstick needs the reference under the new model; on the training model's
  # row the two policies are one, so there is nothing to run.
  unadapted=-
  if not_training_cone "$1" "$2"; then
    reference="$work/reference_$1_$2"
    unadapted="$work/unadapted_$1_$2.json"
    [ -d "$reference" ] || "$glimpse" simulate --r-obs "$1" --theta-obs "$2" --p-obs 1 --trajectories 100 \
      --seed 1000 --out "$reference" >/dev/null 2>"$reference.log"
    "$glimpse" evaluate --data "$reference" --estimate "$work/training_cone.json" --json \
      >"$unadapted" 2>"${unadapted%.json}.log"
  fi
  python3 - "$out" "$1" "$2" "$3" "$unadapted" <<'PY'
import json, sys
j = json.load(open(sys.argv[1])); r = j["reference"]
c = j["frechet_normalized"]["where_start_clear"]
u = "-" if sys.argv[5] == "-" else f'{json.load(open(sys.argv[5]))["frechet_normalized"]["mean"]:.2f}'
print(f"| ({sys.argv[2]}, {sys.argv[3]}) | {sys.argv[4]} | {j['frechet_normalized']['mean']:.2f} +/- "
      f"{j['frechet_normalized']['std']:.2f} | {c['mean']:.2f} ({c['trajectories']}) | {j['goal_rate']:.2f} | {j['collision_rate']:.2f} | "
      f"{j['proximity_rate']:.4f} | {j['left_world_rate']:.2f} | {r['goal_rate']:.2f} / {r['collision_rate']:.2f} / "
      f"{r['proximity_rate']:.4f} / {r['left_world_rate']:.2f} | {u} |")
PY
done
