#!/usr/bin/env bash
# Resident memory of every process of a flight over its duration: samples VmRSS (and its
# parts: RssAnon, the heap and stacks; RssFile, the binary's pages as code runs for the first
# time; RssShmem, the bus's shared memory as its slots are first touched) of each `ghv-node`
# child of one `ghv run` every 0.1 s and prints, per role, the RSS once the clock started
# (after start-up), at 20 % and at 95 % of the flight, and the growth per simulated hour of
# each part between the two.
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
    # The node's role is its GHV_ROLE (and GHV_SLOT for a controller), as the launcher set them.
    role=$( { tr '\0' '\n' < "/proc/$pid/environ"; } 2>/dev/null | awk -F= '$1=="GHV_ROLE"{r=$2} $1=="GHV_SLOT"{s=$2} END {print r (s=="backup" ? "-backup" : "")}' ) || continue
    [ -n "$role" ] || continue
    rss=$(awk '/^(VmRSS|RssAnon|RssFile|RssShmem):/{v[$1] = $2} END {if ("VmRSS:" in v) printf "%s\t%s\t%s\t%s", v["VmRSS:"], v["RssAnon:"], v["RssFile:"], v["RssShmem:"]}' /proc/$pid/status 2>/dev/null || true)
    [ -n "$rss" ] && printf '%s\t%s\t%s\t%s\n' "$now" "${started:-0}" "$role" "$rss" >> "$samples"
  done
  sleep 0.1
done
wait "$launcher" || { echo "the flight failed: $out/run.log"; exit 1; }
sim_s=$(grep -o '[0-9.]* s of [0-9.]* s simulated' "$out/run.log" | awk '{print $1}')
echo "flight: $(grep ' s simulated in ' "$out/run.log" | tail -1)"
# Growth is taken from 20 % of the flight's wall time (start-up done: buffers touched, the
# first chunks written) to 95 % (before the processes start to stop and free their memory).
end=$(awk -F'\t' '$2 > 0 {t = $1} END {printf "%.6f", t}' "$samples")
awk -v sim="$sim_s" -v end="$end" -F'\t' '
  $2 > 0 { s = $2; if (!($3 in up)) up[$3] = $4 }
  $2 > 0 && $1 >= s + 0.2 * (end - s) && $1 <= s + 0.95 * (end - s) {
    if (!($3 in first)) { first[$3] = $4; a0[$3] = $5; f0[$3] = $6; m0[$3] = $7; t0[$3] = $1 }
    last[$3] = $4; a1[$3] = $5; f1[$3] = $6; m1[$3] = $7; t1[$3] = $1
  }
  END {
    printf "%-12s %10s %10s %10s   %s\n", "process", "clock kB", "20 % kB", "95 % kB", "growth per sim hour, kB: VmRSS (RssAnon RssFile RssShmem)"
    for (r in first) {
      h = (t1[r] - t0[r]) / (end - s) * sim / 3600
      if (h <= 0) h = 1e-9
      printf "%-12s %10d %10d %10d   %8.1f (%8.1f %8.1f %8.1f)\n", r, up[r], first[r], last[r], (last[r] - first[r]) / h, (a1[r] - a0[r]) / h, (f1[r] - f0[r]) / h, (m1[r] - m0[r]) / h
    }
  }' "$samples"
echo "samples: $samples"
