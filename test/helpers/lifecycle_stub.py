"""A lifecycle node for the supervisor's tests: NAME [DEACTIVATE_DELAY_S]. It prints each
transition; its deactivate answers DEACTIVATE_DELAY_S late (a node busy when the graph goes
down)."""
import sys
import time

import rclpy
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
from rclpy.lifecycle import LifecycleNode, TransitionCallbackReturn

args = rclpy.utilities.remove_ros_args(sys.argv)
name, delay = args[1], float(args[2]) if len(args) > 2 else 0.0


class Stub(LifecycleNode):
    def on_configure(self, state):
        print(f"{name} configured", flush=True)
        return TransitionCallbackReturn.SUCCESS

    def on_activate(self, state):
        print(f"{name} activated", flush=True)
        return super().on_activate(state)

    def on_deactivate(self, state):
        time.sleep(delay)
        print(f"{name} deactivated", flush=True)
        return super().on_deactivate(state)


rclpy.init(args=sys.argv)
node = Stub(name)
executor = SingleThreadedExecutor()
executor.add_node(node)
try:
    executor.spin()
except (KeyboardInterrupt, ExternalShutdownException):
    pass
finally:
    node.destroy_node()
    rclpy.try_shutdown()
