"""A lockstep host session against a firmware image in QEMU (docs/protocol.md sections 4 and 5).

    python3 -m tacit_client.session [--image PATH] [--scenario TOML] [--ticks N] [--out DIR]
    python3 -m tacit_client.session --port /dev/ttyACM0 [--baud 921600] [...]

boots the mobile follower image in `qemu-system-arm` (mps2-an386, its UART0 on a TCP socket this
host listens on), or with `--port` opens a board's serial port (pyserial, `serial_port.py`); sends
`Hello` and checks the `Identity` (protocol 3, follower, mobile, the hash of
docs/protocol-schema/mobile-follower.txt), sends `Configure` (the scenario's `[follower]` table,
`[sim] control_rate_hz`, and `[sim] hold_ticks` or its default 20; a refused one raises
`ConfigureRefused`, which prints the robot's reason as tacit does), then per control period
`Sensors(seq n) 0x00 Tick(seq n+1)` with the readings of its own Scenario A plant (`plant.PlantA`),
and applies each `Command` to the plant. Every byte sent and received is recorded, so another
implementation (`tacit replay`) can be fed the same stream."""

import argparse
import math
import os
import socket
import subprocess
import sys
import tempfile
import time
import tomllib
from dataclasses import dataclass, field
from pathlib import Path

from . import PROTOCOL_VERSION
from .frame import MAX_PAYLOAD, FrameError, Oversized, Splitter, decode_frame, encode_frame
from .messages import (
    FUNNEL_EXIT_FORCE,
    FUNNEL_EXIT_TORQUE,
    MOBILE_FOLLOWER,
    OVERRUN,
    CommandReply,
    Configure,
    FollowerParams,
    FollowerSensors,
    Hello,
    IdentityReply,
    Image,
    Mode,
    RefusedReply,
    Refusal,
    RejectedReply,
    Sensors,
    Tick,
    decode_from_robot,
    mobile_command,
)
from .plant import PlantA
from .postcard import f32
from .schema import schema_hash

REPO = Path(__file__).resolve().parents[3]
DEFAULT_IMAGE = REPO / "boards/mps2-an386/target/thumbv7em-none-eabihf/release/follower"
DEFAULT_SCENARIO = REPO / "scenarios/mobile/a1-follower-manoeuvres-1khz.toml"
# The guide, "Faults and bad input": `[sim] hold_ticks`, default 20.
DEFAULT_HOLD_TICKS = 20
DEFAULT_TIMEOUT_S = 20.0


class SessionError(RuntimeError):
    pass


class ConfigureRefused(SessionError):
    """The robot answered a `Configure` with `Refused` (protocol 3): its parameters broke a rule. The
    image keeps its mode (`refusal.mode`) and its previous configuration, if any.

    `str(e)` is the sentence tacit prints for the refusal ("`k_f_mps` must be > 0",
    docs/protocol.md section 3); `param`, `rule` (the code) and `rule_name` say it for a program."""

    def __init__(self, refusal: Refusal, seq: int) -> None:
        super().__init__(refusal.describe())
        self.refusal = refusal
        self.seq = seq

    @property
    def param(self) -> str:
        return self.refusal.param

    @property
    def rule(self) -> int:
        return self.refusal.rule

    @property
    def rule_name(self) -> str | None:
        return self.refusal.rule_name


