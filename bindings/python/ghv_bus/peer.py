"""The GHV peer protocol (bus-schema/README.md, "Writing a peer") for Python peers.

A controller is one function::

    from ghv_bus.peer import run_controller

    def step(measurement, reference):
        # measurement: ghv_bus.messages.Measurement (a private copy)
        # reference:   ghv_bus.messages.InnerLoopRef, or None before the first one
        return aileron_deg, elevator_deg, rudder_deg, equivalence_ratio

    run_controller(step)

``step`` may return

* ``(aileron_deg, elevator_deg, rudder_deg, equivalence_ratio)``: the helper mixes the
  elevons (``left = aileron + elevator``, ``right = -aileron + elevator``, the
  ``SurfaceCommand`` field docs);
* the same plus a fifth item, the ``sat::*`` bit set for ``ControllerStatus``;
* a ``SurfaceCommand`` (its surface fields and elevons are sent as given);
* ``(command, status)`` where ``command`` is one of the above and ``status`` a
  ``ControllerStatus`` whose content fields are sent as given.

The helper fills the headers (``seq``, ``sim_time_ns``, ``mono_ns`` from
``time.monotonic_ns()``, i.e. CLOCK_MONOTONIC), ``plant_seq``, and publishes a
``ControllerStatus`` after every command (scheduling point = the measurement's Mach,
weight and altitude, ``sched_index = u64::MAX``, health OK (DEGRADED while a lost
guidance's reference is held), the step's wall time, deadline misses; pass
``publish_status=False`` to publish none).

What it implements, in the README's order:

* environment: the ``GHV_*`` variables the launcher sets (bad or missing -> one line on
  stderr, exit 2);
* one iceoryx2 node with iceoryx2's default configuration (``iceoryx2.config.default()``,
  no config file is read), every service opened-or-created with exactly the contract's
  settings (publish-subscribe and event service of the same name);
* start barrier: every port first, then RUNNING heartbeats at 10 Hz from a background
  thread until the end (PyPI ``iceoryx2`` ports are thread-safe and its waits release the
  GIL, so the beat goes on while the main thread blocks or computes);
* lockstep: tick ``k`` is answered once ``Measurement`` ``k`` and ``InnerLoopRef`` with
  ``source_seq == k`` are in; waits block on the listeners in slices of at most 50 ms and
  time-outs are decided by CLOCK_MONOTONIC, never by an empty wake-up; guidance silent for
  half of ``GHV_LOCKSTEP_TIMEOUT_MS`` -> hold the last reference, answer, raise a
  ``GUIDANCE_LOST`` fault (once);
* real time: wake at ``epoch + k / bus_hz + period / 2`` (``clock_nanosleep`` with
  ``TIMER_ABSTIME`` on CLOCK_MONOTONIC), ``epoch = mono_ns - sim_time_ns`` of the first
  measurement, answer the newest measurement; the process asks for SCHED_FIFO 40 (best
  effort, ``GHV_PY_SCHED=other`` to skip) and logs its loop statistics at the end;
* shutdown: after tick ``GHV_TICKS - 1`` a STOPPING heartbeat, ports dropped, exit 0;
  SIGINT/SIGTERM -> STOPPING and exit 130 at the next tick; the plant's ``measurement``
  publisher gone (event 2/3 and no publisher left) -> one line on stderr, exit 1.

Needs PyPI ``iceoryx2==0.10.0``.
"""

import ctypes
import json
import os
import signal
import sys
import threading
import time

import iceoryx2 as iox2

from . import messages as m

__all__ = ["BusError", "Env", "Peer", "run_controller"]

U64_MAX = (1 << 64) - 1
_WAIT_SLICE_NS = 50_000_000  # longest single blocking wait: bounds signal and liveness latency
_HEARTBEAT_PERIOD_NS = 1_000_000_000 // 10  # README: heartbeats 10 Hz

# (GHV_ROLE, GHV_SLOT) -> the role code heartbeats and faults carry.
_ROLE_CODES = {
    ("controller", "primary"): m.role.CONTROLLER,
    ("controller", "backup"): m.role.CONTROLLER_BACKUP,
    ("guidance", None): m.role.GUIDANCE,
}


