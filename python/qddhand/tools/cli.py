"""The ``qddhand`` command line: ``demo``, ``reproduce``, ``bench``, ``virtual``, ``calibrate``,
``status``, ``monitor``, ``record``, ``excite`` and ``identify``.

``qddhand --version`` prints the installed version; ``qddhand COMMAND --help`` explains every
option of a command. The thesis results are listed in docs/hand.md.
"""

from __future__ import annotations

import argparse
import json
import sys
from typing import Sequence

from ..thesis import results
from . import add_baud_argument

__all__ = ["main"]


def _add_ports(p: argparse.ArgumentParser, alternative: str, alternative_help: str) -> None:
    """LEFT RIGHT (both or neither) or --<alternative> instead (see _ports_error)."""
    p.add_argument("left", nargs="?", metavar="LEFT", help="the left finger's serial port")
    p.add_argument("right", nargs="?", metavar="RIGHT", help="the right finger's serial port")
    p.add_argument(f"--{alternative}", action="store_true", help=alternative_help)


def _ports_error(args: argparse.Namespace, cmd: str, alternative: str) -> bool:
    """True (after saying why) unless exactly one of LEFT RIGHT and --<alternative> is given."""
    alt = getattr(args, alternative)
    if alt == (args.left is not None):
        print(f"{cmd}: give the two ports LEFT RIGHT, or --{alternative}", file=sys.stderr)
        return True
    if args.right is None and not alt:
        print(f"{cmd}: RIGHT: give the right finger's port too", file=sys.stderr)
        return True
    return False


def _cmd_reproduce(args: argparse.Namespace) -> int:
    ids = results.all_ids() if args.all else args.ids
    if not ids:
        print("reproduce: give result ids (e.g. R3) or --all; known: "
              + " ".join(results.all_ids() + results.report_ids() + results.other_ids()),
              file=sys.stderr)
        return 2
    if args.plot and len(ids) > 1 and "{id}" not in args.plot:
        print("reproduce: --plot with several results needs '{id}' in the file name", file=sys.stderr)
        return 2
    out = []
    for rid in ids:
        try:
            run = results.get(rid)
        except ValueError as exc:
            print(f"reproduce: {exc}", file=sys.stderr)
            return 2
        plot = args.plot.format(id=rid.upper()) if args.plot else None
        res = run(plot=plot, quick=args.quick, seed=args.seed)
        out.append(res.to_json())
        if not args.json:
            status = "PASS" if res.passed else "FAIL"
            print(f"{res.id}: {status}  {json.dumps(res.to_json()['metrics'])}")
    if args.json:
        print(json.dumps(out if args.all or len(out) > 1 else out[0], indent=None))
    return 0 if all(r["passed"] for r in out) else 1


def _cmd_bench(args: argparse.Namespace) -> int:
    figures = {}
    known = results.benches()
    unknown = [name for name in (args.only or []) if name not in known]
    if unknown:
        print(f"bench: unknown benchmark {' '.join(unknown)}; known: {' '.join(known)}",
              file=sys.stderr)
        return 2
    chosen = args.only or results.default_benches()  # optional ones (sweep) only by name
    for name, fn in known.items():
        if name not in chosen:
            continue
        figures[name] = fn()
        if not args.json:
            print(f"[{name}]")
            for key, value in figures[name].items():
                print(f"  {key}: {value}")
    if args.json:
        print(json.dumps(figures))
    return 0


def _cmd_demo(args: argparse.Namespace) -> int:
    from . import demo

    return demo.main(plot=args.plot, movie=args.movie)


def _cmd_virtual(args: argparse.Namespace) -> int:
    from ..backends import virtual

    return virtual.run(args)