class Qemu:
    """One `qemu-system-arm` running `image`, its UART0 connected to a socket we listen on. Stops the
    emulator (the process it started, by its handle) on close."""

    def __init__(self, image: Path, qemu: str = "qemu-system-arm", timeout: float = DEFAULT_TIMEOUT_S,
                 log: Path | None = None, icount_shift: int | None = None) -> None:
        self.timeout = timeout
        listener = socket.socket(socket.AF_INET, socket.SOCK_STREAM)
        listener.bind(("127.0.0.1", 0))
        listener.listen(1)
        port = listener.getsockname()[1]
        cmd = [
            qemu, "-cpu", "cortex-m4", "-machine", "mps2-an386", "-display", "none", "-monitor", "none",
            "-semihosting-config", "enable=on,target=native",
            "-chardev", f"socket,id=u0,host=127.0.0.1,port={port},server=off,nodelay=on",
            "-serial", "chardev:u0", "-kernel", str(image),
        ]
        if icount_shift is not None:
            cmd += ["-icount", f"shift={icount_shift},align=off,sleep=off"]
        self.stderr = tempfile.TemporaryFile()
        self.log = open(log, "wb") if log else subprocess.DEVNULL
        self.proc = subprocess.Popen(cmd, stdin=subprocess.DEVNULL, stdout=self.log, stderr=self.stderr)
        try:
            listener.settimeout(0.05)
            start = time.monotonic()
            while True:
                try:
                    self.sock, _ = listener.accept()
                    break
                except socket.timeout:
                    if self.proc.poll() is not None:
                        raise SessionError(f"QEMU exited ({self.proc.returncode}) before connecting: {self.why()}")
                    if time.monotonic() - start > timeout:
                        raise SessionError(f"QEMU did not connect within {timeout} s")
        except BaseException:
            self.close()
            raise
        finally:
            listener.close()
        self.sock.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)
        self.sock.settimeout(timeout)

    def why(self) -> str:
        self.stderr.seek(0)
        return self.stderr.read().decode(errors="replace").strip()

    def close(self) -> None:
        sock = getattr(self, "sock", None)
        if sock is not None:
            sock.close()
        if self.proc.poll() is None:
            self.proc.kill()
        self.proc.wait()
        if self.log is not subprocess.DEVNULL:
            self.log.close()
        self.stderr.close()

    def __enter__(self) -> "Qemu":
        return self

    def __exit__(self, *exc) -> None:
        self.close()


class Link:
    """The host's side of one robot link over a stream socket: numbers and frames what it sends,
    splits and decodes what comes back, and records both byte streams exactly."""

    def __init__(self, sock: socket.socket, image: Image, decode_command=mobile_command) -> None:
        self.sock = sock
        self.image = image
        self.decode_command = decode_command
        self.seq = 0
        self.sent = bytearray()
        self.received = bytearray()
        self.splitter = Splitter()
        self.pending: list = []  # decoded replies not yet taken
        self.skipped_rejections: list = []

    def frame(self, msg) -> tuple[int, bytes]:
        """`msg` as the next frame; the host's count advances by one per frame (section 4)."""
        seq = self.seq
        self.seq = (self.seq + 1) & 0xFFFFFFFF
        return seq, encode_frame(seq, msg.encode(self.image))

    def write(self, data: bytes) -> None:
        self.sent += data
        self.sock.sendall(data)

    def read_reply(self):
        """The next reply: (seq, message), or (None, FrameError/Oversized) for a reply that does not
        decode."""
        while not self.pending:
            try:
                chunk = self.sock.recv(4096)
            except socket.timeout:
                raise SessionError(f"no reply within {self.sock.gettimeout()} s") from None
            if not chunk:
                raise SessionError("the link closed")
            self.received += chunk
            for f in self.splitter.feed(chunk):
                if isinstance(f, Oversized):
                    self.pending.append((None, f))
                    continue
                try:
                    self.pending.append(decode_frame(f, lambda r: decode_from_robot(r, self.decode_command)))
                except FrameError as e:
                    self.pending.append((None, e))
        return self.pending.pop(0)

    def request(self, msg) -> tuple[int, object]:
        """Sends one frame and returns the reply that answers it, skipping `Rejected` answers to
        earlier frames; a `Rejected` naming this frame stops with the robot's reason."""
        seq, data = self.frame(msg)
        self.write(data)
        return seq, self.answer(seq)

    def answer(self, seq: int):
        while True:
            rseq, reply = self.read_reply()
            if isinstance(reply, (FrameError, Oversized)):
                raise SessionError(f"a reply frame does not decode: {reply}")
            if isinstance(reply, RejectedReply):
                if reply.rejection.seq == seq:
                    raise SessionError(f"the robot rejected frame {seq}: {reply.debug()}")
                self.skipped_rejections.append(reply)
                continue
            return reply

    def configure(self, cfg: Configure) -> tuple[int, CommandReply]:
        """Sends `cfg` and returns (its seq, the `Command` accepting it: mode `Ready`). A `Refused`
        answer raises `ConfigureRefused`, which carries the key and the rule and prints tacit's
        sentence; any other answer is a `SessionError`."""
        seq, reply = self.request(cfg)
        if isinstance(reply, RefusedReply):
            raise ConfigureRefused(reply.refusal, seq)
        if not isinstance(reply, CommandReply) or reply.status.mode != Mode.Ready:
            raise SessionError(f"Configure {seq} answered with {reply.debug()}")
        return seq, reply

    def drain(self, quiet_s: float = 0.2) -> bytes:
        """Whatever else arrives within `quiet_s` (nothing, on a correct robot)."""
        self.sock.settimeout(quiet_s)
        extra = bytearray()
        try:
            while chunk := self.sock.recv(4096):
                extra += chunk
        except (socket.timeout, ConnectionError):
            pass
        self.received += extra
        return bytes(extra)


