"""The robot's CAN protocol on the host side (docs/protocol.md): frames encoded and decoded by cantools from the one
DBC (firmware/config/ricochet.dbc), plans downloaded with can-isotp over python-can.

    with Robot(open_bus("socketcand"), node=0) as r:
        plan_id, crc = r.send_plan(container)     # PlanAck, or PlanRejected with the robot's reason
        r.arm(plan_id)                             # CmdAck OK, or CommandRefused with the reason
"""
import queue
import threading
import time
from pathlib import Path

DBC_FILE = Path(__file__).resolve().parents[3] / "firmware" / "config" / "ricochet.dbc"
NODE_MAX = 15
OPCODES = {"ARM": 1, "ABORT": 2, "PING": 3, "GET_PLAN": 4, "ARM_NEXT": 5}
PHASES = ("HANG", "PUMP", "TAKEOFF", "FLIGHT", "CATCH", "SWING", "FAULT")
ISOTP_TX = "IsoTpToRobot"     # host -> robot
ISOTP_RX = "IsoTpFromRobot"   # robot -> host

_db = None


def database():
    """The DBC as cantools reads it (loaded once)."""
    global _db
    if _db is None:
        import cantools
        _db = cantools.database.load_file(str(DBC_FILE))
    return _db


def reason_names():
    """rc_result_t value -> name, from the DBC's CmdAck.result value table."""
    sig = database().get_message_by_name("CmdAck").get_signal_by_name("result")
    return {int(v): str(n) for v, n in sig.choices.items()}


def reason_name(code):
    return reason_names().get(int(code), f"reason {int(code)}")


def frame_id(name, node=0):
    if not 0 <= node <= NODE_MAX:
        raise ValueError(f"node id {node} outside 0..{NODE_MAX}")
    return database().get_message_by_name(name).frame_id + node


def encode(name, node=0, **signals):
    """A python-can Message for DBC message `name`, addressed to/from `node`."""
    import can
    m = database().get_message_by_name(name)
    return can.Message(arbitration_id=m.frame_id + node, is_extended_id=False, data=m.encode(signals))


def decode(msg, node=0):
    """(name, signals) for a frame of this node's protocol, or None for any other frame. Enumerated signals come
    back as plain numbers; names via PHASES / reason_name."""
    if msg.is_extended_id or msg.is_error_frame or msg.is_remote_frame:
        return None
    base = msg.arbitration_id - node
    try:
        m = database().get_message_by_frame_id(base)
    except KeyError:
        return None
    if m.name in (ISOTP_TX, ISOTP_RX) or len(msg.data) != m.length:
        return None
    return m.name, m.decode(bytes(msg.data), decode_choices=False)


def robot_filters(node=0):
    """python-can filters passing only the frames robot `node` sends (in the kernel, on SocketCAN)."""
    return [{"can_id": m.frame_id + node, "can_mask": 0x7FF, "extended": False}
            for m in database().messages if m.senders == ["Robot"]]


class ProtocolError(RuntimeError):
    pass


class PlanRejected(ProtocolError):
    def __init__(self, reason, phase, length, plan_id):
        self.reason, self.phase, self.length, self.plan_id = int(reason), int(phase), int(length), int(plan_id)
        super().__init__(f"robot rejected plan {self.plan_id:#x} ({self.length} B): {reason_name(self.reason)} "
                         f"(phase {PHASES[self.phase] if self.phase < len(PHASES) else self.phase})")


class CommandRefused(ProtocolError):
    def __init__(self, opcode, result, phase):
        self.opcode, self.result, self.phase = int(opcode), int(result), int(phase)
        op = {v: k for k, v in OPCODES.items()}.get(self.opcode, str(self.opcode))
        super().__init__(f"robot refused {op}: {reason_name(self.result)} "
                         f"(phase {PHASES[self.phase] if self.phase < len(PHASES) else self.phase})")