def _cmd_status(args: argparse.Namespace) -> int:
    import warnings

    from ..api.config import config_hash
    from ..api.schema import FAULTS
    from ..api.hand import Hand
    from ..backends.serial import LatchedFaultWarning, LinkError

    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", LatchedFaultWarning)  # reported below, by name
            hand = Hand.connect(args.left, args.right, baud=args.baud)
    except (LinkError, ValueError, TypeError) as exc:
        print(f"status: {exc}", file=sys.stderr)
        return 2
    with hand:
        report = {}
        for finger, link in zip(hand.fingers, hand.backend.fingers):
            st = finger.state
            latched = st.fault_names
            if args.clear_faults and latched:
                finger.clear_faults()
            dev = link.device
            fw = dev["firmware_version"]
            rates = link.device_stats()
            report[finger.side] = {
                "port": link.port,
                "firmware": f"{fw >> 16}.{(fw >> 8) & 0xFF}.{fw & 0xFF}",
                "protocol": dev["protocol_version"],
                "config_matches": dev["config_hash"] == config_hash(hand.config),
                "mode": int(st.mode),
                "foc_rate": rates["foc_rate"],
                "impedance_rate": rates["impedance_rate"],
                "faults": latched,
                "cleared": bool(args.clear_faults and latched),
                "link": link.stats(),
            }
        if args.json:
            print(json.dumps(report))
        else:
            modes = {0: "idle", 1: "joint impedance", 2: "Cartesian impedance"}
            for side, r in report.items():
                print(f"{side}: {r['port']}, firmware {r['firmware']}, protocol {r['protocol']}, "
                      f"{modes.get(r['mode'], r['mode'])}, hand description "
                      f"{'as here' if r['config_matches'] else 'differs (uploaded)'}")
                if r["foc_rate"] > 0:
                    print(f"  achieved rates: FOC {r['foc_rate']:.0f} Hz, impedance "
                          f"{r['impedance_rate']:.0f} Hz (the MCU's clock, last second)")
                else:
                    print("  achieved rates: still measuring (the finger started under 1 s ago)")
                if not r["faults"]:
                    print("  faults: none")
                for name in r["faults"]:
                    print(f"  fault {name}: {FAULTS[name]['what']}"
                          + (" -- cleared" if r["cleared"] else ""))
        still = [s for s, r in report.items() if r["faults"] and not r["cleared"]]
        if still and not args.json:
            print(f"faults latched on {', '.join(still)}: commands are refused until they are "
                  "cleared (qddhand status --clear-faults, or hand.clear_faults())")
        return 1 if still else 0


def _cmd_monitor(args: argparse.Namespace) -> int:
    from . import monitor

    return monitor.main(args)
def _cmd_record(args: argparse.Namespace) -> int:
    import contextlib
    import os

    import numpy as np

    from ..api.hand import Hand
    from ..backends.serial import LinkError

    if _ports_error(args, "record", "virtual"):
        return 2
    if not (args.duration > 0):
        print(f"record: --duration: expected seconds > 0, got {args.duration}", file=sys.stderr)
        return 2
    with contextlib.ExitStack() as stack:
        try:
            if args.virtual:
                from ..backends.virtual import VirtualHand

                hand = stack.enter_context(stack.enter_context(VirtualHand()).connect())
            else:
                hand = stack.enter_context(Hand.connect(args.left, args.right, baud=args.baud))
            rec = hand.record(args.output)
        except (LinkError, ValueError, TypeError, ImportError) as exc:
            print(f"record: {exc}", file=sys.stderr)
            return 2
        with rec:
            hand.run(args.duration)
    data = rec.data
    lost = {s: int(np.sum(np.diff(data[f"{s}.seq"]) - 1)) if len(data["t"]) > 1 else 0
            for s in ("left", "right")}
    print(f"{rec.path}: {len(data['t'])} rows, {os.path.getsize(rec.path) / 1e6:.2f} MB, "
          f"lost samples left {lost['left']} right {lost['right']}")
    return 0


def _cmd_excite(args: argparse.Namespace) -> int:
    import contextlib
    import os

    from ..api.config import HandConfig
    from ..api.hand import Hand
    from ..studies.ident import excite
    from ..backends.serial import LinkError

    if _ports_error(args, "excite", "simulated"):
        return 2
    try:
        cfg = HandConfig.from_toml(args.config) if args.config else HandConfig.thesis()
    except (OSError, ValueError) as exc:
        print(f"excite: --config: {exc}", file=sys.stderr)
        return 2
    if args.truth and not args.simulated:
        print("excite: --truth: only with --simulated (the plant's hidden truth)", file=sys.stderr)
        return 2
    with contextlib.ExitStack() as stack:
        try:
            if args.simulated:
                extra = {"truth": args.truth} if args.truth else {}
                hand = stack.enter_context(Hand.simulated(cfg, seed=args.seed,
                                                          finger_attached=False, gravity=False,
                                                          **extra))
                if args.truth:  # find the electrical offsets and sense offsets first
                    hand.calibrate(steps=("sense_offset", "align"))
            else:
                hand = stack.enter_context(Hand.connect(args.left, args.right, config=cfg))
            runs = excite.bench_runs(hand, args.side, quick=args.quick)
        except (LinkError, ValueError, TypeError, OSError) as exc:
            print(f"excite: {exc}", file=sys.stderr)
            return 2
    os.makedirs(args.output, exist_ok=True)
    for rec in runs:
        name = rec.metadata["ident"]["run"]
        path = rec.save(os.path.join(args.output, f"{args.side}_{name}.parquet"))
        print(f"{path}: {len(rec.data['t'])} rows")
    return 0


