"""R2: i_d with its PI vs U_d = 0 while a motor is disturbed by hand and released.

    python examples/single_finger_id_control.py [--plot FILE] [--quick]

Runs the registered result (the same function as ``qddhand reproduce R2`` and the test),
prints its measured metrics and whether they meet their criteria (docs/hand.md), and writes its figure.
"""

from __future__ import annotations

import argparse
import json

from qddhand import results


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--plot", default="single_finger_id_control.png", help="figure file (PNG)")
    ap.add_argument("--quick", action="store_true", help="shorter run")
    args = ap.parse_args()
    res = results.get("R2")(plot=args.plot, quick=args.quick)
    print(json.dumps(res.to_json(), indent=2))
    print("R2", "PASS" if res.passed else "FAIL", "- figure:", res.plot)


if __name__ == "__main__":
    main()
