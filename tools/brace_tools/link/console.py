"""brace-link: the link console. A user's first tool at the bench, and the integration tests' hands.

brace-link --port PATH hello | status [--watch] | torque on|off | move J1 .. Jn [--time T]
           | traj FILE | stop | estop | clear
"""

from __future__ import annotations

import argparse
import json
import logging
import math
import sys
from pathlib import Path

from brace import command_t, controller_status_t

from .client import (
    DEFAULT_TOLERANCE_RAD,
    POSITION_UNIT_RAD,
    STATE_NAMES,
    ControllerClient,
    RequestRefused,
    default_timeout_for,
    fault_names,
    servo_error_names,
)
from .frame import MAX_PAYLOAD
from .session import FRAGMENT_HOST, FRAGMENT_MIN, LinkError


def _fragment(text: str) -> int:
    """argparse type: a fragment size in FRAGMENT_MIN..MAX_PAYLOAD."""
    try:
        v = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not an integer") from None
    if not FRAGMENT_MIN <= v <= MAX_PAYLOAD:
        raise argparse.ArgumentTypeError(f"{v} is not in {FRAGMENT_MIN}..{MAX_PAYLOAD}")
    return v


log = logging.getLogger("brace-link")


def error(what: str) -> int:
    print(f"brace: error: {what}", file=sys.stderr)
    return 1


def parse_args(argv: list[str] | None) -> argparse.Namespace:
    p = argparse.ArgumentParser(
        prog="brace-link",
        description="Talk to the brace arm controller over its serial link (a USB-serial device, or the "
        "LINK= path that brace-emu prints). Joint values are radians; with the default joint "
        "configuration 0 rad is the servo centre (position 512). Every invocation starts a new "
        "link session, which stops whatever the controller was doing.",
    )
    p.add_argument("--port", required=True, help="serial device or pty of the controller's link")
    p.add_argument(
        "--timeout", type=float, default=None, help="seconds to wait for a move (default: generous)"
    )
    p.add_argument(
        "--fragment",
        type=_fragment,
        default=FRAGMENT_HOST,
        metavar="N",
        help=f"payload bytes per link frame this host sends, {FRAGMENT_MIN}..{MAX_PAYLOAD} "
        f"(default {FRAGMENT_HOST}; protocol/LINK.md 'Fragments')",
    )
    p.add_argument("-v", "--verbose", action="store_true")
    sub = p.add_subparsers(dest="cmd", required=True, metavar="command")
    sub.add_parser("hello", help="handshake and print the controller's versions and servos")
    st = sub.add_parser("status", help="print one controller status (or keep printing with --watch)")
    st.add_argument("--watch", action="store_true", help="print every status until interrupted")
    st.add_argument("--json", action="store_true", help="one JSON object per status")
    tq = sub.add_parser("torque", help="switch servo torque on or off")
    tq.add_argument("state", choices=["on", "off"])
    mv = sub.add_parser("move", help="move to joint positions (rad) and wait until there")
    mv.add_argument("joints", nargs="+", type=float, metavar="J")
    mv.add_argument("--time", type=float, default=0.0, help="take at least this many seconds")
    mv.add_argument(
        "--tolerance",
        type=float,
        default=DEFAULT_TOLERANCE_RAD,
        help=f"rad; done when every joint is this close (default {DEFAULT_TOLERANCE_RAD:.4f} = 2 units)",
    )
    tr = sub.add_parser("traj", help="run a waypoint file and wait until the last waypoint is reached")
    tr.add_argument(
        "file",
        type=Path,
        help='JSON: {"version": 1, "waypoints": [{"q": [rad, ..], "time": s (optional), '
        '"vmax"/"amax"/"jmax": [..] (optional)}, ..]}',
    )
    tr.add_argument("--tolerance", type=float, default=DEFAULT_TOLERANCE_RAD)
    sub.add_parser("stop", help="decelerate to a stop within the limits and drop queued segments")
    sub.add_parser("estop", help="emergency stop (hold position or torque off, as configured)")
    sub.add_parser("clear", help="clear faults (restores the torque limit after an alarm shutdown)")
    return p.parse_args(argv)


def print_status(st: controller_status_t, as_json: bool) -> None:
    n = st.num_joints
    if as_json:
        print(
            json.dumps(
                {
                    "utime": st.utime,
                    "state": STATE_NAMES.get(st.state, st.state),
                    "faults": fault_names(st.faults),
                    "fault_joint": st.fault_joint,
                    "torque_on": bool(st.torque_on),
                    "position": [round(x, 5) for x in st.position[:n]],
                    "velocity": [round(x, 4) for x in st.velocity[:n]],
                    "load": [round(x, 3) for x in st.load[:n]],
                    "temperature": list(st.temperature[:n]),
                    "voltage": [v / 10 for v in st.voltage[:n]],
                    "error_bits": list(st.error_bits[:n]),
                    "servo_ok": list(st.servo_ok[:n]),
                    "queue_depth": st.queue_depth,
                    "segments_done": st.segments_done,
                    "ticks": st.ticks,
                    "tick_overruns": st.tick_overruns,
                    "bus_timeouts": st.bus_timeouts,
                    "retransmits": st.retransmits,
                    "rx_crc_errors": st.rx_crc_errors,
                }
            ),
            flush=True,
        )
        return
    print(
        f"state {STATE_NAMES.get(st.state, st.state)}, torque {'on' if st.torque_on else 'off'}, "
        f"faults {fault_names(st.faults)}"
        + (f" (joint {st.fault_joint}: {servo_error_names(st.fault_error_bits)})" if st.faults else "")
        + f", queue {st.queue_depth}/{st.queue_capacity}, segments done {st.segments_done}"
    )
    print("joint  position/rad  velocity/rad/s  load   temp/C  volt/V  servo")
    for i in range(n):
        print(
            f"{i:5d}  {st.position[i]:12.4f}  {st.velocity[i]:14.3f}  {st.load[i]:5.2f}  "
            f"{st.temperature[i]:6d}  {st.voltage[i] / 10:6.1f}  "
            f"{'ok' if st.servo_ok[i] else 'MISSING'} {servo_error_names(st.error_bits[i]) if st.error_bits[i] else ''}"
        )
    print(
        f"ticks {st.ticks} (overruns {st.tick_overruns}), bus timeouts {st.bus_timeouts}, "
        f"link retransmits {st.retransmits}, crc errors {st.rx_crc_errors}",
        flush=True,
    )


