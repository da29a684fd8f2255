#!/usr/bin/env bash
# Lockstep cost of each route a controller can take (issues 14, 27): the 60 s Mach 6 hold
# through the process set with the built-in `lqr-point`, the same law in a Rust crate
# outside the workspace (`examples/rust_controller`, on ghv-sdk), in Python through the
# native helper (`hold_m6_python_native.toml`) and through the pure-Python helper
# (`examples/python_lqr/hold_m6_python.toml`), interleaved for ROUNDS rounds (default 7)
# so all share the machine's noise; prints each round's flight-loop time (the launcher's
# "simulated in", clock start to the plant's last tick), the medians and their ratios.
#   scripts/bench_python_controller.sh [ROUNDS]
# Needs the release build (cargo build --release), the example's build (cargo build
# --release --manifest-path examples/rust_controller/Cargo.toml) and python3 with
# iceoryx2==0.10.0.
set -euo pipefail
cd "$(dirname "$0")/.."
rounds=${1:-7}
out=$(mktemp -d /tmp/ghv-pybench.XXXXXX)
declare -A file=(
  [built-in]=configs/scenarios/hold_m6.toml
  [rust]=examples/rust_controller/scenario.toml
  [native]=examples/python_lqr/hold_m6_python_native.toml
  [python]=examples/python_lqr/hold_m6_python.toml
)
order=(built-in rust native python)
for i in $(seq 1 "$rounds"); do
  line="round $i:"
  for v in "${order[@]}"; do
    log="$out/$v-$i.log"
    target/release/ghv run "${file[$v]}" --no-report --out "$out/$v-$i" > "$log" 2>&1 ||
      { echo "the $v flight failed: $log"; exit 1; }
    s=$(grep -o 'simulated in [0-9.]* s' "$log" | tail -1 | awk '{print $3}')
    echo "$s" >> "$out/$v.times"
    line="$line $v $s s"
  done
  echo "$line"
done
median() { sort -g "$1" | awk '{a[NR] = $1} END {print (NR % 2) ? a[(NR + 1) / 2] : (a[NR / 2] + a[NR / 2 + 1]) / 2}'; }
base=$(median "$out/built-in.times")
for v in "${order[@]}"; do
  m=$(median "$out/$v.times")
  awk -v v="$v" -v m="$m" -v b="$base" 'BEGIN {printf "%-9s median %.3f s (%.1f us a tick), %.2fx the built-in\n", v, m, m / 6000 * 1e6, m / b}'
done
for v in rust native python; do
  cmp -s "$out/built-in-1/history.csv" "$out/$v-1/history.csv" &&
    echo "$v: history bit-identical to the built-in" || echo "$v: history DIFFERS from the built-in"
done
echo "logs: $out"