class BusError(Exception):
    """A failure that ends the peer: printed as one line on stderr, non-zero exit."""

    def __init__(self, text, status=1):
        super().__init__(text)
        self.status = status


class Stop(Exception):
    """SIGINT/SIGTERM was received: stop at the next tick."""


def log(text):
    """One log line on stdout (the launcher forwards it to the run's Log channel)."""
    print(text, flush=True)


# --------------------------------------------------------------------------- environment


class Env:
    """The variables of README "External processes" (``ghv_bus.messages.ENVIRONMENT``, the
    generated contract), parsed and checked: every variable the contract sets for this
    role must be there."""

    def __init__(self, environ=None):
        e = os.environ if environ is None else environ

        def get(name):
            value = e.get(name)
            if value is None or value == "":
                raise BusError(f"{name} is not set (this program is started by `ghv run`)", 2)
            return value

        def integer(name, minimum):
            text = get(name)
            try:
                value = int(text)
            except ValueError:
                raise BusError(f"{name}={text!r} is not an integer", 2) from None
            if value < minimum:
                raise BusError(f"{name}={value} must be at least {minimum}", 2)
            return value

        def number(name):
            text = get(name)
            try:
                return float(text)
            except ValueError:
                raise BusError(f"{name}={text!r} is not a number", 2) from None

        self.role = get("GHV_ROLE")
        if self.role not in ("controller", "guidance"):
            raise BusError(f"GHV_ROLE={self.role!r} is neither 'controller' nor 'guidance'", 2)
        # Every variable the contract sets for this role is required, whether this helper
        # uses it or not: a launcher that forgets one is a broken contract.
        applies = ("every process", "controllers") if self.role == "controller" else ("every process",)
        for var in m.ENVIRONMENT:
            if var.applies in applies:
                get(var.name)
        self.slot = get("GHV_SLOT") if self.role == "controller" else None
        if self.role == "controller" and self.slot not in ("primary", "backup"):
            raise BusError(f"GHV_SLOT={self.slot!r} is neither 'primary' nor 'backup'", 2)
        self.role_code = integer("GHV_ROLE_CODE", 0)
        expected = _ROLE_CODES[(self.role, self.slot)]
        if self.role_code != expected:
            raise BusError(f"GHV_ROLE_CODE={self.role_code} is not the code {expected} of "
                           f"GHV_ROLE={self.role}" + (f", GHV_SLOT={self.slot}" if self.slot else ""), 2)
        # The standby publishes on its own topics, which it learns here.
        self.command_topic = get("GHV_COMMAND_TOPIC") if self.slot else None
        self.status_topic = get("GHV_STATUS_TOPIC") if self.slot else None
        self.prefix = get("GHV_PREFIX")
        self.mode = get("GHV_MODE")
        if self.mode not in ("lockstep", "realtime"):
            raise BusError(f"GHV_MODE={self.mode!r} is neither 'lockstep' nor 'realtime'", 2)
        self.bus_hz = integer("GHV_BUS_HZ", 1)
        self.plant_integration_hz = integer("GHV_PLANT_INTEGRATION_HZ", 1)
        self.ticks = integer("GHV_TICKS", 1)
        self.duration_s = number("GHV_DURATION_S")
        self.scenario = get("GHV_SCENARIO")
        self.out = get("GHV_OUT")
        self.schema_version = integer("GHV_SCHEMA_VERSION", 0)
        if self.schema_version != m.SCHEMA_VERSION:
            raise BusError(
                f"the runtime speaks bus schema v{self.schema_version} but ghv_bus.messages is "
                f"v{m.SCHEMA_VERSION} (regenerate the bindings)",
                2,
            )
        self.lockstep_timeout_ms = integer("GHV_LOCKSTEP_TIMEOUT_MS", 1)
        self.deadline_periods = integer("GHV_DEADLINE_PERIODS", 1)
        self.recover_periods = integer("GHV_RECOVER_PERIODS", 0)

    @property
    def period_ns(self):
        """Bus period, ns (README: ``10^9 / GHV_BUS_HZ``)."""
        return 1_000_000_000 // self.bus_hz

    @property
    def name(self):
        """The role as the launcher names it: ``controller``, ``backup`` or ``guidance``."""
        return "backup" if self.slot == "backup" else self.role


