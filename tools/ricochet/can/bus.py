"""One CAN bus spec string for every tool and the SIL (docs/protocol.md):

    socketcand[:HOST[:PORT[:CHANNEL]]]   python-can's socketcand client; default 127.0.0.1:29536, channel can0
                                         (the SIL accepts any channel name; a real socketcand daemon needs its own)
    socketcan:IFACE                      python-can's SocketCAN interface on a Linux CAN interface (vcan0, can0)
"""
import logging
from dataclasses import dataclass

DEFAULT_HOST = "127.0.0.1"
DEFAULT_PORT = 29536
DEFAULT_CHANNEL = "can0"
DEFAULT_SPEC = f"socketcand:{DEFAULT_HOST}:{DEFAULT_PORT}"


class BusSpecError(ValueError):
    pass


@dataclass(frozen=True)
class BusSpec:
    interface: str          # python-can interface name
    channel: str
    host: str = ""
    port: int = 0

    def kwargs(self):
        kw = {"interface": self.interface, "channel": self.channel}
        if self.interface == "socketcand":
            kw.update(host=self.host, port=self.port, tcp_tune=True)
        return kw


def parse(spec):
    """BusSpec from a spec string, or BusSpecError saying what is wrong."""
    if not isinstance(spec, str) or not spec:
        raise BusSpecError("empty bus spec (want socketcand[:HOST[:PORT]] or socketcan:IFACE)")
    kind, _, rest = spec.partition(":")
    if kind == "socketcan":
        if not rest or len(rest) > 15 or ":" in rest:
            raise BusSpecError(f"bus spec {spec!r}: interface name must be 1..15 characters")
        return BusSpec("socketcan", rest)
    if kind == "socketcand":
        parts = rest.split(":") if rest else []
        if len(parts) > 3:
            raise BusSpecError(f"bus spec {spec!r}: want socketcand[:HOST[:PORT[:CHANNEL]]]")
        host = parts[0] if parts and parts[0] else DEFAULT_HOST
        port = DEFAULT_PORT
        if len(parts) > 1 and parts[1]:
            try:
                port = int(parts[1])
            except ValueError:
                raise BusSpecError(f"bus spec {spec!r}: port {parts[1]!r} is not a number") from None
            if not 1 <= port <= 65535:
                raise BusSpecError(f"bus spec {spec!r}: port must be 1..65535")
        channel = parts[2] if len(parts) > 2 and parts[2] else DEFAULT_CHANNEL
        return BusSpec("socketcand", channel, host, port)
    raise BusSpecError(f"bus spec {spec!r}: unknown bus {kind!r} (want socketcand[:HOST[:PORT]] or socketcan:IFACE)")


def open_bus(spec, deep_queue=False, **extra):
    """A python-can Bus for the spec string. deep_queue: on SocketCAN, an 8 MiB receive queue for a watcher that
    must not lose frames while it stalls (the monitor); a commander filters instead (ricochet.can.protocol)."""
    import can
    # python-can's socketcand client logs a warning each time a TCP read splits a frame line; that is normal
    # stream reassembly, not a fault, so keep it out of the terminal.
    logging.getLogger("can.interfaces.socketcand.socketcand").setLevel(logging.ERROR)
    s = parse(spec)
    bus = can.Bus(**s.kwargs(), **extra)
    if deep_queue and s.interface == "socketcan":
        _deep_receive_queue(bus)
    return bus


def _deep_receive_queue(bus, nbytes=8 << 20):
    """A SocketCAN socket queues ~200 kB by default (a few hundred frames, ~1 s of the robot's streams): a
    process that stalls longer (a loaded or emulated host) loses frames. Ask for 8 MiB (the forced variant when
    allowed, as root)."""
    import socket
    sock = getattr(bus, "socket", None)
    if sock is None:
        return
    for opt in (getattr(socket, "SO_RCVBUFFORCE", 33), socket.SO_RCVBUF):   # 33: Linux's SO_RCVBUFFORCE
        try:
            sock.setsockopt(socket.SOL_SOCKET, opt, nbytes)
            return
        except OSError:
            continue
