"""bench-can: the CAN figures for docs/BENCHMARKS.md, on the default bus (the SIL's socketcand endpoint on
127.0.0.1), written as a markdown section to OUT.

1. Download and arm a full plan (the planner's 2.5 m leap, 64 + 64 table samples: the largest container, 1108 B):
   the firmware (ricochet-can-node: the real firmware on the SIL's bus endpoint, 1 kHz real time) against
   ricochet.can.protocol (cantools + can-isotp over python-can's socketcand client); from the first ISO-TP frame to the
   arm's acknowledgement. Also the whole `ricochet send-plan --plan` command, process start to exit.
2. Frames per second the endpoint delivers to two python-can clients at once, without loss: the endpoint (bus_flood:
   the same sil/bus.c the SIL links) offers K frames per 1 ms tick, each client counts what arrives and checks the
   sequence numbers.
3. Instructions per tick with the endpoint at work (tick_cost under valgrind --tool=callgrind, host build -O2):
   every tick counted on its own: idle, streams due, 16 consecutive frames in, the download-completing tick, the
   ticks of the container check until the PlanAck, a command; the worst tick of the download.
usage: bench_can.py NODE FLOOD TICK PLAN OUT"""
import os
import re
import socket
import statistics
import subprocess
import sys
import threading
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT / "tools"))

from ricochet.can.bus import open_bus  # noqa: E402
from ricochet.can.protocol import Robot  # noqa: E402

# Container bytes the firmware's plan check sweeps per tick: read from its header, the one place it is set.
RC_CHECK_BYTES = int(re.search(r"#define RC_PROTO_PLAN_CHECK_BYTES (\d+)u",
                               (ROOT / "firmware/include/ricochet/proto.h").read_text()).group(1))


def free_port():
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def start(cmd):
    p = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    assert p.stdout.readline().startswith("ready"), p.stderr.read()
    return p


def download_and_arm(node_bin, blob, runs=30):
    port = free_port()
    spec = f"socketcand:127.0.0.1:{port}"
    p = start([node_bin, "--bus", spec])
    try:
        bus = open_bus(spec)
        try:
            with Robot(bus) as r:
                times = []
                for i in range(runs):
                    t0 = time.perf_counter()
                    pid, _ = r.send_plan(blob)
                    r.arm(pid)
                    times.append((time.perf_counter() - t0) * 1e3)
                    r.abort()
        finally:
            bus.shutdown()
        env = dict(os.environ, PYTHONPATH=str(ROOT / "tools"))
        cli = []
        plan_file = ROOT / "build" / "bench" / "can_plan.bin"
        plan_file.write_bytes(blob)
        for _ in range(3):
            t0 = time.perf_counter()
            r = subprocess.run([sys.executable, "-m", "ricochet", "send-plan", "--bus", spec, "--plan",
                                str(plan_file)], capture_output=True, text=True, env=env)
            if r.returncode != 0:
                raise SystemExit(f"bench-can: send-plan failed: {r.stderr}")
            bus = open_bus(spec)   # armed means pumping: abort to a safe phase, where the next arm is accepted
            with Robot(bus) as rb:
                rb.abort()
            bus.shutdown()
            cli.append((time.perf_counter() - t0) * 1e3)
        return times, cli
    finally:
        p.terminate()
        p.wait(5)


def client_count(spec, seconds, result, key):
    bus = open_bus(spec)
    n, lost, last = 0, 0, None
    t_end = time.monotonic() + seconds
    while time.monotonic() < t_end:
        m = bus.recv(0.1)
        if m is None or m.arbitration_id != 0x123:
            continue
        seq = int.from_bytes(m.data, "little")
        if last is not None and seq != last + 1:
            lost += seq - last - 1
        last = seq
        n += 1
    bus.shutdown()
    result[key] = (n, lost)


def flood(flood_bin, per_tick, seconds=3.0, wait=1.5):
    port = free_port()
    spec = f"socketcand:127.0.0.1:{port}"
    p = start([flood_bin, spec, str(per_tick), "1000", str(seconds), str(wait)])
    res = {}
    ths = [threading.Thread(target=client_count, args=(spec, wait + seconds + 1.5, res, k)) for k in ("a", "b")]
    for t in ths:
        t.start()
    for t in ths:
        t.join()
    out, _ = p.communicate(timeout=30)
    sent = int(out.split("sent")[1])
    return sent, res


