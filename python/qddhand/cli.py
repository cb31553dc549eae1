"""The ``qddhand`` command line: ``demo``, ``reproduce``, ``bench`` and ``virtual``."""

from __future__ import annotations

import argparse
import json
import sys
from typing import Sequence

from . import results

__all__ = ["main"]


def _cmd_reproduce(args: argparse.Namespace) -> int:
    ids = results.all_ids() if args.all else args.ids
    if not ids:
        print("reproduce: give result ids (e.g. R3) or --all; known: " + " ".join(results.all_ids()), file=sys.stderr)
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
    for name, fn in results.benches().items():
        if args.only and name not in args.only:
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

    return demo.main(plot=args.plot)


def _cmd_virtual(args: argparse.Namespace) -> int:
    try:
        from . import virtual
    except ModuleNotFoundError:
        print("virtual: the virtual hand is not built into this install", file=sys.stderr)
        return 2
    return virtual.main(args.rest)


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="qddhand", description=__doc__)
    sub = p.add_subparsers(dest="command", required=True)

    d = sub.add_parser("demo", help="the main job: a simulated grasp, with a picture")
    d.add_argument("--plot", default="qddhand_demo.png", help="figure file (PNG)")
    d.set_defaults(fn=_cmd_demo)

    r = sub.add_parser("reproduce", help="run thesis results (SPEC section 5) in simulation")
    r.add_argument("ids", nargs="*", help="result ids, e.g. R1 R3")
    r.add_argument("--all", action="store_true", help="every registered result")
    r.add_argument("--json", action="store_true", help="print JSON ({id, passed, metrics})")
    r.add_argument("--plot", help="write the figure here ('{id}' is replaced by the result id)")
    r.add_argument("--quick", action="store_true", help="shorter runs (for tests)")
    r.add_argument("--seed", type=int, default=0, help="sensor-noise seed (default 0; runs are "
                   "deterministic for a seed)")
    r.set_defaults(fn=_cmd_reproduce)

    b = sub.add_parser("bench", help="print benchmark figures")
    b.add_argument("--json", action="store_true", help="one JSON object")
    b.add_argument("--only", nargs="*", help="benchmark names to run")
    b.set_defaults(fn=_cmd_bench)

    v = sub.add_parser("virtual", help="start the virtual hand (firmware behind pseudo-terminals)")
    v.add_argument("rest", nargs=argparse.REMAINDER)
    v.set_defaults(fn=_cmd_virtual)
    return p


def main(argv: Sequence[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    return int(args.fn(args))


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
