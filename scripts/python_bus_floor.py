"""The floor of a Python controller's lockstep tick on iceoryx2's Python binding
(`pip install iceoryx2==0.10.0`): what one tick must call at least, timed alone on local
services, before any helper or control-law code runs.

Usage: PYTHONPATH=bindings/python python3 scripts/python_bus_floor.py [N]

Per tick a controller receives a Measurement and an InnerLoopRef, and sends a
SurfaceCommand and a ControllerStatus, each followed by a notify that the peer's listener
has consumed (so it is a system call). Prints each call's mean cost and their sum per tick
(BENCHMARKS.md, "A controller in Python").
"""
import sys
import time

import iceoryx2 as iox2

from ghv_bus import messages as m

N = int(sys.argv[1]) if len(sys.argv) > 1 else 20000
iox2.set_log_level_from_env_or(iox2.LogLevel.Fatal)
node = iox2.NodeBuilder.new().create(iox2.ServiceType.Ipc)


def ports(tag, payload_type):
    name = iox2.ServiceName.new(f"ghv-floor-{tag}/{payload_type.__name__}")
    s = node.service_builder(name).publish_subscribe(payload_type).open_or_create()
    e = node.service_builder(name).event().open_or_create()
    return (s.publisher_builder().create(), s.subscriber_builder().create(),
            e.notifier_builder().create(), e.listener_builder().create())


def mean_us(fn):
    t0 = time.perf_counter_ns()
    for _ in range(N):
        fn()
    return (time.perf_counter_ns() - t0) / N / 1e3


costs = {}
for payload_type in (m.Measurement, m.InnerLoopRef, m.SurfaceCommand, m.ControllerStatus):
    pub, sub, notifier, listener = ports("t", payload_type)
    value = payload_type()

    def send():
        sample = pub.loan_uninit()
        sample = sample.write_payload(value)
        sample.send()

    def send_receive():
        send()
        r = sub.receive()
        payload_type.from_buffer_copy(r.payload().contents)
        r.delete()

    def notify_consumed():
        notifier.notify()
        listener.try_wait()

    s = mean_us(send)
    costs[payload_type.__name__] = {
        "send": s,
        "receive": mean_us(send_receive) - s,
        "notify (consumed)": mean_us(notify_consumed),
    }
    for name, v in costs[payload_type.__name__].items():
        print(f"{payload_type.__name__:<18} {name:<18} {v:6.2f} us")
tick = (costs["Measurement"]["receive"] + costs["InnerLoopRef"]["receive"]
        + costs["SurfaceCommand"]["send"] + costs["SurfaceCommand"]["notify (consumed)"]
        + costs["ControllerStatus"]["send"] + costs["ControllerStatus"]["notify (consumed)"])
print(f"floor of one tick (2 receives, 2 sends with notify): {tick:.1f} us")
