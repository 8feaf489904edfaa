"""`make demo`: the whole system on the emulated arm, on the bundled demo scene (a pen pushed into its
cap while the cap is braced against the obstacle block).

Steps: train the background model on the bundled background frames, fit the camera calibration from
the scene's four sheet corners, start the emulated controller (the real ELF under QEMU where
available, else the native build) with a simulated AX-12 servo for every ID the arm file names (8 for
the default Reactor-class arm), start braced and lcm-logger, run
`brace run` (segmentation -> components -> assembly -> plan -> BRACE_PLAN) and follow the plan to its
end on the emulated arm. Writes out/demo/: pipeline.png, sequence.png, joints.png, demo.lcmlog,
plan.json, summary.txt. Exit 0 only if the arm carried out the whole plan and the simulated final
configuration is within tolerance; every process started is stopped.
"""

from __future__ import annotations

import argparse
import json
import logging
import os
import shutil
import signal
import subprocess
import sys
import time
from contextlib import ExitStack
from pathlib import Path
from typing import Any

from . import lcm_env, paths
from .arm_file import servo_ids
from .emu import Emulator, EmulatorError
from .emu.braced import BRACED, braced_command

log = logging.getLogger("brace-demo")

BRACE = paths.HOST_BUILD / "brace"
SCENE = paths.DATA / "scenes" / "demo"
BACKGROUND = paths.DATA / "scenes" / "background"
ARM = paths.DATA / "arm" / "reactor.yaml"


class DemoError(RuntimeError):
    pass


class Timer:
    def __init__(self) -> None:
        self.stages: list[tuple[str, float]] = []

    def run(self, name: str, fn, *args, **kwargs):  # noqa: ANN001, ANN201
        start = time.monotonic()
        print(f"demo: {name} ...", flush=True)
        result = fn(*args, **kwargs)
        self.stages.append((name, time.monotonic() - start))
        return result


def failure_text(output: str, keep: int = 6) -> str:
    """What a failed command said: its error lines, else its last lines (not its progress bars)."""
    lines = [ln.strip() for ln in output.replace("\r", "\n").splitlines() if ln.strip()]
    errors = [ln for ln in lines if "error:" in ln]
    return "\n".join((errors or lines)[-keep:])


def run_cli(
    argv: list[str], what: str, see: str = "", log_to: Path | None = None
) -> subprocess.CompletedProcess:
    log.info("%s", " ".join(map(str, argv)))
    proc = subprocess.run([str(a) for a in argv], capture_output=True, text=True)
    if log_to is not None:
        log_to.write_text(proc.stdout + proc.stderr)
    if proc.returncode != 0:
        said = failure_text(proc.stderr) or failure_text(proc.stdout)
        raise DemoError(f"{what} failed (exit {proc.returncode}): {said}" + (f"\n{see}" if see else ""))
    return proc


def calibration_pairs(scene: dict[str, Any], out: Path) -> Path:
    """pairs.json from the scene's camera: the 4 sheet corners (image <-> table), plus the two
    assembly point pairs as held-out checks."""
    cam = scene["camera"]
    pairs = [{"image_px": c["image_px"], "table_mm": c["table_mm"]} for c in cam["correspondences"]]
    if len(pairs) != 4:
        raise DemoError("the demo scene's camera must list exactly 4 sheet corners")
    path = out / "pairs.json"
    path.write_text(json.dumps({"version": 1, "pairs": pairs}, indent=1))
    return path


def check_prerequisites() -> None:
    for exe in (BRACE, BRACED):
        if not exe.exists():
            raise DemoError(f"{exe} is missing; run make build")
    if not (SCENE / "scene.json").exists():
        raise DemoError(
            f"{SCENE}/scene.json is missing; regenerate the bundled data with brace-scenes bundle --out data"
        )


def start(stack: ExitStack, argv: list[str], name: str, out: Path) -> subprocess.Popen:
    logf = open(out / f"{name}.log", "wb")
    stack.callback(logf.close)
    proc = subprocess.Popen(
        [str(a) for a in argv],
        stdout=logf,
        stderr=subprocess.STDOUT,
        stdin=subprocess.DEVNULL,
        start_new_session=True,
    )

    def stop() -> None:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGINT)
            try:
                proc.wait(timeout=5)
            except subprocess.TimeoutExpired:
                os.killpg(proc.pid, signal.SIGKILL)
                proc.wait()

    stack.callback(stop)
    return proc


