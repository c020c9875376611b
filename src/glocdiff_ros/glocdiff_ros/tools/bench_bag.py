"""`glocdiff bench bag`: record and play throughput with 96x96 RGB images on one core each.
A publisher process sends images at --rate Hz for --seconds; the recorder (a separate
process) writes what it gets; then play publishes the bag as fast as it can (--rate 1000)
to a counting subscriber. Target: >= 200 messages/s each. Last line: JSON."""
from __future__ import annotations

import argparse
import json
import subprocess
import sys
import tempfile
import time
from pathlib import Path

PUBLISHER = r'''
import sys, time, numpy as np, rclpy
from sensor_msgs.msg import Image
from glocdiff_ros.ros.conversions import image_to_msg, sec_to_stamp
rate, seconds = float(sys.argv[1]), float(sys.argv[2])
rclpy.init(); n = rclpy.create_node("bench_image_publisher")
pub = n.create_publisher(Image, "/bench/image", 50)
img = np.random.default_rng(0).integers(0, 255, (96, 96, 3), dtype=np.uint8)
deadline = time.monotonic() + 20
while pub.get_subscription_count() == 0 and time.monotonic() < deadline:
    rclpy.spin_once(n, timeout_sec=0.05)
time.sleep(1.0)
t0 = time.monotonic(); k = 0
while time.monotonic() - t0 < seconds:
    pub.publish(image_to_msg(img, "rgb8", sec_to_stamp(k / rate), "cam")); k += 1
    time.sleep(max(0.0, t0 + k / rate - time.monotonic()))
print(k, flush=True)
'''


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="glocdiff bench bag", description=__doc__)
    ap.add_argument("--rate", type=float, default=300.0)
    ap.add_argument("--seconds", type=float, default=10.0)
    args = ap.parse_args(argv)

    from glocdiff_ros.bag import BagReader
    from glocdiff_ros.tools.bringup import DomainLease, child_env

    lease = DomainLease()
    env = child_env(lease.domain_id)
    with tempfile.TemporaryDirectory() as tmp:
        bag = Path(tmp) / "bench"
        rec = subprocess.Popen(["taskset", "-c", "0", sys.executable, "-m", "glocdiff_ros", "bag", "record", str(bag),
                                "/bench/image", "--discovery-timeout", "30"], env=env, stdout=subprocess.PIPE,
                               stderr=subprocess.STDOUT, text=True)
        pub = subprocess.run(["taskset", "-c", "1", sys.executable, "-c", PUBLISHER, str(args.rate), str(args.seconds)],
                             env=env, capture_output=True, text=True, timeout=120)
        sent = int(pub.stdout.strip().split()[-1])
        time.sleep(1.0)
        rec.send_signal(__import__("signal").SIGINT)
        rec.communicate(timeout=30)
        msgs = list(BagReader(bag).messages())
        span = (msgs[-1].log_time_ns - msgs[0].log_time_ns) / 1e9 if len(msgs) > 1 else float("nan")
        record_rate = (len(msgs) - 1) / span if span > 0 else 0.0
        counter = ("import sys, time, rclpy\nfrom sensor_msgs.msg import Image\nrclpy.init(); n = rclpy.create_node('c')\n"
                   "got = []\nn.create_subscription(Image, '/bench/image', lambda m: got.append(time.monotonic()), 1000)\n"
                   "end = time.monotonic() + float(sys.argv[1])\n"
                   "while time.monotonic() < end and (not got or time.monotonic() - got[-1] < 2.0):\n"
                   "    rclpy.spin_once(n, timeout_sec=0.01)\n"
                   "print(len(got), (got[-1] - got[0]) if len(got) > 1 else 0.0, flush=True)\n")
        sub = subprocess.Popen(["taskset", "-c", "1", sys.executable, "-c", counter, "120"], env=env,
                               stdout=subprocess.PIPE, text=True)
        time.sleep(2.0)
        t0 = time.monotonic()
        subprocess.run(["taskset", "-c", "0", sys.executable, "-m", "glocdiff_ros", "bag", "play", str(bag), "--rate",
                        "1000", "--wait-subscribers", "10"], env=env, capture_output=True, text=True, timeout=300)
        play_wall = time.monotonic() - t0
        got, got_span = sub.communicate(timeout=60)[0].split()
        got, got_span = int(got), float(got_span)
    lease.release()
    play_rate = (got - 1) / got_span if got_span > 0 else 0.0
    print(f"record: {len(msgs)} of {sent} images written, {record_rate:.0f} msg/s | play: {got} received, "
          f"{play_rate:.0f} msg/s ({play_wall:.1f} s wall incl. start-up)")
    print(json.dumps({"record_msgs_per_s": round(record_rate, 1), "recorded": len(msgs), "sent": sent,
                      "play_msgs_per_s": round(play_rate, 1), "played_received": got}))
    return 0
