#!/usr/bin/env bash
# Real-time standby flights with nothing injected, N in a row: each must start clean (no
# fault, no failsafe time). Issue 26: every one used to declare both controllers lost at
# tick 0. Usage: scripts/bench_standby_start.sh [RUNS] [DURATION_S] (default 10 runs of the
# standby climb cut to 30 s). Prints one line per run and the count of clean ones.
set -euo pipefail
cd "$(dirname "$0")/.."
runs=${1:-10}
dur=${2:-30}
out=$(mktemp -d /tmp/ghv-sbstart.XXXXXX)
sed "s/^duration_s = 700.0/duration_s = ${dur}.0/; s/^mode = \"lockstep\"/mode = \"realtime\"/" \
  configs/scenarios/climb_m5_m7_standby.toml > "$out/standby_rt.toml"
clean=0
for i in $(seq 1 "$runs"); do
  target/release/ghv run "$out/standby_rt.toml" --out "$out/run$i" --prefix "sbst$$x$i" > "$out/run$i.log" 2>&1 || true
  line=$(python3 - "$out/run$i/report/summary.json" <<'PY'
import json, sys
s = json.load(open(sys.argv[1]))
f = s["faults"]; m = s["metrics"]
print(f"pass={s['pass']} faults={len(f)} failsafe_s={m['failsafe_s']} switches={len(s['switches'])}")
PY
)
  echo "run $i: $line"
  case "$line" in *"faults=0 failsafe_s=0.0 switches=0"*) clean=$((clean + 1));; esac
done
echo "$clean of $runs real-time standby flights started and flew clean ($out)"