def follower_configure(sc: dict) -> Configure:
    """`Configure` for the follower: `[sim] control_rate_hz`, `[sim] hold_ticks` (default 20), and
    `[follower]`, whose keys are the field names of `FollowerParams` (section 2)."""
    table = sc["follower"]
    names = [n for n, _ in FollowerParams.layout()]
    missing = [n for n in names if n not in table]
    extra = [k for k in table if k not in names]
    if missing or extra:
        raise SessionError(f"[follower] keys do not match FollowerParams: missing {missing}, unknown {extra}")
    params = FollowerParams(**{n: float(table[n]) for n in names})
    sim = sc.get("sim", {})
    return Configure(float(sim["control_rate_hz"]), int(sim.get("hold_ticks", DEFAULT_HOLD_TICKS)), params)


@dataclass
class SessionResult:
    identity: object
    configure_reply: CommandReply
    commands: list = field(default_factory=list)  # CommandReply per tick
    sensor_seqs: list = field(default_factory=list)  # the Sensors frame's seq per tick
    trace: list = field(default_factory=list)
    sent: bytes = b""
    received: bytes = b""
    skipped_rejections: list = field(default_factory=list)
    stray: bytes = b""
    wall_s: float = 0.0

    @property
    def ticks(self) -> int:
        return len(self.commands)


def run_follower(sock: socket.socket, scenario: dict, ticks: int, schema_dir: Path | None = None) -> SessionResult:
    link = Link(sock, MOBILE_FOLLOWER)
    start = time.monotonic()
    # Hello: which image is this?
    seq, reply = link.request(Hello())
    if not isinstance(reply, IdentityReply):
        raise SessionError(f"Hello answered with {reply.debug()}")
    ident = reply.identity
    want_schema = schema_hash("mobile", "follower", schema_dir)
    got = (ident.protocol, ident.role.name, ident.task.name, ident.schema, ident.max_payload)
    want = (PROTOCOL_VERSION, "Follower", "Mobile", want_schema, MAX_PAYLOAD)
    if got != want:
        raise SessionError(f"wrong image: expected {want}, the image answered Hello with {reply.debug()}")
    # Configure: answered at once, mode Ready (or Refused, raised as ConfigureRefused).
    cfg = follower_configure(scenario)
    cseq, creply = link.configure(cfg)
    result = SessionResult(ident, creply)
    plant = PlantA.from_scenario(scenario)
    dt = 1.0 / cfg.control_rate_hz
    for k in range(ticks):
        s = plant.sensors()
        frame = FollowerSensors(**{n: f32(v) for n, v in s.items()})
        sseq, sdata = link.frame(Sensors(frame))
        tseq, tdata = link.frame(Tick())
        link.write(sdata + b"\x00" + tdata)
        reply = link.answer(tseq)
        if not isinstance(reply, CommandReply):
            raise SessionError(f"tick {k}: Tick {tseq} answered with {reply.debug()}")
        result.commands.append(reply)
        result.sensor_seqs.append(sseq)
        u, r = reply.command.u_mps, reply.command.r_radps
        if not (math.isfinite(u) and math.isfinite(r)):
            raise SessionError(f"tick {k}: non-finite command {reply.debug()}")
        if not math.isfinite(reply.status.funnel_margin):  # section 3: "Always finite"
            raise SessionError(f"tick {k}: non-finite funnel_margin {reply.debug()}")
        g = plant.geometry()
        result.trace.append({"t": plant.t, **s, "L": g["L"], "phi_l": g["phi_l"], "phi_f": g["phi_f"],
                             "u_f": u, "r_f": r, "mode": reply.status.mode.name, "flags": reply.status.flags,
                             "margin": reply.status.funnel_margin})
        plant.step(dt, u, r)
    result.stray = link.drain()
    result.sent = bytes(link.sent)
    result.received = bytes(link.received)
    result.skipped_rejections = link.skipped_rejections
    result.wall_s = time.monotonic() - start
    return result


def run_in_qemu(image: Path = DEFAULT_IMAGE, scenario_path: Path = DEFAULT_SCENARIO, ticks: int = 5000,
                qemu: str = "qemu-system-arm", timeout: float = DEFAULT_TIMEOUT_S,
                log: Path | None = None) -> SessionResult:
    scenario = tomllib.loads(Path(scenario_path).read_text())
    with Qemu(Path(image), qemu, timeout, log) as q:
        try:
            return run_follower(q.sock, scenario, ticks)
        except ConfigureRefused:
            raise  # the robot's own reason, whole: QEMU is fine
        except (SessionError, OSError) as e:
            raise SessionError(f"{e}; QEMU: {q.why() or 'no stderr'}") from e


