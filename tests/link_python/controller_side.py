#!/usr/bin/env python3
"""A controller side of scorbot-sim's UDP link (protocol version 1), standard library only.

Written from docs/link.md ("The protocol (version 1)") alone, as a second, independent
implementation of the wire format: it says hello, answers each state with a command from a
simple open-loop law with awkward numbers (so a bit-exact transfer is tested), and says bye.

    python3 tests/link_python/controller_side.py --connect 127.0.0.1:PORT \
        --scenario scenarios/fig08_path.toml [--seed N] [--run-index 0] \
        --periods 50 --log OUT.json

Exit codes: 0 done (bye sent), 1 the link went silent mid-session, 2 bad input, refused,
no answer to the hello, or a peer of another protocol version.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import select
import socket
import struct
import sys
import time
import tomllib
import zlib

# ---------------------------------------------------------------------------------------------
# The frame

MAGIC = b"SCBL"
VERSION = 1
MAX_DATAGRAM = 512
MAX_TEXT = 200
# magic (4) + version (2) + at least one byte of message + CRC (4)
MIN_FRAME = 4 + 2 + 1 + 4

MSG_HELLO = 0
MSG_WELCOME = 1
MSG_REFUSE = 2
MSG_STATE = 3
MSG_COMMAND = 4
MSG_BYE = 5

STATUS_NAMES = {0: "Running", 1: "Holding", 2: "Stopped"}
PACING_NAMES = {0: "RealTime", 1: "Lockstep"}

U32_MAX = (1 << 32) - 1
U64_MAX = (1 << 64) - 1


class DecodeError(Exception):
    """A datagram that is not a well-formed version-1 frame or message."""


class OtherVersion(DecodeError):
    """A frame with a valid checksum but another protocol version."""

    def __init__(self, version: int):
        super().__init__(f"protocol version {version}")
        self.version = version


def crc32(data: bytes) -> int:
    return zlib.crc32(data) & 0xFFFFFFFF


def frame(message: bytes) -> bytes:
    body = MAGIC + struct.pack("<H", VERSION) + message
    out = body + struct.pack("<I", crc32(body))
    if len(out) > MAX_DATAGRAM:
        raise ValueError(f"frame of {len(out)} bytes exceeds {MAX_DATAGRAM}")
    return out


def unframe(datagram: bytes) -> bytes:
    """The message bytes of a datagram, or DecodeError (OtherVersion for another version)."""
    if len(datagram) < MIN_FRAME:
        raise DecodeError(f"short datagram ({len(datagram)} bytes)")
    if len(datagram) > MAX_DATAGRAM:
        raise DecodeError(f"long datagram ({len(datagram)} bytes)")
    if datagram[0:4] != MAGIC:
        raise DecodeError(f"bad magic {datagram[0:4].hex()}")
    (want,) = struct.unpack("<I", datagram[-4:])
    got = crc32(datagram[:-4])
    if want != got:
        raise DecodeError(f"bad checksum (frame says {want:08x}, bytes give {got:08x})")
    (version,) = struct.unpack("<H", datagram[4:6])
    if version != VERSION:
        raise OtherVersion(version)
    return datagram[6:-4]


# ---------------------------------------------------------------------------------------------
# postcard 1.x, the subset the protocol uses


class Writer:
    def __init__(self) -> None:
        self.buf = bytearray()

    def varint(self, value: int, limit: int) -> "Writer":
        if not 0 <= value <= limit:
            raise ValueError(f"varint {value} out of range")
        while True:
            byte = value & 0x7F
            value >>= 7
            if value:
                self.buf.append(byte | 0x80)
            else:
                self.buf.append(byte)
                return self

    def u32(self, value: int) -> "Writer":
        return self.varint(value, U32_MAX)

    def u64(self, value: int) -> "Writer":
        return self.varint(value, U64_MAX)

    def f64(self, value: float) -> "Writer":
        if not math.isfinite(value):
            raise ValueError(f"non-finite f64 {value!r} is never sent")
        self.buf += struct.pack("<d", value)
        return self

    def f64s(self, values, n: int) -> "Writer":
        if len(values) != n:
            raise ValueError(f"expected {n} numbers, got {len(values)}")
        for v in values:
            self.f64(v)
        return self

    def boolean(self, value: bool) -> "Writer":
        self.buf.append(1 if value else 0)
        return self

    def text(self, value: str) -> "Writer":
        data = value.encode("utf-8")
        if len(data) > MAX_TEXT or "\n" in value or "\r" in value:
            raise ValueError(f"text must be one line of at most {MAX_TEXT} bytes")
        self.u32(len(data))
        self.buf += data
        return self

    def bytes(self) -> bytes:
        return bytes(self.buf)


class Reader:
    """A bounds-checked reader: every read past the end raises DecodeError naming it."""

    def __init__(self, data: bytes) -> None:
        self.data = data
        self.pos = 0

    def take(self, n: int, what: str) -> bytes:
        if self.pos + n > len(self.data):
            raise DecodeError(
                f"truncated: {what} needs {n} bytes at offset {self.pos}, "
                f"{len(self.data) - self.pos} left"
            )
        out = self.data[self.pos : self.pos + n]
        self.pos += n
        return out

    def varint(self, max_bytes: int, limit: int, what: str) -> int:
        value = 0
        for i in range(max_bytes):
            (byte,) = self.take(1, what)
            value |= (byte & 0x7F) << (7 * i)
            if not byte & 0x80:
                if value > limit:
                    raise DecodeError(f"{what}: varint {value} overflows")
                return value
        raise DecodeError(f"{what}: varint longer than {max_bytes} bytes")

    def u32(self, what: str) -> int:
        return self.varint(5, U32_MAX, what)

    def u64(self, what: str) -> int:
        return self.varint(10, U64_MAX, what)

    def f64(self, what: str) -> float:
        (value,) = struct.unpack("<d", self.take(8, what))
        if not math.isfinite(value):
            raise DecodeError(f"{what}: {value!r} (NaN and infinities are never sent)")
        return value

    def f64s(self, n: int, what: str) -> list:
        return [self.f64(f"{what}[{i}]") for i in range(n)]

    def boolean(self, what: str) -> bool:
        (byte,) = self.take(1, what)
        if byte > 1:
            raise DecodeError(f"{what}: bool byte {byte:#04x}")
        return byte == 1

    def option(self, what: str) -> bool:
        (byte,) = self.take(1, what)
        if byte > 1:
            raise DecodeError(f"{what}: option tag {byte:#04x}")
        return byte == 1

    def text(self, what: str) -> str:
        n = self.u32(f"{what} length")
        if n > MAX_TEXT:
            raise DecodeError(f"{what}: text of {n} bytes (at most {MAX_TEXT})")
        raw = self.take(n, what)
        try:
            return raw.decode("utf-8")
        except UnicodeDecodeError as e:
            raise DecodeError(f"{what}: not UTF-8 ({e})") from None

    def end(self) -> None:
        if self.pos != len(self.data):
            raise DecodeError(f"{len(self.data) - self.pos} bytes left over after the message")


# ---------------------------------------------------------------------------------------------
# Messages


def encode_hello(session: int, scenario: str, scenario_crc: int, run_index: int, period_s: float) -> bytes:
    w = Writer().u32(MSG_HELLO).u64(session).text(scenario).u32(scenario_crc).u32(run_index).f64(period_s)
    return frame(w.bytes())


def encode_command(session: int, seq: int, answers: int, displacement_t, duration_s: float) -> bytes:
    w = Writer().u32(MSG_COMMAND).u64(session).u64(seq).u64(answers).f64s(displacement_t, 3).f64(duration_s)
    return frame(w.bytes())


def encode_bye(session: int, completed: bool, reason: str) -> bytes:
    w = Writer().u32(MSG_BYE).u64(session).boolean(completed).text(reason)
    return frame(w.bytes())


def decode_message(message: bytes) -> dict:
    """A decoded robot → controller message (Welcome, Refuse, State) as a dict."""
    r = Reader(message)
    kind = r.u32("message index")
    if kind == MSG_WELCOME:
        out = {"kind": "Welcome", "session": r.u64("session"), "run_index": r.u32("run_index"),
               "period_s": r.f64("period_s")}
        pacing = r.u32("pacing")
        if pacing == 0:
            out["pacing"] = {"name": "RealTime", "pace": r.f64("pace")}
        elif pacing == 1:
            out["pacing"] = {"name": "Lockstep"}
        else:
            raise DecodeError(f"pacing index {pacing}")
        out["resend_s"] = r.f64("resend_s")
        out["watchdog_periods"] = r.u32("watchdog_periods")
    elif kind == MSG_REFUSE:
        out = {"kind": "Refuse", "session": r.u64("session"), "reason": r.text("reason")}
    elif kind == MSG_STATE:
        out = {"kind": "State", "session": r.u64("session"), "seq": r.u64("seq"), "time_s": r.f64("time_s")}
        out["joint_angles_rad"] = r.f64s(5, "joint_angles_rad") if r.option("joint_angles_rad") else None
        out["tool_centre_t"] = r.f64s(3, "tool_centre_t")
        out["sensor_origin_t"] = r.f64s(3, "sensor_origin_t")
        out["sensor_rotation_t"] = r.f64s(4, "sensor_rotation_t")
        out["force_s"] = r.f64s(3, "force_s")
        out["torque_s"] = r.f64s(3, "torque_s")
        status = r.u32("status")
        if status == 0:
            out["status"] = {"name": "Running"}
        elif status == 1:
            out["status"] = {"name": "Holding", "missed_periods": r.u32("missed_periods")}
        elif status == 2:
            out["status"] = {"name": "Stopped", "reason": r.text("stop reason")}
        else:
            raise DecodeError(f"status index {status}")
        if r.option("sim_truth"):
            out["sim_truth"] = {
                "contact_force_t": r.f64s(3, "contact_force_t"),
                "probe_centre_t": r.f64s(3, "probe_centre_t"),
                "physics_steps": r.u64("physics_steps"),
            }
        else:
            out["sim_truth"] = None
    elif kind in (MSG_HELLO, MSG_COMMAND, MSG_BYE):
        # Well-formed perhaps, but never sent to a controller; decode to check, then refuse.
        raise DecodeError(f"message index {kind} goes controller → robot")
    else:
        raise DecodeError(f"unknown message index {kind}")
    r.end()
    return out


# ---------------------------------------------------------------------------------------------
# The scenario


def scenario_identity(path: str, seed_arg):
    raw = open(path, "rb").read()
    try:
        doc = tomllib.loads(raw.decode("utf-8"))
    except (UnicodeDecodeError, tomllib.TOMLDecodeError) as e:
        fail(f"{path}: not a scenario file: {e}")
    if seed_arg is not None:
        seed = seed_arg
    else:
        seed = doc.get("seed", 0)
    if not isinstance(seed, int) or isinstance(seed, bool) or not 0 <= seed <= U64_MAX:
        fail(f"{path}: seed {seed!r} is not a u64")
    name = doc.get("name")
    if not isinstance(name, str):
        fail(f"{path}: no top-level `name`")
    identity = zlib.crc32(seed.to_bytes(8, "little"), zlib.crc32(raw)) & 0xFFFFFFFF
    ctl = doc.get("controller", {}) if isinstance(doc.get("controller"), dict) else {}
    # docs/link.md: the period is 1.0 / [controller] rate_hz in f64, default 100 Hz.
    rate_hz = ctl.get("rate_hz", 100.0)
    if not isinstance(rate_hz, (int, float)) or isinstance(rate_hz, bool) or not rate_hz > 0:
        fail(f"{path}: controller.rate_hz {rate_hz!r} is not a positive number")
    period_s = 1.0 / float(rate_hz)
    period_from = "1 / [controller] rate_hz"
    return name, identity, seed, period_s, period_from


# ---------------------------------------------------------------------------------------------
# The law


def law(k: int):
    dx = 1.0e-5 * math.sin(0.37 * k + 0.1)
    dy = -2.0e-5 * (1.0 + math.cos(0.23 * k)) / 3.0
    return [dx, dy, 0.0]


# ---------------------------------------------------------------------------------------------
# The link


def fail(msg: str, code: int = 2):
    print(f"controller_side.py: {msg}", file=sys.stderr)
    sys.exit(code)


def parse_addr(text: str):
    if text.startswith("["):
        host, _, rest = text[1:].partition("]")
        port = rest.lstrip(":")
    else:
        host, _, port = text.rpartition(":")
    try:
        port = int(port)
    except ValueError:
        port = -1
    if not host or not 0 < port < 65536:
        fail(f"--connect {text}: expected HOST:PORT")
    try:
        infos = socket.getaddrinfo(host, port, type=socket.SOCK_DGRAM)
    except socket.gaierror as e:
        fail(f"--connect {text}: {e}")
    return infos[0][0], infos[0][4]


class Link:
    def __init__(self, addr_text: str):
        family, self.peer = parse_addr(addr_text)
        self.addr_text = addr_text
        self.sock = socket.socket(family, socket.SOCK_DGRAM)
        self.sock.connect(self.peer)  # the kernel then delivers only the peer's datagrams
        self.refused = False
        self.dropped = {}

    def drop(self, why: str):
        self.dropped[why] = self.dropped.get(why, 0) + 1

    def send(self, datagram: bytes):
        try:
            self.sock.send(datagram)
        except ConnectionRefusedError:
            self.refused = True

    def recv(self, timeout: float):
        """One decoded message, or None on timeout. Drops (and counts) anything malformed."""
        deadline = time.monotonic() + max(timeout, 0.0)
        while True:
            left = deadline - time.monotonic()
            if left < 0:
                return None
            ready, _, _ = select.select([self.sock], [], [], left)
            if not ready:
                return None
            try:
                data, src = self.sock.recvfrom(65536)
            except ConnectionRefusedError:
                self.refused = True
                continue
            if src[:2] != self.peer[:2]:
                self.drop("other_peer")
                continue
            try:
                msg = decode_message(unframe(data))
            except OtherVersion:
                raise
            except DecodeError as e:
                self.drop("malformed")
                print(f"controller_side.py: dropped a datagram: {e}", file=sys.stderr)
                continue
            return msg


def run(args) -> int:
    name, identity, seed, period_s, period_from = scenario_identity(args.scenario, args.seed)
    session = (0x5EED + args.run_index) & U64_MAX
    link = Link(args.connect)
    hello = encode_hello(session, name, identity, args.run_index, period_s)
    log = {"session": session, "identity": identity, "scenario": name, "seed": seed,
           "period_s": period_s, "period_from": period_from,
           "welcome": None, "states": [], "commands": [], "dropped": link.dropped}

    def write_log():
        if args.log:
            with open(args.log, "w") as f:
                json.dump(log, f, indent=1)
                f.write("\n")

    # 1. Hello every 0.1 s until a Welcome or Refuse of our session.
    give_up = time.monotonic() + args.connect_timeout_s
    welcome = None
    next_hello = time.monotonic()
    try:
        while welcome is None:
            now = time.monotonic()
            if now >= give_up:
                write_log()
                what = "nothing listens there (connection refused)" if link.refused else \
                    f"no welcome within {args.connect_timeout_s:g} s"
                fail(f"--connect {args.connect}: {what}")
            if now >= next_hello:
                link.send(hello)
                next_hello = now + 0.1
            msg = link.recv(min(next_hello, give_up) - time.monotonic())
            if msg is None:
                continue
            if msg["session"] != session:
                link.drop("other_session")
                continue
            if msg["kind"] == "Refuse":
                log["refused"] = msg["reason"]
                write_log()
                fail(f"refused by the robot side: {msg['reason']}")
            if msg["kind"] == "Welcome":
                welcome = msg
            else:
                link.drop("before_welcome")
    except OtherVersion as e:
        write_log()
        fail(f"--connect {args.connect}: the robot side speaks protocol version {e.version}, "
             f"this controller {VERSION}")
    log["welcome"] = {k: v for k, v in welcome.items() if k != "kind"}
    if welcome["run_index"] != args.run_index or welcome["period_s"] != period_s:
        write_log()
        fail(f"welcome does not match the hello (run {welcome['run_index']}, "
             f"period {welcome['period_s']!r} s)")

    # 2. Answer states.
    silence_s = max(args.silence_s, 3.0 * welcome["resend_s"])
    highest_seen = None  # highest state seq seen
    last_answered = None  # (state seq, command datagram)
    next_cmd_seq = 0
    stop_reason = None
    while True:
        try:
            msg = link.recv(silence_s)
        except OtherVersion:
            link.drop("other_version")
            continue
        if msg is None:
            write_log()
            bye = encode_bye(session, False, f"python controller side: no state for {silence_s:g} s")
            for _ in range(3):
                link.send(bye)
            fail(f"no state for {silence_s:g} s after {next_cmd_seq} commands", 1)
        if msg["session"] != session:
            link.drop("other_session")
            continue
        if msg["kind"] == "Welcome":
            continue  # a welcome repeated for a repeated hello
        if msg["kind"] != "State":
            link.drop("unexpected")
            continue
        # Gather what else is waiting: only the newest fresh state is answered.
        batch = [msg]
        while True:
            try:
                more = link.recv(0.0)
            except OtherVersion:
                link.drop("other_version")
                continue
            if more is None:
                break
            if more["session"] != session:
                link.drop("other_session")
            elif more["kind"] == "State":
                batch.append(more)
        fresh = None
        resend = False
        for st in batch:
            seq = st["seq"]
            if highest_seen is None or seq > highest_seen:
                if fresh is not None:
                    link.drop("superseded")
                highest_seen = seq
                fresh = st
                log["states"].append({
                    "seq": seq, "time_s": st["time_s"], "tool_centre_t": st["tool_centre_t"],
                    "force_s": st["force_s"], "status": st["status"]["name"],
                    "has_sim_truth": st["sim_truth"] is not None,
                })
            elif last_answered is not None and seq == last_answered[0]:
                resend = True
            else:
                link.drop("old_or_duplicate")
        if fresh is not None:
            if fresh["status"]["name"] == "Stopped":
                stop_reason = fresh["status"]["reason"]
                break
            if fresh["seq"] >= args.periods:
                break
            disp = law(fresh["seq"])
            cmd = encode_command(session, next_cmd_seq, fresh["seq"], disp, period_s)
            log["commands"].append({"seq": next_cmd_seq, "answers": fresh["seq"], "dx_m": disp[0],
                                    "dy_m": disp[1], "dz_m": disp[2], "duration_s": period_s})
            next_cmd_seq += 1
            last_answered = (fresh["seq"], cmd)
            link.send(cmd)
        elif resend:
            link.send(last_answered[1])

    # 3. Bye.
    if stop_reason is not None:
        print(f"controller_side.py: the robot side stopped: {stop_reason}", file=sys.stderr)
        log["robot_stopped"] = stop_reason
    bye = encode_bye(session, False, f"python controller side: done after {next_cmd_seq} periods")
    for _ in range(3):
        link.send(bye)
    write_log()
    return 0


# ---------------------------------------------------------------------------------------------
# Checks against the examples the page gives


def page_hello_example() -> bytes:
    """The worked hello example of docs/link.md: the code block after `<!-- hello-example -->`."""
    page = open(os.path.join(os.path.dirname(__file__), "..", "..", "docs", "link.md"),
                encoding="utf-8").read()
    block = page.split("<!-- hello-example -->", 1)[1].split("```", 2)[1]
    return bytes.fromhex(block.removeprefix("text").replace(" ", "").replace("\n", ""))


def self_test() -> int:
    assert Writer().u32(300).bytes() == bytes([0xAC, 0x02])
    assert Writer().u32(0).bytes() == b"\x00"
    assert Writer().f64(0.01).bytes() == bytes.fromhex("7b14ae47e17a843f")
    ours = encode_hello(0x5EED, "fig08_path", 0x12345678, 0, 0.01)
    example = page_hello_example()
    if ours != example:
        print(f"our hello:    {ours.hex(' ')}\npage's hello: {example.hex(' ')}", file=sys.stderr)
        return 1
    # Round trips of the reader on messages built by hand.
    st = (Writer().u32(MSG_STATE).u64(1).u64(7).f64(0.07).boolean(False).f64s([1, 2, 3], 3)
          .f64s([0, 0, 0], 3).f64s([0, 0, 0, 1], 4).f64s([0.5, -0.5, 0], 3).f64s([0, 0, 0], 3)
          .u32(1).u32(2).boolean(True).f64s([1, 0, 0], 3).f64s([0, 1, 0], 3).u64(70).bytes())
    d = decode_message(unframe(frame(st)))
    assert d["seq"] == 7 and d["status"] == {"name": "Holding", "missed_periods": 2}
    assert d["sim_truth"]["physics_steps"] == 70
    for cut in range(len(st)):
        try:
            decode_message(unframe(frame(st[:cut])))
        except DecodeError:
            pass
        else:
            raise AssertionError(f"truncation at {cut} not caught")
    try:
        decode_message(unframe(frame(st + b"\x00")))
        raise AssertionError("trailing byte not caught")
    except DecodeError:
        pass
    bad = bytearray(frame(st))
    bad[10] ^= 1
    try:
        unframe(bytes(bad))
        raise AssertionError("bad CRC not caught")
    except DecodeError:
        pass
    print("self-test passed")
    return 0


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--connect", help="the robot side, HOST:PORT")
    p.add_argument("--scenario", help="the scenario file serve runs")
    p.add_argument("--seed", type=int, default=None)
    p.add_argument("--run-index", type=int, default=0)
    p.add_argument("--periods", type=int, default=50)
    p.add_argument("--log", default=None)
    p.add_argument("--connect-timeout-s", type=float, default=10.0)
    p.add_argument("--silence-s", type=float, default=5.0,
                   help="give up when no message arrives for this long mid-session")
    p.add_argument("--self-test", action="store_true")
    args = p.parse_args(argv)
    if args.self_test:
        return self_test()
    if not args.connect or not args.scenario:
        fail("--connect and --scenario are required")
    if not 0 <= args.run_index <= U32_MAX or args.periods < 0:
        fail("--run-index must be a u32 and --periods non-negative")
    try:
        return run(args)
    except OSError as e:
        fail(f"{e}")


if __name__ == "__main__":
    sys.exit(main())