# ----------------------------------------------------------------------------------- bus


def _copy(sample, payload_type):
    """A private copy of a received payload (the sample is released right after)."""
    value = payload_type.from_buffer_copy(sample.payload().contents)
    sample.delete()
    return value


class Subscriber:
    """A subscriber plus the listener of its event service."""

    def __init__(self, peer, payload_type, topic=None):
        self.peer = peer
        self.type = payload_type
        self.service, event = peer.open_services(payload_type, topic)
        settings = peer.settings(payload_type, topic)
        self.port = (
            self.service.subscriber_builder().buffer_size(settings.subscriber_buffer_size).create()
        )
        self.service_topic = settings.topic
        self.listener = event.listener_builder().create()
        self.publisher_event = False  # event 2 or 3 seen since the last check
        self.wait_errors = 0

    def drain(self):
        """Every sample received so far, oldest first (copies)."""
        out = []
        while True:
            sample = self.port.receive()
            if sample is None:
                return out
            out.append(_copy(sample, self.type))

    def wait(self, until_ns):
        """Block on the listener until an event or ``until_ns`` (at most one slice).

        Returns nothing: callers drain and decide by the clock (a wake-up may carry zero
        events, README "Caveats").
        """
        timeout = min(max(until_ns - time.monotonic_ns(), 0), _WAIT_SLICE_NS)
        try:
            activations = self.listener.timed_wait(iox2.Duration.from_nanos(timeout))
            self.wait_errors = 0
        except iox2.ListenerWaitError as e:
            # An interrupted wait (a signal) is an early wake-up; a persistent error is not.
            self.wait_errors += 1
            if self.wait_errors > 100:
                raise BusError(f"waiting on '{self.peer.env.prefix}/{self.service_topic}'"
                               f" fails: {e}") from None
            activations = []
        for activation in activations:
            if activation.id.as_value in (m.EVENT_PUBLISHER_DROPPED, m.EVENT_PUBLISHER_DEAD):
                self.publisher_event = True
        self.peer.check_signal()

    def publishers(self):
        """Publishers currently connected to the service."""
        return self.service.dynamic_config.number_of_publishers

    def delete(self):
        self.listener.delete()
        self.port.delete()


class Publisher:
    """A publisher plus a notifier (default event id 1) of its event service."""

    def __init__(self, peer, payload_type, topic=None):
        self.type = payload_type
        service, event = peer.open_services(payload_type, topic)
        self.port = service.publisher_builder().create()
        self.notifier = (
            event.notifier_builder().default_event_id(iox2.EventId.new(m.EVENT_SAMPLE)).create()
        )
        self.lock = threading.Lock()

    def send(self, payload):
        """Stamp ``mono_ns``, send, then notify event 1 (README "Services and wake-ups")."""
        with self.lock:
            payload.mono_ns = time.monotonic_ns()
            sample = self.port.loan_uninit()
            sample = sample.write_payload(payload)
            sample.send()
            self.notifier.notify()

    def delete(self):
        # Dropping the notifier emits event 2 to the listeners.
        self.port.delete()
        self.notifier.delete()