def _cmd_identify(args: argparse.Namespace) -> int:
    from ..api.config import HandConfig
    from ..recording import load_recording
    from ..studies.ident import identify

    try:
        recs = [load_recording(path) for path in args.recordings]
        cfg = HandConfig.from_toml(args.config) if args.config else None
        result = identify(*recs, config=cfg, mechanism_friction_share=args.friction_share,
                          finger_attached=None if args.finger is None else args.finger == "attached")
    except (OSError, ValueError, TypeError, ImportError) as exc:
        print(f"identify: {exc}", file=sys.stderr)
        return 2
    if not result.motors:
        print("identify: no motor moved in these recordings", file=sys.stderr)
        return 1
    with open(args.output, "w", encoding="utf-8") as fh:
        fh.write(result.to_toml())
    if args.json:
        print(json.dumps(result.to_json()))
    else:
        print(result.summary())
        print(f"wrote {args.output}")
    return 0


def _cmd_calibrate(args: argparse.Namespace) -> int:
    import contextlib
    import math

    from ..calibration import STEPS, CalibrationFailed
    from ..api.hand import Hand
    from ..backends.serial import LinkError

    if _ports_error(args, "calibrate", "virtual"):
        return 2
    steps = tuple(args.steps.split(",")) if args.steps else tuple(STEPS)
    with contextlib.ExitStack() as stack:
        try:
            if args.virtual:
                from ..backends.virtual import VirtualHand

                vh = VirtualHand(truth=args.truth, calibration_file=args.calibration_file,
                                 realtime_factor=args.realtime_factor)
                hand = stack.enter_context(stack.enter_context(vh).connect())
            else:
                if args.truth or args.calibration_file:
                    print("calibrate: --truth and --calibration-file need --virtual",
                          file=sys.stderr)
                    return 2
                hand = stack.enter_context(Hand.connect(args.left, args.right, clear_faults=True,
                                                        baud=args.baud))
            result = hand.calibrate(steps, timeout=args.timeout)
        except CalibrationFailed as exc:
            print(f"calibrate: {exc} (nothing applied)", file=sys.stderr)
            return 1
        except (LinkError, ValueError, TypeError, OSError, TimeoutError) as exc:
            print(f"calibrate: {exc}", file=sys.stderr)
            return 2
    for f in result.fingers:
        print(f"{f.finger}: {f.state}, {'stored' if f.stored else 'NOT stored'} "
              f"(steps {f.steps:04b})")
        for m, mc in enumerate(f.motors):
            print(f"  motor {m}: direction {mc.direction:+d}, electrical offset "
                  f"{mc.electrical_offset:+.4f} rad, {mc.pole_pairs:.2f} pole pairs, "
                  f"sweep {mc.current:.2f} A (spread {mc.spread:.3f} rad), sense offsets "
                  f"{mc.current_offset[0]:+.3f} {mc.current_offset[1]:+.3f} A, "
                  f"joint zero at count {mc.zero_count}, cogging feedforward "
                  f"{math.hypot(*mc.cogging):.3f} A")
    print(f"took {result.duration:.1f} s of hand time")
    return 0


def _version() -> str:
    from ..api.core import __version__

    return __version__


