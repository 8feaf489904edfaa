"""brace-flash: write the STM32F405 firmware to the board.

Three flashers (README "Hardware: board, wiring and flashing"):
  openocd  (default) ST-Link over SWD:  openocd -f interface/stlink.cfg -f target/stm32f4x.cfg
           -c "program <elf> verify reset exit"
  stlink   st-flash (stlink-tools):     st-flash --reset write <bin> 0x08000000
  dfu      the chip's USB DFU bootloader (BOOT0 high, then reset):
           dfu-util -d 0483:df11 -a 0 -s 0x08000000:leave -D <bin>

The exact command is printed before it runs; --dry-run only prints it (and the install command when
the tool is missing). A missing tool is installed with apt-get (through sudo when not root).
Exit status: 0 flashed, 1 runtime error, 2 usage error.
"""

from __future__ import annotations

import argparse
import logging
import os
import shlex
import shutil
import subprocess
import sys
from dataclasses import dataclass
from pathlib import Path

from . import paths

log = logging.getLogger("brace-flash")

FLASH_BASE = 0x08000000
STM32_DFU_USB_ID = "0483:df11"  # ST's system-memory DFU bootloader


@dataclass(frozen=True)
class Flasher:
    tool: str  # executable
    package: str  # Debian package that provides it
    image: str  # "elf" or "bin": what the tool is given
    hint: str  # what to check when it fails


FLASHERS: dict[str, Flasher] = {
    "openocd": Flasher(
        "openocd",
        "openocd",
        "elf",
        "check the ST-Link USB cable, the board's power and the SWD wiring (SWDIO, SWCLK, GND, NRST)",
    ),
    "stlink": Flasher(
        "st-flash",
        "stlink-tools",
        "bin",
        "check the ST-Link USB cable, the board's power and the SWD wiring; "
        "`st-info --probe` lists what it sees",
    ),
    "dfu": Flasher(
        "dfu-util",
        "dfu-util",
        "bin",
        "put the chip in its DFU bootloader (BOOT0 high, press reset) and check the USB "
        "cable; `dfu-util -l` lists DFU devices",
    ),
}


class FlashError(Exception):
    """A runtime failure, already phrased as `<what> (<why>); <what to do>`."""


def parse_args(argv: list[str] | None) -> argparse.Namespace:
    p = argparse.ArgumentParser(
        prog="brace-flash",
        description="Flash the brace STM32F405 firmware (openocd + ST-Link by default, st-flash, or "
        "dfu-util). Prints the exact command it runs; installs the tool with apt-get "
        "when it is missing.",
    )
    p.add_argument(
        "elf",
        nargs="?",
        type=Path,
        default=paths.FIRMWARE_ELF,
        help=f"firmware ELF (default {paths.FIRMWARE_ELF.relative_to(paths.ROOT)}); "
        "st-flash and dfu-util take the .bin next to it",
    )
    p.add_argument(
        "--flasher",
        choices=sorted(FLASHERS),
        default="openocd",
        help="openocd (ST-Link over SWD, default), stlink (st-flash) or dfu (USB DFU bootloader)",
    )
    p.add_argument("--dry-run", action="store_true", help="only print the command(s), run nothing")
    p.add_argument(
        "--interface",
        default="interface/stlink.cfg",
        help="openocd interface script (default interface/stlink.cfg)",
    )
    p.add_argument(
        "--target", default="target/stm32f4x.cfg", help="openocd target script (default target/stm32f4x.cfg)"
    )
    p.add_argument("--no-install", action="store_true", help="fail instead of installing a missing tool")
    p.add_argument("-v", "--verbose", action="store_true", help="log what is checked")
    return p.parse_args(argv)


def image_for(flasher: Flasher, elf: Path) -> Path:
    """The file the tool is given: the ELF itself, or the raw .bin the firmware build writes
    next to it (flash image from 0x08000000)."""
    if not elf.is_file():
        raise FlashError(
            f"{elf} not found (the firmware is not built); run make firmware (or pass the ELF to flash)"
        )
    if flasher.image == "elf":
        return elf
    binary = elf.with_suffix(".bin")
    if not binary.is_file():
        raise FlashError(
            f"{binary} not found ({flasher.tool} needs the raw image next to the ELF); "
            "run make -C firmware stm32"
        )
    if binary.stat().st_mtime < elf.stat().st_mtime:
        raise FlashError(
            f"{binary} is older than {elf.name} (a stale image would be flashed); run make -C firmware stm32"
        )
    return binary


def flash_command(name: str, image: Path, interface: str, target: str) -> list[str]:
    if name == "openocd":
        # openocd's Tcl parser takes the path inside braces, so spaces survive.
        return ["openocd", "-f", interface, "-f", target, "-c", f"program {{{image}}} verify reset exit"]
    if name == "stlink":
        return ["st-flash", "--reset", "write", str(image), f"0x{FLASH_BASE:08x}"]
    if name == "dfu":
        return [
            "dfu-util",
            "-d",
            STM32_DFU_USB_ID,
            "-a",
            "0",
            "-s",
            f"0x{FLASH_BASE:08x}:leave",
            "-D",
            str(image),
        ]
    raise ValueError(name)


def install_command(package: str) -> list[str]:
    prefix = [] if os.geteuid() == 0 else ["sudo"]
    return [*prefix, "apt-get", "install", "-y", "--no-install-recommends", package]


def show(cmd: list[str]) -> None:
    print("+ " + shlex.join(cmd), flush=True)


def run(cmd: list[str], what: str, hint: str) -> None:
    show(cmd)
    try:
        rc = subprocess.run(cmd, check=False).returncode
    except OSError as e:
        raise FlashError(f"{what} could not start ({e.strerror}); {hint}") from e
    if rc != 0:
        raise FlashError(f"{what} failed (exit status {rc}); {hint}")


def ensure_tool(flasher: Flasher, dry_run: bool, no_install: bool) -> None:
    if shutil.which(flasher.tool) is not None:
        log.debug("%s found at %s", flasher.tool, shutil.which(flasher.tool))
        return
    cmd = install_command(flasher.package)
    if no_install:
        raise FlashError(
            f"{flasher.tool} is not installed (--no-install given); install it: {shlex.join(cmd)}"
        )
    if dry_run:
        show(cmd)
        return
    if shutil.which("apt-get") is None:
        raise FlashError(
            f"{flasher.tool} is not installed (and there is no apt-get to install "
            f"{flasher.package}); install {flasher.package} with your package manager"
        )
    if cmd[0] == "sudo" and shutil.which("sudo") is None:
        raise FlashError(
            f"{flasher.tool} is not installed (installing {flasher.package} needs root "
            "and there is no sudo); run as root: " + shlex.join(cmd[1:])
        )
    run(cmd, f"installing {flasher.package}", "install it by hand, then run brace-flash again")
    if shutil.which(flasher.tool) is None:
        raise FlashError(
            f"{flasher.tool} is still not on PATH after installing {flasher.package}; "
            "check the package installed it, then run brace-flash again"
        )


def main(argv: list[str] | None = None) -> int:
    args = parse_args(argv)
    logging.basicConfig(
        level=logging.DEBUG if args.verbose else logging.WARNING, format="brace-flash: %(message)s"
    )
    flasher = FLASHERS[args.flasher]
    try:
        image = image_for(flasher, args.elf.resolve())
        ensure_tool(flasher, args.dry_run, args.no_install)
        cmd = flash_command(args.flasher, image, args.interface, args.target)
        if args.dry_run:
            show(cmd)
            return 0
        run(cmd, flasher.tool, flasher.hint)
    except FlashError as e:
        print(f"brace: error: {e}", file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
