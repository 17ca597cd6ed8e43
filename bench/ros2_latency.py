"""ROS 2 latency: from a sonar's `sensor_msgs/Range` (its header stamp) to the 10 Hz tick that reads it.

`shelterbot ros2-sim` runs in its own process on a test-only domain (localhost discovery); this
process reads it through `--hal ros2`'s HAL at the mission's tick rate. The figure is the age of
the reading a tick gets; the baseline, measured in the same run, is DDS's own delivery time (stamp
to arrival), which no tick loop can beat. The last line is one JSON object.
"""

from __future__ import annotations

import argparse
import json
import os
import signal
import subprocess
import sys

import numpy as np


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--quick", action="store_true", help="10 s of ticks instead of 60")
    parser.add_argument("--domain", type=int, default=87, help="the test-only ROS_DOMAIN_ID")
    args = parser.parse_args()
    seconds = 10.0 if args.quick else 60.0
    os.environ.update(ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST", ROS_LOCALHOST_ONLY="1", ROS_DOMAIN_ID=str(args.domain))

    from shelterbot.hal.profiles import load_profile
    from shelterbot.hal.ros2_backend import make_ros2_hal

    server = subprocess.Popen(
        [sys.executable, "-m", "shelterbot.tools.cli", "ros2-sim", "--seed", "1", "--duration", str(seconds + 60)],
        stdout=subprocess.PIPE,
        text=True,
    )
    try:
        server.stdout.readline()
        hal = make_ros2_hal("ros2", load_profile("rss2015"))
        link, clock = hal.link, hal.clock
        topic = link.spec.topics.sonar_prefix + "front_left"
        tick_age, delivery = [], []
        seen = -1
        start = clock.now()
        tick = 0
        while clock.now() - start < seconds:
            tick += 1
            clock.sleep_until(start + tick * 0.1)
            hal.devices["sonars"].read()
            entry = link.latest[topic]
            tick_age.append(clock.now() - entry.t)
            if entry.seq != seen:
                seen = entry.seq
                delivery.append(entry.arrived - entry.t)
        hal.close()
    finally:
        server.send_signal(signal.SIGINT)
        server.wait(timeout=20)
    age_ms, base_ms = np.array(tick_age) * 1000, np.array(delivery) * 1000
    result = {
        "ticks": len(age_ms),
        "sonar_to_tick_median_ms": round(float(np.median(age_ms)), 2),
        "sonar_to_tick_p95_ms": round(float(np.percentile(age_ms, 95)), 2),
        "baseline_delivery_median_ms": round(float(np.median(base_ms)), 2),
        "baseline_delivery_p95_ms": round(float(np.percentile(base_ms, 95)), 2),
        "ratio_median": round(float(np.median(age_ms) / max(np.median(base_ms), 1e-3)), 1),
        "rates": "sonars published at 20 Hz, ticks at 10 Hz: half a 50 ms period is the expected median",
    }
    print(f"sonar message to the tick that reads it: median {result['sonar_to_tick_median_ms']} ms, "
          f"p95 {result['sonar_to_tick_p95_ms']} ms over {result['ticks']} ticks")  # fmt: skip
    print(f"baseline, DDS delivery (stamp to arrival): median {result['baseline_delivery_median_ms']} ms, "
          f"p95 {result['baseline_delivery_p95_ms']} ms")  # fmt: skip
    print(json.dumps(result))


if __name__ == "__main__":
    main()
