"""brace-emu: start the AX-12 bus simulator and an emulated controller; print LINK=<path>."""

from __future__ import annotations

import argparse
import logging
import signal
import sys
import threading

from .launcher import Emulator, EmulatorError, qemu_available


def parse_args(argv: list[str] | None) -> argparse.Namespace:
    p = argparse.ArgumentParser(
        prog="brace-emu",
        description="Run the brace arm controller without hardware: the AX-12 bus simulator plus the "
        "firmware, either native (brace-fw-emu) or the real STM32 ELF under QEMU "
        "(netduinoplus2). Prints LINK=<path> (open it with brace-link or braced), "
        "BUS=<path> and CONTROL=<simulator control socket>, then runs until interrupted.",
    )
    mode = p.add_mutually_exclusive_group()
    mode.add_argument(
        "--native",
        dest="mode",
        action="store_const",
        const="native",
        help="run firmware/build/host/brace-fw-emu",
    )
    mode.add_argument(
        "--qemu",
        dest="mode",
        action="store_const",
        const="qemu",
        help="run firmware/build/stm32f405/brace-fw.elf under qemu-system-arm "
        "(the default where qemu-system-arm is installed)",
    )
    p.add_argument("--ids", default="1,2,3,4,5", help="servo IDs to simulate (default 1,2,3,4,5)")
    p.add_argument(
        "--sim-arg",
        action="append",
        default=[],
        metavar="ARG",
        help="extra argument for brace-ax12sim (repeatable), e.g. --sim-arg=--wire-timing",
    )
    p.add_argument(
        "--fw-arg",
        action="append",
        default=[],
        metavar="ARG",
        help="extra argument for brace-fw-emu (native only, repeatable)",
    )
    p.add_argument("--icount", action="store_true", help="QEMU: -icount shift=0 (1 ns per instruction)")
    p.add_argument("--log-dir", help="where the children's logs go (default: a temporary folder)")
    p.add_argument("-v", "--verbose", action="store_true")
    args = p.parse_args(argv)
    if args.mode is None:
        args.mode = "auto"
    try:
        args.ids = [int(x) for x in args.ids.split(",") if x]
    except ValueError:
        p.error(f"--ids must be comma-separated integers, not {args.ids!r}")
    if not args.ids or any(not 0 <= i <= 253 for i in args.ids):
        p.error("--ids must name servos 0..253")
    return args


def main(argv: list[str] | None = None) -> int:
    args = parse_args(argv)
    logging.basicConfig(
        level=logging.DEBUG if args.verbose else logging.WARNING, format="brace-emu: %(message)s"
    )
    if args.mode == "qemu" and not qemu_available():
        print(
            "brace: error: --qemu asked for but qemu-system-arm is not installed; run make setup or use --native",
            file=sys.stderr,
        )
        return 1
    done = threading.Event()
    for sig in (signal.SIGINT, signal.SIGTERM, signal.SIGHUP):
        signal.signal(sig, lambda *_: done.set())
    try:
        with Emulator(args.mode, args.ids, args.sim_arg, args.fw_arg, args.log_dir, args.icount) as emu:
            print(f"LINK={emu.link_path}")
            print(f"BUS={emu.bus_path}")
            print(f"CONTROL={emu.control_path}")
            print(f"MODE={emu.mode}", flush=True)
            while not done.wait(0.5):
                if not emu.alive():
                    print(
                        "brace: error: a child of the emulator exited (see --log-dir logs); stopping",
                        file=sys.stderr,
                    )
                    return 1
    except EmulatorError as e:
        print(f"brace: error: {e}", file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
