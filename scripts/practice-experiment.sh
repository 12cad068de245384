#!/usr/bin/env bash
# Targeted practice against whole-lap ride-along, at an equal number of frames.
#
# For each seed: the scripted expert drives a lap of TRACK at MPH, recording CAMERAS (all three,
# or `center`: no side cameras' recovery labels); a base model is trained on it and evaluated on
# the 5-lap protocol. From the base model's evaluation, two
# sets of extra data are recorded with the expert riding along (DAgger, the expert labelling
# every frame and taking over where the model strays):
#   ride      one whole lap with the base model driving;
#   practice  the stretches before the evaluation's failures only (record --practice-failures),
#             driven round and round until it has as many frames as the ride-along lap.
# Each is added to the base data, a model is trained on the aggregate from scratch with the
# same seed and settings, and both are evaluated at SPEEDS (the highest passing one is the
# max stable speed). Results go to OUT/results.jsonl and a markdown table on stdout.
#
# Usage: scripts/practice-experiment.sh [OUT]   (environment: PITWALL, TRACK, MPH, SEEDS,
#        CAMERAS, EPOCHS, SPEEDS, JOBS). About 15 minutes a seed on 2 cores.
set -euo pipefail
OUT=${1:-practice-experiment}
PITWALL=${PITWALL:-target/release/pitwall}
TRACK=${TRACK:-technical}
MPH=${MPH:-60}
SEEDS=${SEEDS:-1 2 3}
CAMERAS=${CAMERAS:-all}
EPOCHS=${EPOCHS:-10}
SPEEDS=${SPEEDS:-30,40,50,60}
JOBS=${JOBS:-2}
mkdir -p "$OUT"
WS=$(cd "$OUT" && pwd)
RESULTS="$WS/results.jsonl"
: > "$RESULTS"

sweep() { # model name -> appends one result line
  "$PITWALL" eval --model "$1" --track "$TRACK" --sweep "$SPEEDS" --jobs "$JOBS" --json \
    --workspace "$WS" > "$WS/$2.sweep.json"
  python3 - "$WS/$2.sweep.json" "$2" "$3" "$4" >> "$RESULTS" <<'EOF'
import json, sys
doc = json.load(open(sys.argv[1]))
rows = {r["set_speed_mph"]: r for r in doc["rows"]}
top = max(rows)
r = rows[top]
collisions = [i for i in r.get("incidents", []) if i["kind"] == "collision"]
first = collisions[0] if collisions else None
print(json.dumps({
    "seed": int(sys.argv[3]), "arm": sys.argv[2].split("-")[0], "frames": int(sys.argv[4]),
    "max_stable_mph": doc["max_stable_speed_mph"],
    "pass_at_top": r["verdict"]["pass"], "reason_at_top": r["verdict"]["reason"],
    "alt_at_top_s": r["alt_s"], "edge_at_top": r["edge_excursions"],
    "first_collision_at_top": None if first is None else {"lap": first["lap"], "s_m": round(first["s_m"])},
}))
EOF
}

frames_of() { python3 -c 'import json,sys; print(json.load(open(sys.argv[1]))["recording"]["frames"])' "$1"; }

for seed in $SEEDS; do
  d="$WS/seed$seed"
  mkdir -p "$d"
  common=(--track "$TRACK" --speed "$MPH" --seed "$seed" --workspace "$WS" --cameras "$CAMERAS")
  train=(--epochs "$EPOCHS" --seed "$seed" --workspace "$WS")
  [ -d "$d/expert" ] || "$PITWALL" record --expert "${common[@]}" --laps 1 --out "$d/expert" --json > "$d/expert.json"
  [ -f "$d/base.safetensors" ] || "$PITWALL" train "$d/expert" "${train[@]}" --out "$d/base.safetensors" > /dev/null
  base_frames=$(frames_of "$d/expert.json")
  "$PITWALL" eval --model "$d/base.safetensors" --track "$TRACK" --set-speed "$MPH" --json \
    --workspace "$WS" > "$d/base-eval.json" || true
  sweep "$d/base.safetensors" "base-$seed" "$seed" "$base_frames"
  [ -d "$d/ride" ] || "$PITWALL" record --model "$d/base.safetensors" "${common[@]}" --laps 1 --out "$d/ride" --json > "$d/ride.json"
  ride_frames=$(frames_of "$d/ride.json")
  if [ ! -d "$d/practice" ]; then
    if ! "$PITWALL" record --model "$d/base.safetensors" "${common[@]}" \
      --practice-failures "$d/base-eval.json" --practice-frames "$ride_frames" \
      --out "$d/practice" --json > "$d/practice.json"; then
      echo "seed $seed: the base model left no failure to practise" >&2
      continue
    fi
  fi
  for arm in ride practice; do
    [ -f "$d/$arm.safetensors" ] || "$PITWALL" train "$d/expert" "$d/$arm" "${train[@]}" \
      --out "$d/$arm.safetensors" > /dev/null
    sweep "$d/$arm.safetensors" "$arm-$seed" "$seed" $((base_frames + ride_frames))
  done
done

python3 - "$RESULTS" "$TRACK" "$MPH" <<'EOF'
import json, sys
rows = [json.loads(l) for l in open(sys.argv[1])]
print(f"| seed | arm | frames | max stable mph | at {sys.argv[3]} mph | first collision at {sys.argv[3]} mph | ALT s | edge excursions |")
print("|---|---|---|---|---|---|---|---|")
for r in rows:
    alt = "-" if r["alt_at_top_s"] is None else f'{r["alt_at_top_s"]:.1f}'
    ms = "none" if r["max_stable_mph"] is None else f'{r["max_stable_mph"]:.0f}'
    verdict = "pass" if r["pass_at_top"] else r["reason_at_top"]
    c = r.get("first_collision_at_top")
    where = "-" if c is None else f'lap {c["lap"]}, {c["s_m"]} m'
    print(f'| {r["seed"]} | {r["arm"]} | {r["frames"]} | {ms} | {verdict} | {where} | {alt} | {r["edge_at_top"]} |')
EOF
