#!/usr/bin/env python3
"""A bad link for QUIC between two test hosts, in user space: this machine's kernel has no
`netem` qdisc (CONFIG_NET_SCH_NETEM is not set), so the remote tests route the joiner's UDP
through this relay, which delays each datagram by DELAY_MS +- JITTER_MS (uniform) each way,
drops LOSS (0..1) of them after SIGUSR1, and all of them after SIGUSR2 (a cut link).

usage: udp_link.py LISTEN_ADDR:PORT UPSTREAM_ADDR:PORT DELAY_MS JITTER_MS LOSS
"""
import heapq
import random
import select
import signal
import socket
import sys
import time


def addr(s):
    h, p = s.rsplit(":", 1)
    return (h, int(p))


def main():
    listen, upstream = addr(sys.argv[1]), addr(sys.argv[2])
    delay_s, jitter_s = float(sys.argv[3]) * 1e-3, float(sys.argv[4]) * 1e-3
    loss_after_usr1 = float(sys.argv[5])
    state = {"loss": 0.0}
    signal.signal(signal.SIGUSR1, lambda *_: state.update(loss=loss_after_usr1))
    signal.signal(signal.SIGUSR2, lambda *_: state.update(loss=1.0))
    front = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    front.bind(listen)
    back = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    back.connect(upstream)
    client = None
    queue = []  # (due, seq, socket, payload, destination)
    seq = 0
    print("ready", flush=True)
    while True:
        now = time.monotonic()
        while queue and queue[0][0] <= now:
            _, _, sock, data, dest = heapq.heappop(queue)
            try:
                if dest is None:
                    sock.send(data)
                else:
                    sock.sendto(data, dest)
            except OSError:
                pass
        timeout = max(0.0, queue[0][0] - now) if queue else 0.05
        try:
            ready, _, _ = select.select([front, back], [], [], timeout)
        except InterruptedError:
            continue
        for s in ready:
            try:
                data, src = s.recvfrom(65536)
            except OSError:
                continue
            if random.random() < state["loss"]:
                continue
            due = time.monotonic() + max(0.0, delay_s + random.uniform(-jitter_s, jitter_s))
            seq += 1
            if s is front:
                client = src
                heapq.heappush(queue, (due, seq, back, data, None))
            elif client is not None:
                heapq.heappush(queue, (due, seq, front, data, client))


if __name__ == "__main__":
    main()