class Peer:
    """One role's iceoryx2 node and ports, plus the heartbeat thread."""

    def __init__(self, env):
        self.env = env
        self.role = env.role_code
        self.stop_requested = False
        self.newest_sim_time_ns = 0
        self.ports = []
        try:
            self.node = (
                iox2.NodeBuilder.new()
                .name(iox2.NodeName.new(f"py-{env.role}"))
                .config(iox2.config.default())
                .signal_handling_mode(iox2.SignalHandlingMode.Disabled)
                .create(iox2.ServiceType.Ipc)
            )
        except Exception as e:  # noqa: BLE001 - any iceoryx2 failure ends the peer
            raise BusError(f"cannot create the iceoryx2 node: {type(e).__name__} {e}") from None
        self._hb_pub = None
        self._hb_thread = None
        self._hb_stop = threading.Event()
        self._hb_seq = 0

    # -- services

    @staticmethod
    def settings(payload_type, topic=None):
        """The service settings of ``payload_type`` on ``topic`` (default: its own)."""
        if topic is None:
            return payload_type.SERVICE
        for s in payload_type.SERVICES:
            if s.topic == topic:
                return s
        raise BusError(f"{payload_type.__name__} does not travel on topic '{topic}' "
                       f"(its topics: {', '.join(s.topic for s in payload_type.SERVICES)})", 2)

    def open_services(self, payload_type, topic=None):
        """Open or create the publish-subscribe and event service of ``payload_type`` (on
        ``topic``, one of its ``SERVICES``, or its own)."""
        s = self.settings(payload_type, topic)
        name = f"{self.env.prefix}/{s.topic}"
        try:
            service_name = iox2.ServiceName.new(name)
            pubsub = (
                self.node.service_builder(service_name)
                .publish_subscribe(payload_type)
                .max_publishers(s.max_publishers)
                .max_subscribers(s.max_subscribers)
                .subscriber_max_buffer_size(s.subscriber_max_buffer_size)
                .history_size(s.history_size)
                .enable_safe_overflow(True)
                .open_or_create()
            )
        except Exception as e:  # noqa: BLE001
            theirs = self._existing_type(name)
            if theirs:
                raise BusError(
                    f"service '{name}' carries {theirs} but this peer speaks "
                    f"{payload_type.type_name()} ({ctypes.sizeof(payload_type)} bytes): {e}"
                ) from None
            raise BusError(
                f"cannot open service '{name}' as {payload_type.type_name()} "
                f"({ctypes.sizeof(payload_type)} bytes): {type(e).__name__} {e}"
            ) from None
        try:
            event = (
                self.node.service_builder(service_name)
                .event()
                .max_notifiers(s.max_publishers)
                .max_listeners(s.max_subscribers)
                .notifier_dropped_event(iox2.EventId.new(m.EVENT_PUBLISHER_DROPPED))
                .notifier_dead_event(iox2.EventId.new(m.EVENT_PUBLISHER_DEAD))
                .event_id_max_value(m.EVENT_ID_MAX)
                .open_or_create()
            )
        except Exception as e:  # noqa: BLE001
            raise BusError(f"cannot open event service '{name}': {type(e).__name__} {e}") from None
        return pubsub, event

    def _existing_type(self, name):
        """What an existing service says it carries (the informational ``ghv.*``
        attributes of services created by the Rust transport), or None."""
        try:
            for details in iox2.Service.list(iox2.config.default(), iox2.ServiceType.Ipc):
                if (details.name().to_string() == name
                        and details.messaging_pattern() == iox2.MessagingPattern.PublishSubscribe):
                    attrs = {a.key.to_string(): a.value.to_string()
                             for a in details.attributes().values}
                    if "ghv.type_name" in attrs:
                        return attrs["ghv.type_name"]
        except Exception:  # noqa: BLE001 - only a better error message is at stake
            pass
        return None

    def subscriber(self, payload_type, topic=None):
        return self._port(Subscriber, payload_type, topic)

    def publisher(self, payload_type, topic=None):
        return self._port(Publisher, payload_type, topic)

    def _port(self, cls, payload_type, topic=None):
        try:
            port = cls(self, payload_type, topic)
        except BusError:
            raise
        except Exception as e:  # noqa: BLE001
            raise BusError(
                f"cannot create a {cls.__name__.lower()} on "
                f"'{self.env.prefix}/{self.settings(payload_type, topic).topic}': "
                f"{type(e).__name__} {e}"
            ) from None
        self.ports.append(port)
        return port

    # -- heartbeat

    def start_heartbeat(self):
        """Open the heartbeat publisher (if not yet) and beat RUNNING at 10 Hz."""
        if self._hb_pub is None:
            self._hb_pub = self.publisher(m.Heartbeat)
        self._beat(m.hb_state.RUNNING)
        self._hb_thread = threading.Thread(target=self._heartbeat_loop, daemon=True)
        self._hb_thread.start()

    def _beat(self, state):
        self._hb_seq += 1
        self._hb_pub.send(
            m.Heartbeat(
                seq=self._hb_seq,
                sim_time_ns=self.newest_sim_time_ns,
                role=self.role,
                pid=os.getpid(),
                state=state,
                schema_version=m.SCHEMA_VERSION,
            )
        )

    def _heartbeat_loop(self):
        deadline = time.monotonic_ns()
        while True:
            deadline += _HEARTBEAT_PERIOD_NS
            if self._hb_stop.wait(max(deadline - time.monotonic_ns(), 0) / 1e9):
                return
            try:
                self._beat(m.hb_state.RUNNING)
            except Exception as e:  # noqa: BLE001 - the main thread notices a dead bus itself
                log(f"WARN heartbeat failed: {type(e).__name__} {e}")
                return

    # -- signals and shutdown

    def install_signal_handlers(self):
        def handler(signum, _frame):
            self.stop_requested = True

        signal.signal(signal.SIGINT, handler)
        signal.signal(signal.SIGTERM, handler)

    def check_signal(self):
        if self.stop_requested:
            raise Stop()

    def close(self, stopping=True):
        """Stop the heartbeat thread, publish STOPPING, drop every port."""
        self._hb_stop.set()
        if self._hb_thread is not None:
            self._hb_thread.join()
        if stopping and self._hb_pub is not None:
            try:
                self._beat(m.hb_state.STOPPING)
            except Exception:  # noqa: BLE001 - best effort on the way out
                pass
        for port in reversed(self.ports):
            try:
                port.delete()
            except Exception:  # noqa: BLE001
                pass
        self.ports = []
        self.node = None


