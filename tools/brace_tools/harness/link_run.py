"""A run of tiny segments through ControllerClient.run_segments on a faulty line (brace-linkproxy,
faults from the first byte: handshake included), checked against the firmware's own counters read
at the end over the same line (STATUS, which link v2 answers reliably)."""

from __future__ import annotations

import time
from dataclasses import dataclass, field

from tqdm import tqdm

from brace import controller_status_t

from ..emu import Emulator
from ..link.client import ControllerClient, LinkError, fault_names
from ..linkproxy import LinkFaults, LinkProxy
from .controller_setup import hello_through, ready, stock_config

STEP_RAD = 0.005  # tiny moves: one or two AX-12 position units
# Fast tiny moves: acceleration and jerk limits raised so that a 0.005 rad step takes ~45 ms
# (stock limits: ~95 ms); the run is about the link, and 2,000 steps should not take 4 minutes.
FAST = {"max_acceleration": [100.0] * 5 + [0.0] * 3, "max_jerk": [2000.0] * 5 + [0.0] * 3}


def tiny_segments(c: ControllerClient, n: int, first_id: int = 1) -> list:
    segs = []
    for k in range(n):
        s = c.segment([STEP_RAD if k % 2 == 0 else -STEP_RAD, 0.0, 0.0, 0.0, 0.0], min_duration=0.01)
        s.segment_id = first_id + k
        segs.append(s)
    return segs


@dataclass
class LinkRun:
    segments: int
    ok: bool = False
    reason: str = ""
    status: controller_status_t | None = None
    elapsed_s: float = 0.0
    in_order: bool = True
    order_violations: list[tuple[int, int]] = field(default_factory=list)
    host_retransmits: int = 0
    host_counters: dict[str, int] = field(default_factory=dict)
    proxy: dict[str, dict[str, int]] = field(default_factory=dict)

    @property
    def executed(self) -> int:
        return self.status.segments_done if self.status else 0

    def summary(self) -> str:
        st = self.status
        if st is None:
            return self.reason
        return (
            f"sent {self.segments}, executed {st.segments_done}, last {st.last_done_segment}, "
            f"duplicated {max(0, st.segments_done - max(0, st.last_done_segment))}, "
            f"lost {max(0, self.segments - st.segments_done)}; retransmits host {self.host_retransmits} / "
            f"controller {st.retransmits}; controller rejected crc {st.rx_crc_errors}, cobs "
            f"{st.rx_cobs_errors}, size {st.rx_size_errors}, duplicates {st.rx_duplicates}, out of order "
            f"{st.rx_out_of_order}; host rejected crc {self.host_counters.get('rx_crc_errors', 0)}, cobs "
            f"{self.host_counters.get('rx_cobs_errors', 0)}, size {self.host_counters.get('rx_size_errors', 0)}; "
            f"{self.elapsed_s:.1f} s"
        )


def run_segments_through_proxy(
    emu: Emulator,
    segments: int,
    faults: LinkFaults,
    seed: int,
    timeout_s: float | None = None,
    progress: bool = False,
    fragment: int | None = None,
) -> LinkRun:
    """Through the faulty line from the first byte: handshake, configuration, `segments` tiny segments,
    and the firmware's counters read at the end over the same line (STATUS, answered reliably)."""
    run = LinkRun(segments)
    with (
        LinkProxy(emu.link_path, faults, seed=seed) as proxy,
        ControllerClient.open(proxy.path, fragment) as c,
    ):
        start = time.monotonic()
        bar = tqdm(total=segments, desc="segments", disable=not progress, unit="seg")

        def watch(st: controller_status_t) -> None:
            # every status: executed so far == id of the last executed (ids 1..N, in order)
            if st.segments_done > 0 and st.segments_done != st.last_done_segment:
                run.in_order = False
                run.order_violations.append((st.segments_done, st.last_done_segment))
            if st.segments_done > bar.n:
                bar.update(st.segments_done - bar.n)

        try:
            hello_through(c)
            c.configure(stock_config(**FAST))  # the emulated controller's watchdog, fast tiny moves
            ready(c)
            c.on_status = watch
            result = c.run_segments(
                tiny_segments(c, segments), timeout_s=timeout_s or 60.0 + 0.5 * segments, tolerance_rad=0.02
            )
            run.ok, run.reason = result.ok, result.reason
        except LinkError as e:
            run.ok, run.reason = False, f"{type(e).__name__}: {e}"
        if c.faults:
            run.reason += "; faults reported: " + ", ".join(
                f"{fault_names(f.fault)} (joint {f.joint}, servo {f.servo_id}, detail {f.detail})"
                for f in c.faults
            )
        run.elapsed_s = time.monotonic() - start
        bar.close()
        try:
            run.status = c.read_status()  # still through the faults
            watch(run.status)
        except LinkError as e:
            run.reason += f"; no status after the run ({e})"
        c.on_status = None
        run.host_counters = c.link.session.all_counters()
        run.host_retransmits = run.host_counters.get("retransmits", 0)
        run.proxy = proxy.counters()
    return run
