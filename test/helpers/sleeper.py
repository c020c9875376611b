"""Test process for the supervisor: prints, then sleeps, exits with a code, ignores SIGINT, or
takes a second to shut down."""
import signal
import sys
import time

mode = sys.argv[1]
# as a ROS node does (rclpy installs its own handler): Ctrl-C interrupts it even when it was
# started from a shell that ignores SIGINT (a background job's children inherit SIG_IGN)
signal.signal(signal.SIGINT, signal.default_int_handler)
print(f"sleeper {mode} up", flush=True)
if mode == "exit":
    time.sleep(float(sys.argv[3]) if len(sys.argv) > 3 else 0.3)
    sys.exit(int(sys.argv[2]))
if mode == "stubborn":
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    signal.signal(signal.SIGTERM, signal.SIG_IGN)
try:
    while True:
        time.sleep(0.05)
except KeyboardInterrupt:
    print("sleeper interrupted", flush=True)
    if mode == "slow-shutdown":   # a node whose shutdown takes a while: a second SIGINT would cut it short
        time.sleep(1.0)
        print("sleeper shut down", flush=True)
    sys.exit(0)
