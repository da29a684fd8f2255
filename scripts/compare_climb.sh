#!/usr/bin/env bash
# The README's controller comparison, reproduced: the spec's climb flown by the default
# gain schedule, the thesis-weights schedule (built on first use) and the LQR point design
# (tracking the inner-loop references), then `ghv compare` of the three into
# docs/compare-climb/ (summary.md and the overlay plots). Usage: scripts/compare_climb.sh [OUT]
set -euo pipefail
cd "$(dirname "$0")/.."
out=${1:-runs/compare}
ghv=target/release/ghv
mkdir -p "$out"
sed 's|^kind = "hinf-schedule".*|kind = "hinf-schedule"\nweights = "'"$PWD"'/configs/weights/thesis.toml"|' \
  configs/scenarios/climb_m5_m7.toml > "$out/climb_thesis.toml"
grep -q 'weights = ' "$out/climb_thesis.toml"
"$ghv" run --out "$out/default"
"$ghv" run "$out/climb_thesis.toml" --out "$out/thesis"
"$ghv" run --controller lqr-point --out "$out/lqr"
"$ghv" compare "$out/default" "$out/thesis" "$out/lqr" --out docs/compare-climb