def load_waypoints(path: Path, client: ControllerClient, n: int) -> list:
    try:
        doc = json.loads(path.read_text())
    except OSError as e:
        raise ValueError(f"cannot read {path} ({e.strerror})") from e
    except json.JSONDecodeError as e:
        raise ValueError(f"{path} is not JSON ({e})") from e
    if not isinstance(doc, dict) or doc.get("version") != 1 or not isinstance(doc.get("waypoints"), list):
        raise ValueError(
            f'{path} is not a version-1 waypoint file (needs {{"version": 1, "waypoints": [..]}})'
        )
    segments = []
    for k, wp in enumerate(doc["waypoints"]):
        q = wp.get("q") if isinstance(wp, dict) else None
        if (
            not isinstance(q, list)
            or len(q) != n
            or not all(isinstance(x, (int, float)) and math.isfinite(x) for x in q)
        ):
            raise ValueError(f'{path}: waypoint {k} needs "q": {n} finite numbers (radians)')
        seg = client.segment(q, float(wp.get("time", 0.0)), wp.get("vmax"), wp.get("amax"), wp.get("jmax"))
        seg.segment_id = client.next_segment_id + k
        segments.append(seg)
    if not segments:
        raise ValueError(f"{path} has no waypoints")
    return segments


def run(args: argparse.Namespace) -> int:
    with ControllerClient.open(args.port, fragment=args.fragment) as c:
        hello = c.hello()
        n = hello.num_joints
        if args.cmd == "hello":
            fw = hello.firmware_version
            print(
                f"controller firmware {fw >> 16}.{(fw >> 8) & 0xFF}.{fw & 0xFF}, link protocol "
                f"{hello.protocol_version}, boot id {hello.boot_id & 0xFFFFFFFF:08x}, control {hello.control_hz} Hz, "
                f"queue {hello.queue_capacity}"
            )
            for i in range(n):
                print(
                    f"joint {i}: servo {hello.servo_id[i]} {'found' if hello.servo_found[i] else 'NOT FOUND'}"
                )
            return 0 if all(hello.servo_found[:n]) else 1
        if args.cmd == "status":
            if not args.watch:
                print_status(c.read_status(), args.json)  # reliable: works on a bad line too
                return 0
            while True:
                print_status(c.wait_status(2.0), args.json)
        if args.cmd == "torque":
            c.command(command_t.TORQUE_ON if args.state == "on" else command_t.TORQUE_OFF)
            return 0
        if args.cmd in ("stop", "estop", "clear"):
            op = {"stop": command_t.STOP, "estop": command_t.ESTOP, "clear": command_t.CLEAR_FAULTS}[args.cmd]
            c.command(op)
            st = c.read_status()
            print(f"state {STATE_NAMES.get(st.state, st.state)}, faults {fault_names(st.faults)}")
            return 0
        if args.cmd == "move":
            if len(args.joints) != n:
                print(
                    f"brace: error: move needs {n} joint values (the controller has {n} joints), got "
                    f"{len(args.joints)}; give one value in radians per joint",
                    file=sys.stderr,
                )
                return 2
            segments = [c.segment(args.joints, args.time)]
        else:
            segments = load_waypoints(args.file, c, n)
        c.command(command_t.TORQUE_ON)
        timeout = args.timeout or default_timeout_for(segments)
        result = c.run_segments(segments, timeout, args.tolerance)
        if not result.ok:
            return error(f"move failed ({result.reason}); see brace-link status, then brace-link clear")
        print(
            f"done in {result.elapsed_s:.2f} s, max joint error {result.max_error_rad:.4f} rad "
            f"({result.max_error_rad / POSITION_UNIT_RAD:.1f} units)"
        )
        return 0


def main(argv: list[str] | None = None) -> int:
    args = parse_args(argv)
    logging.basicConfig(
        level=logging.DEBUG if args.verbose else logging.WARNING, format="brace-link: %(message)s"
    )
    try:
        return run(args)
    except KeyboardInterrupt:
        return 130
    except RequestRefused as e:
        return error(f"{e}; check the values against the joint limits (brace-link status)")
    except ValueError as e:
        print(f"brace: error: {e}", file=sys.stderr)
        return 2
    except LinkError as e:
        return error(str(e))


if __name__ == "__main__":
    sys.exit(main())
