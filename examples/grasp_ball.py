"""Force-closure grasp and lift of a ball in the MuJoCo world, with the hand's own controllers.

    python examples/grasp_ball.py

The desired fingertip points lie 12 mm inside the ball: each finger squeezes with about
400 N/m x 12 mm = 4.8 N and friction holds the ball while the hand lifts it 30 mm.
"""

import math

import qddhand as qh
from qddhand import grasps

r, y = 0.02, 0.09  # ball radius (m); grasp height in the hand frame (m from the palm)
hand = qh.Hand.simulated(world="mujoco", objects=[qh.world.ball(r).at(0.0, y)],
                         table=qh.world.Table(0.0, -0.012, 0.012),  # a narrow stand under it
                         hand_pose=(0.0, r + y, math.pi))          # fingers pointing down
res = grasps.force_closure_grasp(hand, center=(0.0, y), half_width=r, obj="ball",
                                 depth=0.012, stiffness=400.0, damping=6.0, lift=0.03)
print(f"held: {res.held}, peak force {res.peak_force:.2f} N, "
      f"ball moved {res.object_shift[1] * 1e3:+.2f} mm relative to the hand during the lift")
