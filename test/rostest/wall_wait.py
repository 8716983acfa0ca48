"""Shared by the rostest checkers: wait on the wall clock for replayed messages."""

import time

import rospy


def wait_until(lock, done, timeout: float, settle: float = 1.0) -> None:
    """Poll ``done()`` (called under ``lock``) until it is true, ``timeout`` s pass or ROS shuts down,
    then wait ``settle`` s more so late duplicates show up. Wall clock: with /use_sim_time the ROS
    clock stands still until the bag plays."""
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline and not rospy.is_shutdown():
        with lock:
            if done():
                break
        time.sleep(0.1)
    time.sleep(settle)