# long: the argparse declarations of every command, a block each
def build_parser() -> argparse.ArgumentParser:
    from ..backends.virtual import add_arguments as add_virtual_arguments

    p = argparse.ArgumentParser(prog="qddhand", description=__doc__,
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--version", action="version", version=f"qddhand {_version()}")
    sub = p.add_subparsers(dest="command", required=True, metavar="COMMAND")

    d = sub.add_parser("demo", help="the main job: a simulated grasp, with a picture",
                       description="A 40 mm ball grasped by both fingers in the MuJoCo world and "
                       "lifted 30 mm; prints what happened and draws it. Exit code 0 when the "
                       "ball was held.")
    d.add_argument("--plot", default="qddhand_demo.png", metavar="FILE",
                   help="write the figure to this PNG file (default qddhand_demo.png)")
    d.add_argument("--movie", default=None, metavar="FILE",
                   help="also write an animation of the recorded run: FILE.gif, or FILE.mp4 "
                   "where ffmpeg exists (the hand frame, palm at the bottom; docs/plots.md)")
    d.set_defaults(fn=_cmd_demo)

    r = sub.add_parser("reproduce", help="run thesis results R1-R16, reports S1-S3 and I1 in simulation",
                       description="Runs thesis results (R1-R16, listed in docs/hand.md) or the "
                       "reports over many trials (S1-S3, docs/sweeps.md; all cores, minutes) or I1 "
                       "(identification on a hidden-truth hand, docs/identification.md) in "
                       "simulation and judges each against its criterion. Exit code 0 when all "
                       "pass, 1 when one fails, 2 on bad arguments.")
    r.add_argument("ids", nargs="*", metavar="ID",
                   help="result ids R1 ... R16 (docs/hand.md), S1 ... S3 (docs/sweeps.md) or I1, "
                        "e.g. R1 R3")
    r.add_argument("--all", action="store_true", help="run every thesis result R1-R16 (about 11 s)")
    r.add_argument("--json", action="store_true",
                   help='print JSON: {"id", "passed", "metrics", ...} for one result, a list '
                        "for several")
    r.add_argument("--plot", metavar="FILE",
                   help="write each result's figure here; '{id}' in FILE is replaced by the "
                        "result id (needed with several results)")
    r.add_argument("--quick", action="store_true",
                   help="shorter runs with looser statistics (what the tests use)")
    r.add_argument("--seed", type=int, default=0, metavar="N",
                   help="sensor-noise seed (default 0; a run is deterministic for a seed)")
    r.set_defaults(fn=_cmd_reproduce)

    b = sub.add_parser("bench", help="print benchmark figures",
                       description="Measures and prints the benchmark figures (nothing is "
                       "asserted).")
    b.add_argument("--json", action="store_true", help="print one JSON object, name -> figures")
    b.add_argument("--only", nargs="+", metavar="NAME",
                   help="run only these benchmarks (known: sim, link, world, record, live; and "
                        "sweep, about half a minute, which runs only when named)")
    b.set_defaults(fn=_cmd_bench)

    v = sub.add_parser("virtual", help="run the virtual hand (firmware behind pseudo-terminals)",
                       description="Runs both fingers' firmware on the simulated plant behind "
                       "two pseudo-terminals, prints their paths and serves them until Ctrl-C "
                       "or --duration. Connect with qh.Hand.connect(LEFT, RIGHT).")
    add_virtual_arguments(v)
    v.set_defaults(fn=_cmd_virtual)

    s = sub.add_parser("status", help="connect to two fingers and report their faults",
                       description="Connects to the fingers (real or virtual), prints each "
                       "one's firmware, mode and latched faults by name with what they mean, "
                       "and clears them on request. Exit code 0 when no fault is latched (or "
                       "all were cleared), 1 when one is, 2 when the fingers cannot be "
                       "reached.")
    s.add_argument("left", metavar="LEFT", help="the left finger's serial port")
    s.add_argument("right", metavar="RIGHT", help="the right finger's serial port")
    s.add_argument("--clear-faults", action="store_true",
                   help="clear the latched faults (after reporting them)")
    s.add_argument("--json", action="store_true",
                   help="print one JSON object: side -> port, firmware, protocol, mode, "
                        "faults, cleared, link counters")
    add_baud_argument(s)
    s.set_defaults(fn=_cmd_status)

    from .monitor import add_arguments as add_monitor_arguments

    mon = sub.add_parser("monitor", help="live telemetry of a connected or virtual hand",
                         description="Shows both fingers' live state in the terminal: mode, "
                         "joint angles, fingertip position and force, currents, temperatures, "
                         "faults by name, and link health (telemetry rate, lost and damaged "
                         "frames, re-sends, state age). Passive: adopts the device's hand "
                         "description and sends no command. Ctrl-C stops it.")
    add_monitor_arguments(mon)
    mon.set_defaults(fn=_cmd_monitor)
    c = sub.add_parser("record", help="record a connected or virtual hand to a file",
                       description="Connects to the fingers (or starts the virtual hand) and "
                       "streams every telemetry row to a Parquet file for --duration seconds "
                       "(docs/recordings.md; needs pip install 'qddhand[record]'). Prints the "
                       "rows, the file size and the samples lost on the link. Exit code 0 when "
                       "written, 2 on bad arguments or unreachable fingers.")
    _add_ports(c, "virtual", "record the virtual hand (started here) instead of two ports")
    add_baud_argument(c)
    c.add_argument("-o", "--output", required=True, metavar="FILE",
                   help="the recording file to write, e.g. run.parquet")
    c.add_argument("--duration", type=float, required=True, metavar="S",
                   help="seconds of hand time to record")
    c.set_defaults(fn=_cmd_record)

    e = sub.add_parser("excite", help="run the identification excitation on a motor bench",
                       description="Runs the motor-bench excitation (a chirp, sweeps, current "
                       "steps and breakaway ramps; docs/identification.md) on one finger with "
                       "the finger detached, and writes one recording per run to DIR for "
                       "'qddhand identify'. Exit code 0 when written, 2 on bad arguments.")
    _add_ports(e, "simulated", "run on the internal simulated hand with the finger detached")
    e.add_argument("--config", metavar="FILE", help="hand description (TOML) of the hand")
    e.add_argument("--side", choices=("left", "right"), default="left",
                   help="the finger to excite (default left)")
    e.add_argument("-o", "--output", required=True, metavar="DIR",
                   help="directory for the recordings (<side>_<run>.parquet)")
    e.add_argument("--truth", metavar="FILE",
                   help="with --simulated: the plant's hidden truth (a HandTruth TOML file); the "
                        "hand is calibrated (sense offsets, alignment) before the runs")
    e.add_argument("--quick", action="store_true", help="shorter runs (23 s of hand time)")
    e.add_argument("--seed", type=int, default=0, metavar="N", help="simulation noise seed")
    e.set_defaults(fn=_cmd_excite)

    i = sub.add_parser("identify", help="fit a hand description to recordings",
                       description="Fits each motor's kt, R, L, friction, cogging and rotor "
                       "inertia to recordings of excitation runs (qddhand excite; "
                       "docs/identification.md), prints every value with its uncertainty and "
                       "writes the hand description. Exit code 0 when written, 1 when no motor "
                       "moved, 2 on bad arguments.")
    i.add_argument("recordings", nargs="+", metavar="RECORDING", help="recording files (.parquet)")
    i.add_argument("-o", "--output", required=True, metavar="FILE",
                   help="the hand description to write, e.g. my_hand.toml")
    i.add_argument("--config", metavar="FILE",
                   help="the description the fitted values go into (default: the recordings')")
    i.add_argument("--friction-share", type=float, default=0.5, metavar="X",
                   help="share of the motor friction in the belt and differential, absent on "
                        "a detached bench (default 0.5, the simulated plant's)")
    i.add_argument("--finger", choices=("attached", "detached"),
                   help="how recordings that do not say were taken (default: excitation runs "
                        "detached, any other recording attached)")
    i.add_argument("--json", action="store_true", help="print the result as JSON")
    i.set_defaults(fn=_cmd_identify)
    cal = sub.add_parser("calibrate", help="calibrate a connected or virtual hand",
                         description="Runs the firmware's calibration on both fingers "
                         "(docs/calibration.md): current-sense offsets at zero voltage, an "
                         "electrical alignment sweep per motor (encoder direction, electrical "
                         "offset, pole-pair check) and the joint zero by homing gently against "
                         "the lower stops; prints what it found. The fingers apply and store "
                         "it (the next boot uses it). Exit code 0 when calibrated, 1 when a "
                         "finger's calibration failed (the error names the motor; nothing is "
                         "applied), 2 on bad arguments or unreachable fingers.")
    _add_ports(cal, "virtual", "calibrate the virtual hand (started here) instead of two ports")
    add_baud_argument(cal)
    cal.add_argument("--truth", default=None, metavar="FILE",
                     help="with --virtual: the plant's hidden truth in TOML")
    cal.add_argument("--calibration-file", default=None, metavar="PATH",
                     help="with --virtual: the fingers' calibration store (PATH.left/.right)")
    cal.add_argument("--realtime-factor", type=float, default=1.0, metavar="X",
                     help="with --virtual: simulated seconds per wall second (default 1)")
    cal.add_argument("--steps", default=None, metavar="LIST",
                     help="comma-separated subset of sense_offset,align,cogging,home (default: all)")
    cal.add_argument("--timeout", type=float, default=30.0, metavar="S",
                     help="give up after this many seconds of hand time (default 30)")
    cal.set_defaults(fn=_cmd_calibrate)
    return p


def main(argv: Sequence[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    return int(args.fn(args))


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
