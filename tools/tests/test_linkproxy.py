"""brace-linkproxy: the per-byte faults (rates, seeding, order), the pty proxy end to end, and its CLI."""

from __future__ import annotations

import os
import select
import subprocess
import sys
import time
import tty

import pytest

from brace_tools.linkproxy import ByteFaults, LinkFaults, LinkProxy, ProxyError

DATA = bytes(range(256)) * 400  # 102,400 bytes


def run(faults: LinkFaults, data: bytes = DATA, seed: int = 1) -> tuple[bytes, ByteFaults]:
    bf = ByteFaults(faults, seed)
    bf.feed(data, 0.0)
    bf.flush_held(0.0)
    return bf.take(1e9), bf


def test_no_faults_pass_every_byte_unchanged() -> None:
    out, bf = run(LinkFaults())
    assert out == DATA
    assert bf.counters.bytes_in == bf.counters.bytes_out == len(DATA)


def test_drop_rate_loses_about_that_fraction_and_counts_each() -> None:
    out, bf = run(LinkFaults(drop=0.01))
    assert bf.counters.dropped == len(DATA) - len(out)
    assert 0.008 < bf.counters.dropped / len(DATA) < 0.012


def test_corrupt_changes_the_value_of_exactly_the_counted_bytes() -> None:
    out, bf = run(LinkFaults(corrupt=0.01))
    assert len(out) == len(DATA)
    changed = sum(a != b for a, b in zip(out, DATA))
    assert changed == bf.counters.corrupted
    assert 0.008 < changed / len(DATA) < 0.012


def test_duplicate_repeats_a_byte_in_place() -> None:
    out, bf = run(LinkFaults(duplicate=0.5), data=b"\x01\x02\x03\x04\x05\x06\x07\x08")
    assert len(out) == 8 + bf.counters.duplicated
    assert sorted(set(out)) == list(range(1, 9))
    assert bytes(dict.fromkeys(out)) == b"\x01\x02\x03\x04\x05\x06\x07\x08"  # order kept


def test_reorder_swaps_adjacent_bytes_only() -> None:
    out, bf = run(LinkFaults(reorder=0.05))
    assert sorted(out) == sorted(DATA) and out != DATA
    # every displaced byte moved by exactly one place
    i = moved = 0
    while i < len(DATA):
        if out[i] != DATA[i]:
            assert out[i] == DATA[i + 1] and out[i + 1] == DATA[i]
            moved += 1
            i += 2
        else:
            i += 1
    assert moved == bf.counters.reordered


def test_delay_stalls_the_line_and_keeps_byte_order() -> None:
    bf = ByteFaults(LinkFaults(delay=1.0, delay_ms=20), seed=1)
    bf.feed(b"abc", now_s=10.0)
    assert bf.take(10.0) == b""
    assert bf.take(10.025) == b"a"  # each byte stalls the line another 20 ms
    assert bf.take(10.1) == b"bc"
    assert bf.counters.delayed == 3


def test_same_seed_same_faults_other_seed_other_faults() -> None:
    f = LinkFaults(drop=0.01, corrupt=0.01, duplicate=0.01, reorder=0.01)
    assert run(f, seed=7)[0] == run(f, seed=7)[0]
    assert run(f, seed=7)[0] != run(f, seed=8)[0]


@pytest.mark.parametrize("kwargs", [{"drop": -0.1}, {"corrupt": 1.5}, {"delay_ms": -1}])
def test_rates_outside_their_range_are_refused(kwargs: dict) -> None:
    with pytest.raises(ValueError):
        LinkFaults(**kwargs)


def _pty() -> tuple[int, str]:
    master, slave = os.openpty()
    tty.setraw(slave)
    tty.setraw(master)
    path = os.ttyname(slave)
    os.close(slave)
    return master, path


def _read_exactly(fd: int, n: int, timeout: float = 3.0) -> bytes:
    out = b""
    end = time.monotonic() + timeout
    while len(out) < n and time.monotonic() < end:
        r, _, _ = select.select([fd], [], [], 0.05)
        if r:
            out += os.read(fd, 4096)
    return out


def test_proxy_moves_bytes_both_ways_between_ptys_and_counts_them() -> None:
    ctl_master, ctl_path = _pty()  # plays the controller's link pty
    try:
        with LinkProxy(ctl_path, LinkFaults(), seed=1) as proxy:
            host = os.open(proxy.path, os.O_RDWR | os.O_NOCTTY)
            try:
                os.write(host, b"to controller\x00")
                assert _read_exactly(ctl_master, 14) == b"to controller\x00"
                os.write(ctl_master, b"to host")
                assert _read_exactly(host, 7) == b"to host"
            finally:
                os.close(host)
            c = proxy.counters()
            assert c["to_controller"]["bytes_out"] == 14 and c["to_host"]["bytes_out"] == 7
    finally:
        os.close(ctl_master)


