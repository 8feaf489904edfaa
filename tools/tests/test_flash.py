"""brace-flash: the exact commands per flasher, --dry-run, installing a missing tool, clear errors.
Real tools are replaced by recording scripts on PATH, so nothing touches hardware or apt."""

from __future__ import annotations

import os
import shlex
import stat
import subprocess
import sys
from pathlib import Path

import pytest

PY = sys.executable


def fake_tool(bindir: Path, name: str, rc: int = 0) -> Path:
    """An executable that appends its argv (one shell-quoted line) to <bindir>/<name>.calls."""
    path = bindir / name
    path.write_text(f'#!/bin/sh\nprintf "%s\\n" "$*" >> "{bindir}/{name}.calls"\nexit {rc}\n')
    path.chmod(path.stat().st_mode | stat.S_IXUSR)
    return path


def calls(bindir: Path, name: str) -> list[str]:
    f = bindir / f"{name}.calls"
    return f.read_text().splitlines() if f.exists() else []


@pytest.fixture()
def firmware(tmp_path: Path) -> Path:
    elf = tmp_path / "fw dir" / "brace-fw.elf"
    elf.parent.mkdir()
    elf.write_bytes(b"\x7fELF fake")
    binary = elf.with_suffix(".bin")
    binary.write_bytes(b"\x00" * 16)
    return elf


def run_flash(args: list[str], path_dirs: list[Path]) -> subprocess.CompletedProcess[str]:
    env = dict(os.environ)
    # Only our fake tools are found: a real openocd, apt-get or sudo is never run.
    env["PATH"] = os.pathsep.join(map(str, path_dirs))
    return subprocess.run(
        [PY, "-m", "brace_tools.flash", *args], env=env, capture_output=True, text=True, timeout=60
    )


def test_default_flasher_is_openocd_with_stlink_program_verify_reset(tmp_path: Path, firmware: Path) -> None:
    bindir = tmp_path / "bin"
    bindir.mkdir()
    fake_tool(bindir, "openocd")
    r = run_flash([str(firmware)], [bindir])
    assert r.returncode == 0, r.stderr
    expected = [
        "openocd",
        "-f",
        "interface/stlink.cfg",
        "-f",
        "target/stm32f4x.cfg",
        "-c",
        f"program {{{firmware}}} verify reset exit",
    ]
    assert r.stdout.strip() == "+ " + shlex.join(expected)
    assert calls(bindir, "openocd") == [" ".join(expected[1:])]


def test_stlink_flasher_writes_the_bin_at_flash_base(tmp_path: Path, firmware: Path) -> None:
    bindir = tmp_path / "bin"
    bindir.mkdir()
    fake_tool(bindir, "st-flash")
    r = run_flash(["--flasher", "stlink", str(firmware)], [bindir])
    assert r.returncode == 0, r.stderr
    assert calls(bindir, "st-flash") == [f"--reset write {firmware.with_suffix('.bin')} 0x08000000"]


def test_dfu_flasher_targets_st_bootloader_and_leaves(tmp_path: Path, firmware: Path) -> None:
    bindir = tmp_path / "bin"
    bindir.mkdir()
    fake_tool(bindir, "dfu-util")
    r = run_flash(["--flasher", "dfu", str(firmware)], [bindir])
    assert r.returncode == 0, r.stderr
    assert calls(bindir, "dfu-util") == [
        f"-d 0483:df11 -a 0 -s 0x08000000:leave -D {firmware.with_suffix('.bin')}"
    ]


def test_dry_run_prints_install_and_flash_commands_and_runs_nothing(tmp_path: Path, firmware: Path) -> None:
    bindir = tmp_path / "bin"
    bindir.mkdir()
    fake_tool(bindir, "apt-get")
    fake_tool(bindir, "sudo")
    r = run_flash(["--dry-run", "--flasher", "stlink", str(firmware)], [bindir])
    assert r.returncode == 0, r.stderr
    lines = r.stdout.strip().splitlines()
    assert lines[0].endswith("apt-get install -y --no-install-recommends stlink-tools")
    assert lines[1] == "+ " + shlex.join(
        ["st-flash", "--reset", "write", str(firmware.with_suffix(".bin")), "0x08000000"]
    )
    assert calls(bindir, "apt-get") == [] and calls(bindir, "sudo") == []


def test_missing_tool_is_installed_with_apt_get_then_used(tmp_path: Path, firmware: Path) -> None:
    bindir = tmp_path / "bin"
    bindir.mkdir()
    # apt-get "installs" dfu-util by copying a recording fake into place; sudo runs its arguments.
    stash = tmp_path / "stash"
    stash.mkdir()
    fake_tool(stash, "dfu-util")
    apt = bindir / "apt-get"
    apt.write_text(
        "#!/bin/sh\n"
        f'printf "%s\\n" "$*" >> "{bindir}/apt-get.calls"\n'
        f'/bin/cp "{stash}/dfu-util" "{bindir}/dfu-util"\n'
    )
    apt.chmod(0o755)
    sudo = bindir / "sudo"
    sudo.write_text('#!/bin/sh\nexec "$@"\n')
    sudo.chmod(0o755)
    r = run_flash(["--flasher", "dfu", str(firmware)], [bindir])
    assert r.returncode == 0, r.stderr
    assert calls(bindir, "apt-get") == ["install -y --no-install-recommends dfu-util"]
    assert len(calls(stash, "dfu-util")) == 1


def test_missing_firmware_is_a_runtime_error_naming_the_fix(tmp_path: Path) -> None:
    r = run_flash([str(tmp_path / "nope.elf")], [tmp_path])
    assert r.returncode == 1
    assert r.stderr.startswith("brace: error: ")
    assert "not built" in r.stderr and "make firmware" in r.stderr


def test_missing_bin_for_stlink_says_how_to_build_it(tmp_path: Path, firmware: Path) -> None:
    firmware.with_suffix(".bin").unlink()
    bindir = tmp_path / "bin"
    bindir.mkdir()
    fake_tool(bindir, "st-flash")
    r = run_flash(["--flasher", "stlink", str(firmware)], [bindir])
    assert r.returncode == 1
    assert "brace-fw.bin not found" in r.stderr and "make -C firmware stm32" in r.stderr
    assert calls(bindir, "st-flash") == []


def test_failing_flasher_reports_status_and_what_to_check(tmp_path: Path, firmware: Path) -> None:
    bindir = tmp_path / "bin"
    bindir.mkdir()
    fake_tool(bindir, "openocd", rc=1)
    r = run_flash([str(firmware)], [bindir])
    assert r.returncode == 1
    assert "brace: error: openocd failed (exit status 1); check the ST-Link" in r.stderr


def test_no_install_fails_when_the_tool_is_missing(tmp_path: Path, firmware: Path) -> None:
    r = run_flash(["--no-install", str(firmware)], [tmp_path])
    assert r.returncode == 1
    assert "openocd is not installed" in r.stderr and "apt-get install" in r.stderr


def test_unknown_flasher_is_a_usage_error(tmp_path: Path, firmware: Path) -> None:
    r = run_flash(["--flasher", "jlink", str(firmware)], [tmp_path])
    assert r.returncode == 2
    assert "invalid choice" in r.stderr
