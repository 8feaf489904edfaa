"""Where things live in the repository, found from this file (tools/ is installed editable)."""

from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
FIRMWARE = ROOT / "firmware"
FIRMWARE_HOST_BUILD = FIRMWARE / "build" / "host"
FIRMWARE_ELF = FIRMWARE / "build" / "stm32f405" / "brace-fw.elf"
HOST_BUILD = ROOT / "host" / "build"
PROTOCOL = ROOT / "protocol"
VECTORS = PROTOCOL / "vectors"
AX12_TABLE_HEADER = FIRMWARE / "core" / "ax12_table.h"
DATA = ROOT / "data"