# ------------------------------------------------------------------------------ controller


def _command(result, measurement, plant_seq):
    """Turn what ``step`` returned into a (SurfaceCommand, ControllerStatus or None, sat)."""
    status = None
    if isinstance(result, tuple) and len(result) == 2 and isinstance(result[1], m.ControllerStatus):
        result, status = result
    sat = 0
    if isinstance(result, m.SurfaceCommand):
        cmd = result
    else:
        values = tuple(result)
        if len(values) not in (4, 5):
            raise TypeError(f"step returned {len(values)} values; expected 4 or 5")
        ail, ele, rud, er = (float(v) for v in values[:4])
        if len(values) == 5:
            sat = int(values[4])
        cmd = m.SurfaceCommand(
            aileron_deg=ail,
            elevator_deg=ele,
            rudder_deg=rud,
            equivalence_ratio=er,
            left_elevon_deg=ail + ele,
            right_elevon_deg=-ail + ele,
        )
    cmd.seq = plant_seq
    cmd.sim_time_ns = measurement.sim_time_ns
    cmd.plant_seq = plant_seq
    return cmd, status, sat


class _Controller:
    """The controller role: the lockstep and real-time loops around ``step``."""

    def __init__(self, peer, step, publish_status):
        self.peer = peer
        self.env = peer.env
        self.step = step
        # Ports first (start barrier, step 1); the heartbeat comes after.
        self.meas = peer.subscriber(m.Measurement)
        self.ref_sub = peer.subscriber(m.InnerLoopRef)
        # The slot's own topics (the standby's are `*_backup`): GHV_COMMAND_TOPIC and
        # GHV_STATUS_TOPIC.
        self.cmd_pub = peer.publisher(m.SurfaceCommand, self.env.command_topic)
        self.status_pub = (
            peer.publisher(m.ControllerStatus, self.env.status_topic) if publish_status else None
        )
        self.fault_pub = peer.publisher(m.Fault)
        self.pending_meas = []  # received, not yet answered, oldest first
        self.newest_ref = None
        self.ref_by_seq = {}
        self.seen_measurement = False
        self.guidance_lost = False
        self.deadline_misses = 0
        self.longest_step_ns = 0
        self.answered = -1  # newest tick answered
        self.answers = 0  # ticks answered (fewer than GHV_TICKS if some were skipped)

    # -- receiving

    def _take_measurements(self):
        for sample in self.meas.drain():
            self.seen_measurement = True
            self.peer.newest_sim_time_ns = max(self.peer.newest_sim_time_ns, sample.sim_time_ns)
            self.pending_meas.append(sample)
        self._check_plant()

    def _take_refs(self):
        for ref in self.ref_sub.drain():
            self.newest_ref = ref
            if ref.source_seq > self.answered:
                self.ref_by_seq[ref.source_seq] = ref

    def _check_plant(self):
        """Plant gone: event 2/3 seen (or a measurement seen before) and no publisher left."""
        if self.meas.publisher_event or self.seen_measurement:
            self.meas.publisher_event = False
            if self.meas.publishers() == 0:
                raise BusError(
                    f"plant lost: service '{self.env.prefix}/measurement' has no publisher "
                    f"left (last answered tick {self.answered} of {self.env.ticks})"
                )

    def _wait_measurement(self):
        """Block until a measurement is pending (no time-out: the launcher ends a start that
        never comes, and a lost plant raises)."""
        while True:
            self._take_measurements()
            if self.pending_meas:
                return
            self.meas.wait(time.monotonic_ns() + _WAIT_SLICE_NS)

    # -- answering

    def _answer(self, measurement, reference):
        k = measurement.source_seq
        t0 = time.monotonic_ns()
        cmd, status, sat = _command(self.step(measurement, reference), measurement, k)
        loop_ns = time.monotonic_ns() - t0
        self.longest_step_ns = max(self.longest_step_ns, loop_ns)
        self.cmd_pub.send(cmd)
        self.answered = k
        self.answers += 1
        if self.status_pub is not None:
            if status is None:
                status = m.ControllerStatus(
                    sched_mach=measurement.mach,
                    sched_weight_lb=measurement.weight_lb,
                    sched_alt_ft=measurement.alt_ft,
                    sched_index=U64_MAX,
                    saturation_flags=sat,
                    # DEGRADED while the reference is held (guidance lost), else OK.
                    health=m.health.DEGRADED if self.guidance_lost else m.health.OK,
                    loop_time_ns=loop_ns,
                    deadline_misses=self.deadline_misses,
                    sched_clamped=0,
                    nearest_gamma=0.0,
                )
            status.seq = k
            status.sim_time_ns = measurement.sim_time_ns
            status.plant_seq = k
            self.status_pub.send(status)
        for seq in [s for s in self.ref_by_seq if s <= k]:
            del self.ref_by_seq[seq]

    def _fault(self, code, severity, text):
        fault = m.Fault(
            seq=max(self.answered + 1, 0),
            sim_time_ns=self.peer.newest_sim_time_ns,
            role=self.peer.role,
            pid=os.getpid(),
            code=code,
            severity=severity,
        )
        data = text.encode("ascii", "replace")[: len(fault.text)]
        ctypes.memmove(fault.text, data, len(data))
        self.fault_pub.send(fault)

    # -- loops

    def run(self):
        if self.env.mode == "lockstep":
            self._lockstep()
        else:
            self._realtime()

    def _lockstep(self):
        ref_wait_ns = self.env.lockstep_timeout_ms * 1_000_000 // 2
        k = 0
        while k < self.env.ticks:
            self.peer.check_signal()
            measurement = self._next_measurement(k)
            k = measurement.source_seq
            reference = self._reference_for(k, time.monotonic_ns() + ref_wait_ns)
            self._answer(measurement, reference)
            k += 1

    def _next_measurement(self, k):
        """Measurement ``k`` (waiting as long as the start takes); a newer one if the plant
        went on without us (it declared this controller lost): then the newest."""
        while True:
            self._wait_measurement()
            newest = self.pending_meas[-1]
            self.pending_meas = [s for s in self.pending_meas if s.source_seq >= k]
            if not self.pending_meas:
                continue  # only stale samples (already answered ticks)
            if self.pending_meas[0].source_seq == k:
                return self.pending_meas.pop(0)
            log(f"WARN measurement {newest.source_seq} arrived while tick {k} was due: the "
                "plant went on without this controller; answering the newest")
            self.pending_meas.clear()
            return newest

    def _reference_for(self, k, until_ns):
        """InnerLoopRef with ``source_seq == k``; the last one held after ``until_ns``."""
        while True:
            self._take_refs()
            if k in self.ref_by_seq:
                if self.guidance_lost:
                    self.guidance_lost = False
                    log(f"INFO guidance back at tick {k}")
                    self._fault(m.fault_code.GUIDANCE_RECOVERED, m.severity.INFO,
                                f"guidance recovered at tick {k}")
                return self.ref_by_seq[k]
            if time.monotonic_ns() >= until_ns:
                if not self.guidance_lost:
                    self.guidance_lost = True
                    log(f"WARN no InnerLoopRef for tick {k} in time: holding the last reference")
                    self._fault(m.fault_code.GUIDANCE_LOST, m.severity.WARNING,
                                f"guidance lost at tick {k}")
                return self.newest_ref
            self.ref_sub.wait(until_ns)
            self._take_measurements()  # the plant may be gone meanwhile (raises)

    def _realtime(self):
        # The first measurement fixes the epoch (README "Real time").
        self._wait_measurement()
        first = self.pending_meas[0]
        epoch = first.mono_ns - first.sim_time_ns
        k = first.source_seq
        lateness = []  # wake-up lateness, ns (the loop's jitter)
        self.stats = {"overruns": 0, "work_overruns": 0, "late_wakeups": 0, "work_max_ns": 0}
        try:
            self._realtime_loop(epoch, k, lateness)
        finally:
            if lateness:
                ordered = sorted(lateness)
                us = [ordered[round(q * (len(ordered) - 1))] / 1e3 for q in (0.5, 0.99, 1.0)]
                log(f"INFO realtime: controller loop at {self.env.bus_hz} Hz: {len(lateness)} "
                    f"wake-ups, jitter p50 {us[0]:.1f} us, p99 {us[1]:.1f} us, max {us[2]:.1f} us, "
                    f"{self.deadline_misses} deadline misses, longest step "
                    f"{self.longest_step_ns / 1e3:.1f} us")
                self._write_stats(len(lateness), us)

    def _write_stats(self, iterations, us):
        """The loop's statistics as the Rust nodes write theirs (``GHV_OUT/
        realtime_<role>.json``, README "Real time"), so that they land in the run's
        ``realtime.json`` and its report."""
        st = self.stats
        summary = [{
            "name": "controller (python)",
            "rate_hz": float(self.env.bus_hz),
            "iterations": iterations,
            "overruns": st["overruns"],
            "work_overruns": st["work_overruns"],
            "late_wakeups": st["late_wakeups"],
            "work_max_us": st["work_max_ns"] / 1e3,
            "jitter_p50_us": us[0],
            "jitter_p99_us": us[1],
            "jitter_max_us": us[2],
        }]
        path = os.path.join(self.env.out, f"realtime_{self.env.name}.json")
        try:
            with open(path, "w", encoding="utf-8") as f:
                json.dump(summary, f, indent=2)
        except OSError as e:
            log(f"WARN cannot write {path}: {e.strerror}")

    def _realtime_loop(self, epoch, k, lateness):
        period = self.env.period_ns
        half = period // 2
        while self.answered < self.env.ticks - 1:
            deadline = epoch + k * period + half
            _sleep_until(deadline, self.peer)
            woke = time.monotonic_ns()
            lateness.append(max(woke - deadline, 0))
            if woke - deadline > period:
                self.stats["late_wakeups"] += 1
            self._take_measurements()
            self._take_refs()
            if self.pending_meas:
                measurement = self.pending_meas[-1]
                self.pending_meas.clear()
                if measurement.source_seq > self.answered:
                    self._answer(measurement, self.newest_ref)
            now = time.monotonic_ns()
            self.stats["work_max_ns"] = max(self.stats["work_max_ns"], now - woke)
            if now > deadline + half:  # answered after the plant's next tick
                self.deadline_misses += 1
            if now > deadline + period:  # the next wake-up's deadline passed: an overrun
                self.stats["overruns"] += 1
                if now - woke > period:
                    self.stats["work_overruns"] += 1
            # Next wake-up: the next deadline not yet passed (lateness never accumulates).
            k = max(k + 1, (now - epoch - half) // period + 1)


def _sleep_until(deadline_ns, peer):
    """Absolute-deadline sleep on CLOCK_MONOTONIC (signals end it early)."""
    while True:
        peer.check_signal()
        now = time.monotonic_ns()
        if now >= deadline_ns:
            return
        if _clock_nanosleep is None:
            time.sleep((deadline_ns - now) / 1e9)
            continue
        ts = _Timespec(deadline_ns // 1_000_000_000, deadline_ns % 1_000_000_000)
        _clock_nanosleep(_CLOCK_MONOTONIC, _TIMER_ABSTIME, ctypes.byref(ts), None)


class _Timespec(ctypes.Structure):
    _fields_ = [("tv_sec", ctypes.c_long), ("tv_nsec", ctypes.c_long)]


_CLOCK_MONOTONIC = 1
_TIMER_ABSTIME = 1
try:
    _clock_nanosleep = ctypes.CDLL(None, use_errno=True).clock_nanosleep
    _clock_nanosleep.argtypes = [ctypes.c_int, ctypes.c_int, ctypes.c_void_p, ctypes.c_void_p]
    _clock_nanosleep.restype = ctypes.c_int
except (OSError, AttributeError):  # not Linux: fall back to a sleep computed from the deadline
    _clock_nanosleep = None


def _realtime_priority(priority=40):
    """Best effort: SCHED_FIFO for the real-time loop (not part of the contract). 40 stays
    below the 50 the Rust nodes log, so a slow Python step never delays the plant on a
    shared core. ``GHV_PY_SCHED=other`` keeps the default policy."""
    if os.environ.get("GHV_PY_SCHED") == "other" or not hasattr(os, "sched_setscheduler"):
        return
    try:
        os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(priority))
        log(f"INFO real-time scheduling: SCHED_FIFO priority {priority}")
    except OSError as e:
        log(f"WARN no real-time scheduling (SCHED_FIFO {priority}: {e.strerror}); "
            "deadlines may be missed under load")


# ------------------------------------------------------------------------------- entry point


def run_controller(step, publish_status=True, environ=None):
    """Run the controller role with ``step`` until the flight ends; never returns.

    Exit status: 0 after the last tick, 130 on SIGINT/SIGTERM, 1 on a bus failure or a
    lost plant, 2 on a bad environment; failures are one line on stderr.
    """
    peer = None
    status = 0
    try:
        env = Env(environ)
        if env.role != "controller":
            raise BusError(f"GHV_ROLE={env.role!r} but this program is a controller", 2)
        peer = Peer(env)
        peer.install_signal_handlers()
        controller = _Controller(peer, step, publish_status)
        if env.mode == "realtime":
            _realtime_priority()  # before the heartbeat thread, which inherits it
        peer.start_heartbeat()
        log(f"INFO python controller pid {os.getpid()} RUNNING on '{env.prefix}', {env.mode}, "
            f"{env.ticks} ticks at {env.bus_hz} Hz")
        controller.run()
        log(f"INFO answered {controller.answers} of {env.ticks} ticks, "
            f"{controller.deadline_misses} deadline misses")
    except Stop:
        log("INFO stopped on request")
        status = 130
    except BusError as e:
        print(f"error: {e}", file=sys.stderr, flush=True)
        status = e.status
    except Exception as e:  # noqa: BLE001 - a failing step ends the controller, one line
        print(f"error: {type(e).__name__}: {e}", file=sys.stderr, flush=True)
        status = 1
    if peer is not None:
        peer.close(stopping=True)
    sys.stdout.flush()
    sys.exit(status)
