#!/usr/bin/env bash
# Peak RSS and wall time of `ghv report` on lockstep flights of 700 s (the climb), 5,000 s
# and 36,000 s (a Mach 6 hold; it runs out of fuel and descends, which does not matter
# here: what is measured is the report's memory, not the verdict).
#   scripts/bench_report_rss.sh [DIR]
# Flies each flight into DIR (default /tmp/ghv-report-rss) unless DIR/<name>/run.mcap is
# already there (the 10-hour flight takes about 6 minutes and 4.2 GB of disk: a 3.0 GB log
# and a 1.2 GB history.csv). BASELINE=/path/to/an/older/ghv measures that binary side by
# side on the same logs. Needs the release build (cargo build --release) and /usr/bin/time.
set -euo pipefail
cd "$(dirname "$0")/.."
dir=${1:-/tmp/ghv-report-rss}
mkdir -p "$dir"
ghv=target/release/ghv
fly() { # name duration_s base-scenario
  local name=$1 dur=$2 base=$3
  [ -f "$dir/$name/run.mcap" ] && [ -f "$dir/$name/history.csv" ] && return
  sed "s/^duration_s = .*/duration_s = $dur/; s/^name = \"\\(.*\\)\"/name = \"\\1_${dur%.*}s\"/" \
    "$base" > "$dir/$name.toml"
  echo "flying $name ($dur s simulated)..." >&2
  "$ghv" run "$dir/$name.toml" --out "$dir/$name" --no-report > "$dir/$name.log" 2>&1 || {
    echo "the flight failed: $dir/$name.log" >&2
    exit 1
  }
}
fly climb_700s 700.0 configs/scenarios/climb_m5_m7.toml
fly hold_5000s 5000.0 configs/scenarios/hold_m6.toml
fly hold_36000s 36000.0 configs/scenarios/hold_m6.toml
measure() { # label binary run
  local label=$1 bin=$2 run=$3 t
  rm -rf "$dir/report-$label"
  t=$( { /usr/bin/time -f "%M %e" "$bin" report "$dir/$run" --out "$dir/report-$label" \
    > /dev/null 2> "$dir/report-$label.err"; } 2>&1 || true)
  t=$(tail -1 "$dir/report-$label.err")
  printf "| %s | %s | %s MB | %s s | %s MB |\n" "$run" "$label" \
    "$(echo "$t" | awk '{printf "%.0f", $1 / 1024}')" "$(echo "$t" | awk '{print $2}')" \
    "$(du -m "$dir/$run/run.mcap" | cut -f1)"
}
echo "| flight | binary | peak RSS | wall | log size |"
echo "|---|---|---:|---:|---:|"
for run in climb_700s hold_5000s hold_36000s; do
  measure "$run-this" "$ghv" "$run"
  if [ -n "${BASELINE:-}" ]; then measure "$run-baseline" "$BASELINE" "$run"; fi
done
