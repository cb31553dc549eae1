"""Smack-and-snatch: grasp a ball from a table whose height the controller is not told.

    python examples/grasp_smack_and_snatch.py

The fingers wait with zero stiffness; the hand comes down at 0.3 m/s and goes straight back up.
When the table pushes a fingertip 4 mm, the trigger -- running in the finger's controller, as on
the MCU -- switches it to a grasp.
"""

import qddhand as qh
from qddhand import grasps

for table_top in (0.0, 0.005, 0.010):  # three table heights, same script
    r = 0.015
    hand = qh.Hand.simulated(world="mujoco", objects=[qh.world.ball(r, 0.02).at(0.0, 0.15 - table_top - r)],
                             table=qh.world.Table(table_top), hand_pose=(0.0, 0.15, 3.141592653589793))
    res = grasps.smack_and_snatch(hand, obj="ball", stroke=0.038, spread=0.027, stiffness=200.0,
                                  speed=0.3, rise=0.0, close=0.0)
    print(f"table at {table_top * 1e3:4.1f} mm: held {res.held}, trigger "
          f"{res.time_to_trigger * 1e3:.0f} ms after first contact, peak force {res.peak_force:.1f} N")