def run_on_port(port: str, baud: int | None = None, scenario_path: Path = DEFAULT_SCENARIO, ticks: int = 5000,
                timeout: float = DEFAULT_TIMEOUT_S) -> SessionResult:
    """The same session against a board on a serial port (`serial_port.SerialStream`, pyserial):
    the NUCLEO follower image, or a lockstep image in QEMU with its UART on a pty. Errors name the port."""
    from .serial_port import DEFAULT_BAUD, SerialStream

    scenario = tomllib.loads(Path(scenario_path).read_text())
    try:
        stream = SerialStream(port, baud or DEFAULT_BAUD, timeout)
    except OSError as e:
        raise SessionError(str(e)) from e
    with stream as s:
        try:
            return run_follower(s, scenario, ticks)
        except ConfigureRefused:
            raise
        except SessionError as e:
            raise SessionError(f"{port}: {e}") from e
        except OSError as e:
            raise SessionError(str(e)) from e


def funnel_kept(result: SessionResult) -> list[str]:
    """What breaks the sanity claim: every tick Running, no FUNNEL_EXIT flag after the first tick, and
    no OVERRUN (a lockstep image's period is the host's Tick: it cannot fall behind it)."""
    bad = []
    for k, c in enumerate(result.commands):
        if c.status.mode != Mode.Running:
            bad.append(f"tick {k}: mode {c.status.mode.name}")
        if k > 0 and c.status.flags & (FUNNEL_EXIT_FORCE | FUNNEL_EXIT_TORQUE):
            bad.append(f"tick {k}: flags {c.status.flags:#06x}")
        if c.status.flags & OVERRUN:
            bad.append(f"tick {k}: OVERRUN, flags {c.status.flags:#06x}")
    return bad


def write_outputs(result: SessionResult, out: Path) -> None:
    out.mkdir(parents=True, exist_ok=True)
    (out / "sent.bin").write_bytes(result.sent)
    (out / "replies.bin").write_bytes(result.received)
    if result.trace:
        keys = list(result.trace[0])
        with open(out / "trace.csv", "w") as f:
            f.write(",".join(keys) + "\n")
            for row in result.trace:
                f.write(",".join(str(row[k]) for k in keys) + "\n")


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="python3 -m tacit_client.session", description=__doc__.split("\n\n")[0])
    ap.add_argument("--image", type=Path, default=DEFAULT_IMAGE)
    ap.add_argument("--scenario", type=Path, default=DEFAULT_SCENARIO)
    ap.add_argument("--ticks", type=int, default=5000)
    ap.add_argument("--qemu", default="qemu-system-arm")
    ap.add_argument("--out", type=Path, default=Path("out/python-session"))
    ap.add_argument("--log", type=Path, help="the firmware's semihosting log")
    ap.add_argument("--port", help="a board's serial port (pyserial) instead of QEMU: /dev/ttyACM0, or a QEMU pty")
    ap.add_argument("--baud", type=int, help="with --port: its baud rate (default 921600, the NUCLEO image's)")
    a = ap.parse_args(argv)
    try:
        if a.port:
            r = run_on_port(a.port, a.baud, a.scenario, a.ticks)
        else:
            r = run_in_qemu(a.image, a.scenario, a.ticks, a.qemu, log=a.log)
    except ConfigureRefused as e:
        print(f"error: the robot refused the configuration: {e}", file=sys.stderr)
        return 1
    except SessionError as e:
        print(f"error: {e}", file=sys.stderr)
        return 1
    write_outputs(r, a.out)
    bad = funnel_kept(r)
    print(f"{r.ticks} ticks in {r.wall_s:.2f} s; identity {r.identity.debug()}")
    print(f"sent {len(r.sent)} bytes, received {len(r.received)} bytes -> {a.out}/sent.bin, replies.bin, trace.csv")
    last = r.trace[-1] if r.trace else {}
    if last:
        print(f"final: F = {last['force_n']:.3f} N, T = {last['torque_nm']:.3f} N·m, margin {last['margin']:.3f}")
    print("funnel kept" if not bad else f"funnel NOT kept: {bad[:5]} ({len(bad)} ticks)")
    return 0 if not bad else 2


if __name__ == "__main__":
    sys.exit(main())
