"""The emulated controller: the AX-12 bus simulator wired to the firmware, native or under QEMU."""

from .launcher import EMULATED_WATCHDOG_MS, Emulator, EmulatorError, qemu_available

__all__ = ["EMULATED_WATCHDOG_MS", "Emulator", "EmulatorError", "qemu_available"]
