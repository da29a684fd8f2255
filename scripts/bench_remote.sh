#!/usr/bin/env bash
# The lockstep climb with its controller on "another host" (a private mount namespace with
# its own /dev/shm and iceoryx2 root, joined over zenoh on loopback) against the same climb
# on one host, in one sitting: wall times, their ratio, the link's round trips, and whether
# the two histories are byte-identical. Root only (unshare, mounts).
# usage: scripts/bench_remote.sh [SCENARIO]   (default configs/scenarios/climb_m5_m7.toml)
set -euo pipefail
cd "$(dirname "$0")/.."
S=${1:-configs/scenarios/climb_m5_m7.toml}
B=target/release
cargo build --release -p ghv -p ghv-bridge > /dev/null
T=$(mktemp -d)
"$B/ghv" run "$S" --no-report --out "$T/one" --prefix bro$$ > "$T/one.log" 2>&1
("$B/ghv" run "$S" --no-report --out "$T/remote" --prefix brr$$ --remote controller > "$T/remote.log" 2>&1) &
sleep 1.5
unshare -m sh -c "mount -t tmpfs tmpfs /dev/shm && mkdir -p /tmp/iceoryx2 && mount -t tmpfs tmpfs /tmp/iceoryx2 && exec $B/ghv join --zenoh-connect tcp/127.0.0.1:7447 --out $T/joined" > "$T/join.log" 2>&1
wait
one=$(grep -o "simulated in [0-9.]* s wall" "$T/one.log" | tail -1 | awk '{print $3}')
rem=$(grep -o "simulated in [0-9.]* s wall" "$T/remote.log" | tail -1 | awk '{print $3}')
echo "one host: $one s wall; controller joined over zenoh: $rem s wall; ratio $(python3 -c "print(round($rem/$one,2))")"
if cmp -s "$T/one/history.csv" "$T/remote/history.csv"; then echo "history.csv byte-identical"; else echo "history.csv DIFFERS"; fi
python3 - "$T/remote/link_controller.json" <<'PY'
import json, sys
d = json.load(open(sys.argv[1]))
for k in ("ping_rtt", "tick_rtt"):
    q = d[k]
    print(f"{k}: n={q['count']} p50={q['p50_us']:.0f} us p90={q['p90_us']:.0f} us p99={q['p99_us']:.0f} us max={q['max_us']:.0f} us")
PY
rm -rf "$T"