def test_proxy_faults_only_the_chosen_direction() -> None:
    ctl_master, ctl_path = _pty()
    try:
        with LinkProxy(ctl_path, LinkFaults(drop=1.0), seed=1, direction="to-host") as proxy:
            host = os.open(proxy.path, os.O_RDWR | os.O_NOCTTY)
            try:
                os.write(host, b"kept")
                assert _read_exactly(ctl_master, 4) == b"kept"
                os.write(ctl_master, b"lost")
                assert _read_exactly(host, 1, timeout=0.3) == b""
            finally:
                os.close(host)
            assert proxy.counters()["to_host"]["dropped"] == 4
    finally:
        os.close(ctl_master)


def test_proxy_refuses_a_target_that_does_not_exist() -> None:
    with pytest.raises(ProxyError, match="cannot open the controller link"):
        LinkProxy("/nonexistent/pty").start()


def cli(*args: str, timeout: float = 10) -> subprocess.CompletedProcess:
    return subprocess.run(
        [sys.executable, "-m", "brace_tools.linkproxy.cli", *args],
        capture_output=True,
        text=True,
        timeout=timeout,
    )


def test_cli_help_exits_0() -> None:
    r = cli("--help")
    assert r.returncode == 0 and "--corrupt" in r.stdout


@pytest.mark.parametrize(
    "args",
    [
        ["--target", "x", "--drop", "2"],
        ["--target", "x", "--corrupt", "abc"],
        ["--drop", "0.1"],
        ["--target", "x", "--direction", "sideways"],
    ],
)
def test_cli_usage_errors_exit_2(args: list[str]) -> None:
    r = cli(*args)
    assert r.returncode == 2 and "error" in r.stderr


def test_cli_missing_target_exits_1_with_one_error_line() -> None:
    r = cli("--target", "/nonexistent/pty")
    assert r.returncode == 1
    assert r.stderr.startswith("brace: error: cannot open the controller link /nonexistent/pty")


def test_cli_prints_proxy_path_and_counters_on_sigterm() -> None:
    ctl_master, ctl_path = _pty()
    try:
        p = subprocess.Popen(
            [sys.executable, "-m", "brace_tools.linkproxy.cli", "--target", ctl_path, "--corrupt", "1"],
            stdout=subprocess.PIPE,
            text=True,
        )
        line = p.stdout.readline().strip()
        assert line.startswith("PROXY=/dev/")
        host = os.open(line.split("=", 1)[1], os.O_RDWR | os.O_NOCTTY)
        os.write(host, b"abcd")
        got = _read_exactly(ctl_master, 4)
        os.close(host)
        assert len(got) == 4 and all(a != b for a, b in zip(got, b"abcd"))
        p.terminate()
        out, _ = p.communicate(timeout=5)
        assert p.returncode == 0
        assert '"corrupted": 4' in out
    finally:
        os.close(ctl_master)


FRAMES = b"".join(bytes([k % 255 + 1]) * (10 + k % 30) + b"\x00" for k in range(3000))


def frames_of(data: bytes) -> list[bytes]:
    return [f + b"\x00" for f in data.split(b"\x00")[:-1]]


def test_frame_unit_drops_whole_frames() -> None:
    out, bf = run(LinkFaults(drop=0.05, unit="frame"), data=FRAMES)
    sent, got = frames_of(FRAMES), frames_of(out)
    assert len(sent) - len(got) == bf.counters.dropped and bf.counters.units_in == 3000
    assert set(got) <= set(sent)  # what arrives is whole, unchanged frames
    assert 0.03 < bf.counters.dropped / 3000 < 0.07


def test_frame_unit_corrupts_one_byte_and_never_the_delimiter() -> None:
    out, bf = run(LinkFaults(corrupt=0.05, unit="frame"), data=FRAMES)
    assert len(out) == len(FRAMES) and out.count(0) >= FRAMES.count(0)
    diffs = [i for i, (a, b) in enumerate(zip(out, FRAMES)) if a != b]
    assert all(FRAMES[i] != 0 for i in diffs)
    assert len(diffs) == bf.counters.corrupted


def test_unknown_unit_is_refused() -> None:
    with pytest.raises(ValueError, match="unit"):
        LinkFaults(unit="word")


def test_retarget_moves_the_far_end_while_the_host_port_stays_open() -> None:
    first_master, first_path = _pty()
    second_master, second_path = _pty()
    try:
        with LinkProxy(first_path) as proxy:
            host = os.open(proxy.path, os.O_RDWR | os.O_NOCTTY)
            try:
                os.write(host, b"one")
                assert _read_exactly(first_master, 3) == b"one"
                proxy.retarget(second_path)
                os.write(host, b"two")
                assert _read_exactly(second_master, 3) == b"two"
                os.write(second_master, b"back")
                assert _read_exactly(host, 4) == b"back"
            finally:
                os.close(host)
    finally:
        os.close(first_master)
        os.close(second_master)