class Robot:
    """One robot (node) on a python-can bus: commands, plan download and readback, and a queue of its other
    frames (status, telemetry) for whoever watches."""

    def __init__(self, bus, node=0, isotp_params=None, filter_bus=True, kernel_isotp=None):
        """kernel_isotp: a SocketCAN interface name to move the ISO-TP transfers into the Linux kernel's can-isotp
        (CAN_ISOTP sockets, through the can-isotp package), instead of can-isotp's Python stack over python-can:
        the kernel paces the frames itself, so a slow or loaded host cannot stall a download."""
        if filter_bus:
            bus.set_filters(robot_filters(node))   # first: nothing else queues from now on
        import can
        import isotp
        self.bus, self.node = bus, node
        if filter_bus:
            # only this robot's frames reach Python (in the kernel on SocketCAN), and whatever queued up while
            # the tools were loading is dropped: a slow host must not read seconds of old telemetry first
            t_end = time.monotonic() + 2.0
            while bus.recv(0) is not None and time.monotonic() < t_end:
                pass
        self._ids = {frame_id(n, node) for n in ("CmdAck", "PlanAck", "PlanReject")}
        self._answers = queue.Queue()
        self.frames = queue.Queue(maxsize=100000)   # the robot's other frames (python-can Messages), for watchers
        self._seq = 0
        self._lock = threading.Lock()
        # The ISO-TP layer sees only this node's ISO-TP frames: fed everything (100s of telemetry frames a second)
        # it falls behind on a slow host and misses the robot's flow control deadline.
        self._isotp_rx_id = frame_id(ISOTP_RX, node)
        self._isotp_q = queue.Queue()
        addr = isotp.Address(isotp.AddressingMode.Normal_11bits, txid=frame_id(ISOTP_TX, node),
                             rxid=self._isotp_rx_id)
        params = {"blocking_send": True, "stmin": 0, "blocksize": 0, "tx_padding": 0xCC,
                  "rx_flowcontrol_timeout": 1000, "rx_consecutive_frame_timeout": 1000}
        params.update(isotp_params or {})
        self.stack = isotp.TransportLayer(rxfn=self._isotp_read, txfn=self._isotp_write, address=addr,
                                          params=params, read_timeout=0.02)
        self.ksock = None
        if kernel_isotp:
            self.ksock = isotp.socket(timeout=5.0)
            self.ksock.set_opts(txpad=0xCC)
            self.ksock.set_fc_opts(bs=0, stmin=0)
            self.ksock.bind(kernel_isotp, addr)
        self.notifier = can.Notifier(bus, [self._on_frame], timeout=0.01)
        self.stack.start()

    def _isotp_read(self, timeout):
        try:
            return self._isotp_q.get(timeout=timeout)
        except queue.Empty:
            return None

    def _isotp_write(self, m):
        import can
        self.bus.send(can.Message(arbitration_id=m.arbitration_id, is_extended_id=m.is_extended_id,
                                  data=bytes(m.data[:m.dlc] if m.dlc <= 8 else m.data)))

    def _on_frame(self, msg):
        if msg.arbitration_id == self._isotp_rx_id and not msg.is_extended_id:
            import isotp
            self._isotp_q.put(isotp.CanMessage(arbitration_id=msg.arbitration_id, dlc=msg.dlc,
                                               data=bytes(msg.data), extended_id=False))
            return
        # the notifier thread only routes; decoding happens in whoever waits (a busy bus stays cheap to follow)
        if msg.arbitration_id in self._ids:
            self._answers.put(msg)
        else:
            try:
                self.frames.put_nowait(msg)
            except queue.Full:
                pass

    def close(self):
        if self.ksock is not None:
            self.ksock.close()
        self.stack.stop()
        self.notifier.stop()

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()

    def _drain(self):
        while True:
            try:
                self._answers.get_nowait()
            except queue.Empty:
                return

    def _wait(self, accept, timeout):
        end = time.monotonic() + timeout
        while True:
            left = end - time.monotonic()
            if left <= 0:
                raise ProtocolError(f"no answer from node {self.node} within {timeout:g} s")
            try:
                msg = self._answers.get(timeout=left)
            except queue.Empty:
                continue
            d = decode(msg, self.node)
            if d is None:
                continue
            r = accept(*d)
            if r is not None:
                return r

    def command(self, op, plan_id=0, timeout=1.0):
        """Sends a Command and returns its CmdAck signals; CommandRefused when the result is not OK."""
        code = OPCODES[op] if isinstance(op, str) else int(op)
        with self._lock:
            self._seq = (self._seq + 1) & 0xFF
            seq = self._seq
        self.bus.send(encode("Command", self.node, opcode=code, seq=seq, plan_id=plan_id, reserved=0))

        def accept(name, s):
            return s if name == "CmdAck" and s["seq"] == seq and s["opcode"] == code else None
        ack = self._wait(accept, timeout)
        if ack["result"] != 0:
            raise CommandRefused(code, ack["result"], ack["phase"])
        return ack

    def arm(self, plan_id, timeout=1.0):
        return self.command("ARM", plan_id, timeout)

    def arm_next(self, plan_id, timeout=1.0):
        """During a leap: the stored plan armed by the robot itself at the catch, for the bar it catches."""
        return self.command("ARM_NEXT", plan_id, timeout)

    def abort(self, timeout=1.0):
        return self.command("ABORT", 0, timeout)

    def ping(self, timeout=1.0):
        return self.command("PING", 0, timeout)

    def send_plan(self, container, timeout=2.0):
        """Downloads a plan container; returns (plan_id, crc) from the robot's PlanAck, raises PlanRejected."""
        import isotp
        self._drain()
        if self.ksock is not None:
            try:
                self.ksock.send(bytes(container))
            except OSError as e:   # e.g. no flow control within the kernel's timeout
                raise ProtocolError(f"ISO-TP (kernel) download failed: {e}") from None
            return self._plan_answer(timeout)
        try:
            self.stack.send(bytes(container), send_timeout=timeout)
        except isotp.BlockingSendFailure as e:
            # the robot may have said why (e.g. overflow flow control for a too-long plan): prefer its reason
            try:
                return self._plan_answer(0.2)
            except ProtocolError:
                raise ProtocolError(f"ISO-TP download failed: {e}") from None
        return self._plan_answer(timeout)

    def _plan_answer(self, timeout):
        def accept(name, s):
            if name == "PlanAck":
                return ("ack", s["plan_id"], s["crc"])
            if name == "PlanReject":
                return ("reject", s)
            return None
        r = self._wait(accept, timeout)
        if r[0] == "reject":
            s = r[1]
            raise PlanRejected(s["reason"], s["phase"], s["length"], s["plan_id"])
        return r[1], r[2]

    def get_plan(self, timeout=2.0):
        """The container the robot last accepted, read back over ISO-TP."""
        self.command("GET_PLAN", 0, timeout)
        if self.ksock is not None:
            try:
                return bytes(self.ksock.recv())
            except OSError as e:
                raise ProtocolError(f"no readback from the robot: {e}") from None
        data = self.stack.recv(block=True, timeout=timeout)
        if data is None:
            raise ProtocolError("no readback from the robot")
        return bytes(data)

    def wait_frame(self, name, predicate=lambda s: True, timeout=1.0):
        """The next streamed frame `name` that arrives after this call and satisfies predicate."""
        while True:
            try:
                self.frames.get_nowait()
            except queue.Empty:
                break
        end = time.monotonic() + timeout
        while time.monotonic() < end:
            try:
                msg = self.frames.get(timeout=max(0.0, end - time.monotonic()))
            except queue.Empty:
                break
            d = decode(msg, self.node)
            if d is not None and d[0] == name and predicate(d[1]):
                return d[1]
        raise ProtocolError(f"no {name} frame within {timeout:g} s")
