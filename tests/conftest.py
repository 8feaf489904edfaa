"""Fixtures that start the real processes (AX-12 simulator + emulated controller, native or the
STM32 ELF under QEMU), and a private X server for the window tests, and always stop them."""

from __future__ import annotations

from collections.abc import Iterator
from typing import Any

import pytest
from xwindow import xvfb

from brace_tools.ax12sim.control_client import SimControl
from brace_tools.emu import Emulator, qemu_available
from brace_tools.link.client import ControllerClient

VARIANTS = ["native", "qemu"]


def start_emulator(variant: str, **kwargs: Any) -> Emulator:
    if variant == "qemu" and not qemu_available():
        pytest.skip("qemu-system-arm is not installed (make setup installs it)")
    return Emulator(variant, **kwargs).start()


@pytest.fixture(params=VARIANTS)
def variant(request: pytest.FixtureRequest) -> str:
    return request.param


@pytest.fixture
def emulator(variant: str) -> Iterator[Emulator]:
    emu = start_emulator(variant)
    try:
        yield emu
    finally:
        emu.stop()


@pytest.fixture
def native() -> Iterator[Emulator]:
    """The native emulated controller alone (tests that run one variant)."""
    emu = start_emulator("native")
    try:
        yield emu
    finally:
        emu.stop()


@pytest.fixture
def client(emulator: Emulator) -> Iterator[ControllerClient]:
    with ControllerClient.open(emulator.link_path) as c:
        c.hello()
        yield c


@pytest.fixture
def sim(emulator: Emulator) -> Iterator[SimControl]:
    ctl = SimControl(emulator.control_path)
    try:
        yield ctl
    finally:
        ctl.close()


@pytest.fixture(scope="session")
def display() -> Iterator[str]:
    """A private X server (Xvfb) shared by the window tests; its display name."""
    yield from xvfb()
