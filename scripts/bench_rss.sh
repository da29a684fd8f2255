#!/usr/bin/env bash
# Resident memory of every process of a flight over its duration: samples VmRSS of each
# `ghv-node` child of one `ghv run` every 0.1 s and prints, per role, the RSS once the
# clock started (after start-up), at the end, and the growth per simulated hour.
#   scripts/bench_rss.sh [SCENARIO] [extra ghv run args...]
# Default: configs/scenarios/climb_m5_m7_long.toml (2,500 s, lockstep). Needs the release
# build (cargo build --release) and the gain schedule (built on first use).
set -euo pipefail
cd "$(dirname "$0")/.."
scn=${1:-configs/scenarios/climb_m5_m7_long.toml}
shift || true
out=$(mktemp -d /tmp/ghv-rss.XXXXXX)
samples="$out/rss.tsv"
target/release/ghv run "$scn" --out "$out/run" --no-report "$@" > "$out/run.log" 2>&1 &
launcher=$!
started=""
while kill -0 "$launcher" 2>/dev/null; do
  if [ -z "$started" ] && grep -q "clock started" "$out/run.log" 2>/dev/null; then
    started=$(date +%s.%N)
  fi
  now=$(date +%s.%N)
  for pid in $(pgrep -P "$launcher" || true); do
    role=$( { tr '\0' ' ' < "/proc/$pid/cmdline"; } 2>/dev/null | awk '{print $2 ($3=="--slot" ? "-"$4 : "")}' ) || continue
    [ -n "$role" ] || continue
    rss=$(awk '/^VmRSS/{print $2}' /proc/$pid/status 2>/dev/null || true)
    [ -n "$rss" ] && printf '%s\t%s\t%s\t%s\n' "$now" "${started:-0}" "$role" "$rss" >> "$samples"
  done
  sleep 0.1
done
wait "$launcher" || { echo "the flight failed: $out/run.log"; exit 1; }
sim_s=$(grep -o '[0-9.]* s of [0-9.]* s simulated' "$out/run.log" | awk '{print $1}')
echo "flight: $(grep ' s simulated in ' "$out/run.log" | tail -1)"
# Growth is taken from 20 % of the flight's wall time (start-up done: buffers touched, the
# first chunks written) to the last sample before the processes stop.
end=$(awk -F'\t' '$2 > 0 {t = $1} END {printf "%.6f", t}' "$samples")
awk -v sim="$sim_s" -v end="$end" -F'\t' '
  $2 > 0 { s = $2; if (!($3 in up)) up[$3] = $4 }
  $2 > 0 && $1 >= s + 0.2 * (end - s) {
    if (!($3 in first)) { first[$3] = $4; t0[$3] = $1 }
    last[$3] = $4; t1[$3] = $1; if ($4 + 0 > peak[$3] + 0) peak[$3] = $4
  }
  END {
    printf "%-18s %12s %12s %12s %12s %18s\n", "process", "clock kB", "20 % kB", "end kB", "peak kB", "kB per sim hour"
    for (r in first) {
      span = (t1[r] - t0[r]) / (end - s) * sim
      printf "%-18s %12d %12d %12d %12d %18.1f\n", r, up[r], first[r], last[r], peak[r], (span > 0 ? (last[r] - first[r]) * 3600 / span : 0)
    }
  }' "$samples"
echo "samples: $samples"
