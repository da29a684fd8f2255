"""An abusive Foxglove WebSocket client (independent of the server's code).

Usage:
  abuse.py URL big BYTES        send one text message of BYTES bytes; print the close code
                                and reason the server answers with, as JSON
  abuse.py URL many N HOLD_S    open N connections at once, each offering the protocol; hold
                                them HOLD_S seconds; print how many got serverInfo and how
                                many were closed by the server (code, reason), as JSON
"""
import json
import sys
import time

from websockets.exceptions import ConnectionClosed
from websockets.sync.client import connect

PROTO = "foxglove.websocket.v1"


def closed_by(ws):
    """(code, reason) of the server's close frame, waiting at most 10 s."""
    try:
        while True:
            ws.recv(timeout=10)
    except ConnectionClosed as e:
        rcvd = e.rcvd
        return (rcvd.code, rcvd.reason) if rcvd is not None else (None, "")
    except TimeoutError:
        return (None, "timeout")


def big(url, n):
    ws = connect(url, subprotocols=[PROTO], max_size=None, open_timeout=10)
    ws.recv(timeout=10)  # serverInfo
    try:
        ws.send("x" * n)
    except ConnectionClosed:
        pass
    code, reason = closed_by(ws)
    print(json.dumps({"code": code, "reason": reason}))


def many(url, n, hold_s):
    conns, info, refused = [], 0, []
    for _ in range(n):
        try:
            ws = connect(url, subprotocols=[PROTO], max_size=None, open_timeout=10)
        except Exception as e:  # noqa: BLE001 - a refused handshake counts as refused
            refused.append([None, type(e).__name__])
            continue
        try:
            first = json.loads(ws.recv(timeout=10))
        except ConnectionClosed as e:
            refused.append([e.rcvd.code if e.rcvd else None, e.rcvd.reason if e.rcvd else ""])
            continue
        if first.get("op") == "serverInfo":
            # A connection beyond the limit gets serverInfo-less close, or a close right after.
            try:
                ws.recv(timeout=0.5)
            except TimeoutError:
                pass
            except ConnectionClosed as e:
                refused.append([e.rcvd.code if e.rcvd else None, e.rcvd.reason if e.rcvd else ""])
                continue
            info += 1
            conns.append(ws)
    print(json.dumps({"served": info, "refused": refused}), flush=True)
    time.sleep(hold_s)
    for ws in conns:
        ws.close()


if __name__ == "__main__":
    url, mode = sys.argv[1], sys.argv[2]
    if mode == "big":
        big(url, int(sys.argv[3]))
    else:
        many(url, int(sys.argv[3]), float(sys.argv[4]))
