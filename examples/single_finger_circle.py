"""Track the thesis circle (x_d = 2 cos t, y_d = 2 sin t + 6 cm) with Cartesian impedance on the
simulated hand, from plain Hand-API calls, and plot desired vs measured paths.

    python examples/single_finger_circle.py --stiffness 200 --plot circle.png

The full result R4 (stiffness sweep, damping cure, motors-only run) is
``qddhand reproduce R4 --plot r4.png`` (qddhand.experiments.r4_circle).
"""

from __future__ import annotations

import argparse

import numpy as np

import qddhand as qh
from qddhand import paths, plot


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--stiffness", type=float, default=200.0, help="kx = ky (N/m)")
    ap.add_argument("--damping", type=float, default=1.5, help="bx = by (N s/m)")
    ap.add_argument("--seconds", type=float, default=2 * np.pi, help="duration (s)")
    ap.add_argument("--plot", default="single_finger_circle.png", help="figure file")
    args = ap.parse_args()

    with qh.Hand.simulated() as hand:
        finger = hand.left
        start = np.array([0.02, 0.06])  # m, finger frame: the circle at t = 0
        finger.place(qh.core.Finger2R.from_config(hand.config).inverse(start))  # on the path
        finger.cartesian_impedance(start, stiffness=args.stiffness, damping=args.damping)
        hand.step()  # the firmware has measured the fingertip once
        # One circle segment at 1 rad/s, played by the firmware's trajectory ring.
        finger.follow(paths.circle((0.0, 0.06), 0.02, 0.0, args.seconds, args.seconds),
                      stiffness=args.stiffness, damping=args.damping)
        with hand.record() as rec:
            hand.run(args.seconds)
        t = np.arange(len(rec.data["t"])) * hand.period
        path = np.c_[0.02 * np.cos(t), 0.02 * np.sin(t) + 0.06]  # for the figure
    x = rec.data["left.x"]  # measured by the encoders
    err = np.linalg.norm(x - rec.data["left.x_desired"], axis=1)
    print(f"k = {args.stiffness:g} N/m: mean error {err.mean() * 1e3:.2f} mm, max {err.max() * 1e3:.2f} mm")
    fig, ax = plot.figure()
    plot.draw_path(ax[0, 0], rec, path, [("measured", x)],  # hand frame, mm
                   f"circle, k = {args.stiffness:g} N/m, max error {err.max() * 1e3:.1f} mm")
    print("wrote", plot.save(fig, args.plot))


if __name__ == "__main__":
    main()