def wait_for_log(out: Path, name: str, needle: str, proc: subprocess.Popen, timeout: float) -> None:
    end = time.monotonic() + timeout
    path = out / f"{name}.log"
    while time.monotonic() < end:
        if proc.poll() is not None:
            raise DemoError(
                f"{name} exited with status {proc.returncode}: {path.read_text(errors='replace')[-800:]}"
            )
        if needle in path.read_text(errors="replace"):
            return
        time.sleep(0.05)
    raise DemoError(f"{name} did not print {needle!r} within {timeout:.0f} s; see {path}")


def step_starts(events: list[tuple[str, bytes]]) -> list[tuple[float, str]]:
    """(utime s, name) where each step of the logged plan began: when BRACE_PLAN_STATUS first says
    the segments before the step's first are done."""
    from brace import plan_status_t, plan_t

    plan = next((plan_t.decode(d) for ch, d in events if ch == "BRACE_PLAN"), None)
    if plan is None:
        return []
    steps = list(zip(plan.step_first_segment, plan.step_names))
    out: list[tuple[float, str]] = []
    for ch, d in events:
        if ch != "BRACE_PLAN_STATUS":
            continue
        st = plan_status_t.decode(d)
        while st.plan_id == plan.plan_id and steps and st.segments_done >= steps[0][0]:
            out.append((st.utime / 1e6, steps.pop(0)[1]))
    return out


def plot_joints(lcmlog: Path, png: Path) -> int:
    """Commanded (goal) vs simulated (position) joint angles over time from BRACE_ARM_STATE, with
    where each step of the plan began."""
    import lcm
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from brace import arm_state_t

    t, goal, pos, names = [], [], [], []
    events = [(ev.channel, ev.data) for ev in lcm.EventLog(str(lcmlog), "r")]
    for channel, data in events:
        if channel != "BRACE_ARM_STATE":
            continue
        m = arm_state_t.decode(data)
        if m.num_joints == 0 or not m.link_up:
            continue  # before the handshake or while the link is down: no joints to draw
        t.append(m.utime / 1e6)
        goal.append(list(m.goal))
        pos.append(list(m.position))
        names = list(m.joint_names)
    if not t:
        raise DemoError(f"{lcmlog} holds no BRACE_ARM_STATE messages")
    t0 = t[0]
    fig, axes = plt.subplots(len(names), 1, figsize=(10, 1.8 * len(names)), sharex=True)
    for j, ax in enumerate(axes):
        ax.plot([x - t0 for x in t], [g[j] for g in goal], label="commanded", lw=1.5)
        ax.plot([x - t0 for x in t], [p[j] for p in pos], label="simulated servo", lw=1, ls="--")
        ax.set_ylabel(f"{names[j]}\n[rad]")
        ax.grid(alpha=0.3)
        for ts, _ in step_starts(events):
            ax.axvline(ts - t0, color="0.6", lw=0.6, ls=":")
    # the steps by name: a way down, a slide and a way up each run as one waypoint motion
    for ts, name in step_starts(events):
        axes[0].annotate(
            name.split()[0],
            (ts - t0, 1.0),
            xycoords=("data", "axes fraction"),
            fontsize=7,
            rotation=90,
            va="bottom",
            ha="center",
            color="0.35",
        )
    axes[0].legend(loc="upper right")
    axes[-1].set_xlabel("time [s]")
    fig.suptitle("brace demo: joint angles on the emulated arm (BRACE_ARM_STATE), steps dotted", y=0.995)
    fig.tight_layout()
    tmp = png.with_suffix(".tmp.png")
    fig.savefig(tmp, dpi=90)
    tmp.replace(png)
    plt.close(fig)
    return len(t)