def tick_costs(tick_bin, plan):
    """Instructions of every counted tick (tick_cost dumps one callgrind part per tick, named by its kind):
    {kind: [instructions of each tick of that kind, in order]}."""
    cg = ROOT / "build" / "bench" / "can_tick.callgrind"
    env = dict(os.environ, LD_BIND_NOW="1")   # no lazy symbol binding inside a counted tick
    subprocess.run(["valgrind", "--tool=callgrind", "--combine-dumps=yes", f"--callgrind-out-file={cg}",
                    tick_bin, plan], capture_output=True, text=True, check=True, env=env)
    ticks = {}
    kind = None
    for line in cg.read_text().splitlines():
        m = re.match(r"desc: Trigger: Client Request: tick_(\w+)", line)
        if m:
            kind = m.group(1)
        elif line.startswith("summary:") and kind:
            ticks.setdefault(kind, []).append(int(line.split()[1]))
            kind = None
    return ticks


def main(node_bin, flood_bin, tick_bin, plan, out):
    blob = Path(plan).read_bytes()
    ticks = tick_costs(tick_bin, plan)
    times, cli = download_and_arm(node_bin, blob)
    rows = []
    for k in (1, 4, 16, 32, 64):
        sent, res = flood(flood_bin, k)
        rows.append((k, sent, res))
    cmd = "make bench-can (tests/can/bench_can.py)"
    lines = [
        "## CAN (bench-can)",
        "",
        f"Command: `{cmd}`. Default bus: the SIL's socketcand endpoint on 127.0.0.1 (sil/socketcand.c), the real "
        "firmware at 1 kHz real time (build/bin/ricochet-can-node), python-can 4.6.1's socketcand client.",
        "",
        f"Download and arm a full plan ({len(blob)} B container, the planner's 2.5 m leap, 64 + 64 table samples), "
        f"first ISO-TP frame to the ARM acknowledgement, {len(times)} runs with ricochet.can.protocol: "
        f"median **{statistics.median(times):.1f} ms**, min {min(times):.1f} ms, max {max(times):.1f} ms "
        "(target <= 100 ms).",
        f"The whole `ricochet send-plan --plan FILE` command (Python start, imports, connect, download, ack, arm, "
        f"exit): median {statistics.median(cli):.0f} ms over {len(cli)} runs.",
        "",
        "Frames per second the endpoint delivers to two python-can socketcand clients at once (each counts the "
        "frames of a 3 s burst and checks their sequence numbers; the firmware emits at most 16 frames per tick, "
        "the rows above 16 show the endpoint's headroom):",
        "",
        "| frames per 1 ms tick | offered frames/s | client A received | client B received | lost (A, B) |",
        "|---|---|---|---|---|",
    ]
    for k, sent, res in rows:
        (na, la), (nb, lb) = res["a"], res["b"]
        lines.append(f"| {k} | {sent / 3.0:,.0f} | {na / 3.0:,.0f}/s | {nb / 3.0:,.0f}/s | {la}, {lb} |")
    lines += [
        "",
        "Instructions per firmware tick (`rc_fw_step`, phase machine included, robot hanging) with the CAN endpoint "
        "at work, valgrind --tool=callgrind on the host build, every tick counted on its own (tests/can/tick_cost.c; "
        "target <= 10,000):",
        "",
        "| tick | ticks counted | max instructions | mean |",
        "|---|---|---|---|",
    ]
    names = {"idle": "idle (no frame, no stream due)", "stream": "streams due (5 frames out)",
             "cf16": "16 ISO-TP consecutive frames in", "ping": "PING command in, CmdAck out",
             "command": "ARM command in, CmdAck out (and the phase machine's first PUMP tick)",
             "complete": f"last frames of a {len(blob)} B download (the check begins)",
             "check": f"the check's ticks, {RC_CHECK_BYTES} B swept per tick, the last storing the plan + PlanAck"}
    for k in ("idle", "stream", "cf16", "complete", "check", "ping", "command"):
        if k in ticks:
            v = ticks[k]
            lines.append(f"| {names[k]} | {len(v)} | {max(v):,} | {statistics.mean(v):,.0f} |")
    dl = ticks.get("stream", [])[:1] + [c for k in ("cf16", "complete", "check") for c in ticks.get(k, [])]
    if dl:
        lines.append(f"\nWorst tick of the download (first frame to PlanAck, streams included): **{max(dl):,}** "
                     f"instructions; the PlanAck comes {len(ticks.get('check', []))} ticks after the last frame.")
    lines.append("")
    Path(out).write_text("\n".join(lines) + "\n")
    print("\n".join(lines))


if __name__ == "__main__":
    main(*sys.argv[1:])