def demo(out: Path, mode: str, arm: Path = ARM) -> int:
    check_prerequisites()
    out.mkdir(parents=True, exist_ok=True)
    lcm_env.ensure_multicast_route()
    url = lcm_env.unique_test_url()
    timer = Timer()
    scene = json.loads((SCENE / "scene.json").read_text())

    bg = out / "bg.yml"
    timer.run(
        "train background model",
        run_cli,
        [
            BRACE,
            "bg",
            "train",
            "--images",
            str(BACKGROUND / "[0-9]*.png"),
            "--masks",
            BACKGROUND / "fov.png",
            "-o",
            bg,
        ],
        "brace bg train",
    )
    pairs = calibration_pairs(scene, out)
    calib = out / "calib.yml"
    timer.run(
        "fit calibration",
        run_cli,
        [BRACE, "calib", "fit", "--pairs", pairs, "--method", "homography", "-o", calib],
        "brace calib fit",
    )

    with ExitStack() as stack:
        emu = timer.run(
            "start emulated controller",
            lambda: stack.enter_context(Emulator(mode, servo_ids(arm), log_dir=str(out / "emu-logs"))),
        )
        print(f"demo: controller: {emu.mode}, link {emu.link_path}", flush=True)
        mode = emu.mode
        lcmlog = out / "demo.lcmlog"
        if lcmlog.exists():
            lcmlog.unlink()
        logger = shutil.which("lcm-logger", path=str(Path(sys.executable).parent)) or "lcm-logger"
        start(stack, [logger, f"--lcm-url={url}", "--quiet", str(lcmlog)], "lcm-logger", out)
        braced = start(stack, braced_command(emu.link_path, url, arm), "braced", out)
        timer.run("braced handshake", wait_for_log, out, "braced", "ready", braced, 30.0)
        timer.run(
            "brace run (pipeline + execution)",
            run_cli,
            [
                BRACE,
                "run",
                "--scene",
                SCENE,
                "--bg",
                bg,
                "--calib",
                calib,
                "--arm",
                arm,
                "--lcm-url",
                url,
                "--execute",
                "--out",
                out,
            ],
            "brace run",
            f"logs: {out / 'brace-run.log'}, {out / 'braced.log'}, {out / 'emu-logs'}/, "
            f"{out / 'demo.lcmlog'}",
            out / "brace-run.log",
        )
        time.sleep(0.5)  # the last arm states reach the log
    samples = timer.run("plot joints", plot_joints, lcmlog, out / "joints.png")
    result = json.loads((out / "run.json").read_text())
    ok = bool(result.get("executed")) and bool(result.get("simulation", {}).get("within_tolerance"))
    missing = [
        f
        for f in ("pipeline.png", "sequence.png", "joints.png", "demo.lcmlog", "plan.json")
        if not (out / f).exists()
    ]
    if missing:
        ok = False
    lines = [
        "brace demo summary",
        f"scene: {SCENE.relative_to(paths.ROOT)}",
        f"arm: {arm.relative_to(paths.ROOT) if arm.is_relative_to(paths.ROOT) else arm}",
        f"controller: {mode}",
        f"plan: {result.get('plan_id')} with {result.get('segments')} segments, {result.get('moves')} moves",
        f"execution: {result.get('status')}",
        f"simulated final error: {result.get('simulation', {}).get('final_error_m', float('nan')) * 1000:.2f} mm, "
        f"{result.get('simulation', {}).get('final_error_rad', float('nan')):.4f} rad",
        f"arm state samples logged: {samples}",
        "",
        "timings:",
    ]
    lines += [f"  {name:40s} {sec * 1000:9.1f} ms" for name, sec in timer.stages]
    lines += [f"  {name:40s} {ms:9.1f} ms" for name, ms in result.get("timings_ms", {}).items()]
    if missing:
        lines += ["", "missing outputs: " + ", ".join(missing)]
    lines += ["", "result: " + ("OK" if ok else "FAILED")]
    summary = "\n".join(lines) + "\n"
    (out / "summary.txt").write_text(summary)
    print(summary)
    return 0 if ok else 1


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(
        prog="make demo", description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    p.add_argument("--out", type=Path, default=paths.ROOT / "out" / "demo")
    p.add_argument(
        "--mode",
        choices=["auto", "qemu", "native"],
        default="auto",
        help="emulated controller (default: QEMU where installed)",
    )
    p.add_argument(
        "--arm",
        type=Path,
        default=ARM,
        help="arm file (default data/arm/reactor.yaml; the simulator gets a servo for each ID it names)",
    )
    p.add_argument("-v", "--verbose", action="store_true")
    args = p.parse_args(argv)
    logging.basicConfig(level=logging.INFO if args.verbose else logging.WARNING, format="demo: %(message)s")
    try:
        return demo(args.out, args.mode, args.arm.resolve())
    except (DemoError, EmulatorError) as e:
        print(f"brace: error: {e}", file=sys.stderr)
        return 1


if __name__ == "__main__":
    sys.exit(main())
