"""What every node shares: the managed lifecycle, config dataclasses as ROS parameters,
diagnostics, and a main() that exits cleanly on Ctrl-C / SIGTERM."""
from __future__ import annotations

import dataclasses
import faulthandler
import math
import signal
import sys
import traceback

import rclpy
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from rclpy.executors import ExternalShutdownException, MultiThreadedExecutor, SingleThreadedExecutor
from rclpy.lifecycle import LifecycleNode, TransitionCallbackReturn
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy
from rclpy.signals import SignalHandlerOptions

from glocdiff_ros.core.errors import GlocDiffError


# -- parameters ---------------------------------------------------------------------------
def declare_config(node: Node, cls, prefix: str = ""):
    """Declare one ROS parameter per dataclass field (defaults from the dataclass), and
    return the dataclass filled from the parameters. The params YAML mirrors the fields."""
    values = {}
    for f in dataclasses.fields(cls):
        default = f.default if f.default is not dataclasses.MISSING else f.default_factory()
        name = prefix + f.name
        if node.has_parameter(name):     # configured again after a cleanup
            value = node.get_parameter(name).value
        else:
            value = node.declare_parameter(name, list(default) if isinstance(default, tuple) else default).value
        if isinstance(default, tuple):
            value = tuple(value)
        elif isinstance(default, float) and isinstance(value, int):
            value = float(value)
        values[f.name] = value
    return cls(**values)


def _latched(qos_profile) -> bool:
    return getattr(qos_profile, "durability", None) == DurabilityPolicy.TRANSIENT_LOCAL


# -- managed, guarded nodes ---------------------------------------------------------------
class GuardedNode(LifecycleNode):
    """A managed (lifecycle) node whose callbacks never kill the process.

    Lifecycle, as Nav2's nodes: the subclass's `configure()` reads its parameters and creates
    its publishers, subscriptions, timers and services (on the configure transition); active,
    its callbacks and timers run and its publishers publish; inactive, streamed messages are
    dropped and nothing is published but latched state (a latched topic is sent once: the floor
    plan, the goal and /tf_static are published and heard from configure on). On deactivation
    the subclass's `deactivate()` runs first, while the publishers still work (the controller
    publishes zero there); cleanup destroys what configure made, after the subclass's
    `cleanup()` (threads, devices). With the parameter `autostart` (default true) the
    node configures and activates itself; `glocdiff bringup` sets it false for the nodes its
    lifecycle manager brings up in order (the graph file's `lifecycle:`).

    Guarded: a message whose header names another frame than the topic's (`frames=`) is
    refused, and an exception in a callback drops that message; both are named in a warning, at
    most one per topic every `warn_period` seconds (with the count since the last). A robot's
    stack must outlive a malformed message; the fuzzer (`glocdiff fuzz`) checks that it does."""

    warn_period = 5.0

    def __init__(self, *args, **kwargs):
        super().__init__(*args, **kwargs)
        self._refused: dict = {}                      # topic -> [count since the last warning, last time]
        self._active = False
        self._made = None                             # entities configure created (None: not configuring)
        self._configured: list = []
        self._configure_error = None
        self._autostart = bool(self.declare_parameter("autostart", True).value)
        if self._autostart:
            self.trigger_configure()
            if self._configure_error is not None:
                raise self._configure_error
            self.trigger_activate()

    # the subclass's part
    def configure(self):
        pass

    def deactivate(self):
        pass

    def cleanup(self):
        pass

    @property
    def is_active(self) -> bool:
        return self._active

    # -- transitions -----------------------------------------------------------------------
    def on_configure(self, state) -> TransitionCallbackReturn:
        self._made, self._configure_error = [], None
        try:
            self.configure()
        except Exception as e:  # noqa: BLE001 - a node that cannot configure says why and stays unconfigured
            self._configure_error = e
            if self._autostart:
                pass                     # raised from the constructor: run_node says why
            elif isinstance(e, GlocDiffError):
                self.get_logger().error(f"cannot configure: {e}")
            else:
                self.get_logger().error(f"cannot configure: {type(e).__name__}: {e}\n{traceback.format_exc()}")
            self._configured, self._made = self._made, None
            self._destroy_configured()
            return TransitionCallbackReturn.FAILURE
        self._configured, self._made = self._made, None
        return TransitionCallbackReturn.SUCCESS

    def on_activate(self, state) -> TransitionCallbackReturn:
        result = super().on_activate(state)        # the lifecycle publishers publish from here on
        self._active = result == TransitionCallbackReturn.SUCCESS
        return result

    def on_deactivate(self, state) -> TransitionCallbackReturn:
        try:
            self.deactivate()
        except Exception as e:  # noqa: BLE001 - deactivating must not fail on the subclass's part
            self.get_logger().error(f"deactivate: {type(e).__name__}: {e}")
        self._active = False
        return super().on_deactivate(state)

    def on_cleanup(self, state) -> TransitionCallbackReturn:
        self._cleanup()
        return TransitionCallbackReturn.SUCCESS

    def on_shutdown(self, state) -> TransitionCallbackReturn:
        if self._active:
            self.on_deactivate(state)
        self._cleanup()
        return TransitionCallbackReturn.SUCCESS

    def on_error(self, state) -> TransitionCallbackReturn:
        self._active = False
        self._cleanup()
        return TransitionCallbackReturn.SUCCESS

    def _cleanup(self):
        if self._configured:
            try:
                self.cleanup()
            except Exception as e:  # noqa: BLE001 - what configure made is destroyed regardless
                self.get_logger().error(f"cleanup: {type(e).__name__}: {e}")
        self._destroy_configured()

    def _destroy_configured(self):
        for kind, entity in reversed(self._configured):
            try:
                if kind == "publisher":
                    self.destroy_lifecycle_publisher(entity)
                elif kind == "waitable":
                    entity.destroy()
                else:
                    getattr(self, f"destroy_{kind}")(entity)
            except Exception:  # noqa: BLE001 - already gone with the node
                pass
        self._configured = []

    def destroy_node(self):
        if self._configured:
            self._active = False
            self._cleanup()
        return super().destroy_node()

    @property
    def _configuring(self) -> bool:
        return getattr(self, "_made", None) is not None   # rclpy's Node makes its own entities before ours exist

    def _track(self, kind, entity):
        if self._configuring:
            self._made.append((kind, entity))
        return entity

    def own(self, entity):
        """An entity made outside create_* (an ActionServer, ActionClient): destroyed on cleanup."""
        return self._track("waitable", entity)

    # -- entities: made by configure, gated by the state -----------------------------------
    def create_publisher(self, msg_type, topic, qos_profile, **kwargs):
        if not self._configuring:      # rclpy's own (parameter events): always on
            return super().create_publisher(msg_type, topic, qos_profile, **kwargs)
        if _latched(qos_profile):      # state, sent once (the floor plan, /tf_static): on from configure
            return self._track("publisher", super().create_publisher(msg_type, topic, qos_profile, **kwargs))
        return self._track("publisher", self.create_lifecycle_publisher(msg_type, topic, qos_profile, **kwargs))

    def create_timer(self, timer_period_sec, callback, *args, **kwargs):
        if not self._configuring:      # made at run time (a sleep): not gated, its maker destroys it
            return super().create_timer(timer_period_sec, callback, *args, **kwargs)

        def gated():
            if self._active:
                return callback()
            return None

        return self._track("timer", super().create_timer(timer_period_sec, gated, *args, **kwargs))

    def create_client(self, *args, **kwargs):
        return self._track("client", super().create_client(*args, **kwargs))

    def warn_limited(self, topic: str, why: str, level: str = "warn"):
        """Log `topic: why` at most once every warn_period s per topic, with the count since."""
        import time

        entry = self._refused.setdefault(topic, [0, -math.inf])
        entry[0] += 1
        now = time.monotonic()
        if now - entry[1] >= self.warn_period:
            more = f" (and {entry[0] - 1} more since the last warning)" if entry[0] > 1 else ""
            if level == "error":     # rclpy: one severity per call site
                self.get_logger().error(f"{topic}: {why}{more}")
            else:
                self.get_logger().warning(f"{topic}: {why}{more}")
            entry[:] = [0, now]

    def create_subscription(self, msg_type, topic, callback, qos_profile, *, frames=None, **kwargs):
        if not hasattr(self, "_made"):   # rclpy's own, made before ours exist (/clock for sim time): always on
            return super().create_subscription(msg_type, topic, callback, qos_profile, **kwargs)
        # a latched input (the floor plan, the goal) is state and is sent once: kept while
        # inactive; a stream is dropped until the node is active
        latched = _latched(qos_profile)

        def guarded(msg, *info):
            if not (self._active or latched):
                return None
            if frames is not None and msg.header.frame_id not in frames:
                self.warn_limited(f"{topic} (frame)", f"refusing a message in frame {msg.header.frame_id[:40]!r}, not "
                                    + " or ".join(repr(f) for f in frames))
                return None
            try:
                return callback(msg, *info)
            except GlocDiffError as e:
                self.warn_limited(f"{topic} (refused)", f"refusing a message: {e}")
            except Exception as e:  # noqa: BLE001 - a malformed message must not end the node
                self.warn_limited(f"{topic} (error)", f"dropped a message that raised {type(e).__name__}: {str(e)[:200]}", "error")
            return None

        return self._track("subscription", super().create_subscription(msg_type, topic, guarded, qos_profile, **kwargs))

    def create_service(self, srv_type, srv_name, callback, **kwargs):
        def guarded(request, response):
            try:
                return callback(request, response)
            except Exception as e:  # noqa: BLE001 - a malformed request must not end the node
                self.warn_limited(srv_name, f"a request raised {type(e).__name__}: {str(e)[:200]}", "error")
                return response

        return self._track("service", super().create_service(srv_type, srv_name, guarded, **kwargs))


# -- diagnostics --------------------------------------------------------------------------
class Diagnostics:
    """A DiagnosticArray on /diagnostics once a second: level, message and key values."""

    OK, WARN, ERROR = DiagnosticStatus.OK, DiagnosticStatus.WARN, DiagnosticStatus.ERROR

    def __init__(self, node: Node, period: float = 1.0):
        self._node = node
        self._pub = node.create_publisher(DiagnosticArray, "/diagnostics", 10)
        self.level, self.message, self.values = self.OK, "starting", {}
        node.create_timer(period, self.publish)

    def set(self, level, message: str, **values):
        self.level, self.message = level, message
        self.values.update({k: str(v) for k, v in values.items()})

    def publish(self):
        msg = DiagnosticArray()
        msg.header.stamp = self._node.get_clock().now().to_msg()
        status = DiagnosticStatus(level=self.level, name=self._node.get_fully_qualified_name(),
                                  message=self.message, hardware_id="glocdiff")
        status.values = [KeyValue(key=k, value=v) for k, v in list(self.values.items())]   # set from threads too
        msg.status = [status]
        self._pub.publish(msg)


class BackgroundSpinner:
    """Spin an executor in a thread; stop() joins it before anything is shut down (a context
    shut down under a spinning executor aborts the process)."""

    def __init__(self, executor):
        import threading

        self.executor = executor
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, daemon=True)
        self._thread.start()

    def _run(self):
        import traceback

        from rclpy.exceptions import InvalidHandle
        from rclpy.executors import ExternalShutdownException, ShutdownException

        while not self._stop.is_set():
            try:
                self.executor.spin_once(timeout_sec=0.05)
            except (ExternalShutdownException, ShutdownException):
                return
            except InvalidHandle:
                # an entity destroyed by another thread while the executor built its wait set
                # (a one-shot subscription that got its message): the next spin leaves it out
                continue
            except Exception:  # noqa: BLE001 - a callback's error is shown, and the others still run
                traceback.print_exc()

    def stop(self):
        self._stop.set()
        self._thread.join(timeout=5.0)


# -- process ------------------------------------------------------------------------------
def _interrupt(signum, frame):
    raise KeyboardInterrupt


def run_node(node_factory, args=None, threads: int = 1) -> int:
    """Create the node and spin it. Returns 0 on Ctrl-C / SIGTERM; bad configuration
    (GlocDiffError) is one logged line and exit 2, anything else a traceback and exit 1.

    rclpy's own signal handler would invalidate the context while executor threads still
    run callbacks (publish errors, sometimes an abort); we turn SIGINT and SIGTERM into
    KeyboardInterrupt instead and shut down in order: executor, node, context.

    threads=1 (the default) spins a SingleThreadedExecutor: rclpy 7.1's MultiThreadedExecutor
    busy-waits on ready entities (100% of a core with /clock at 100 Hz, measured here), so
    nodes keep slow work off the executor in threads of their own instead."""
    return run_nodes([node_factory], args, threads)


def _raised_taking_a_message(error: BaseException) -> bool:
    tb = error.__traceback__
    while tb is not None:
        if tb.tb_frame.f_code.co_name == "_take_subscription":
            return True
        tb = tb.tb_next
    return False


def _release_after_failed_take(error: BaseException) -> bool:
    """rclpy's executor (7.1) claims the subscription's callback group and takes it off the
    wait list before it takes the message; a take that raises leaves both so, and the node
    would hear nothing more. Undo that; False when the executor's frame is not found."""
    tb = error.__traceback__
    while tb is not None:
        frame = tb.tb_frame
        if frame.f_code.co_name == "handler" and "entity" in frame.f_locals:
            entity, gc = frame.f_locals["entity"], frame.f_locals.get("gc")
            entity._executor_event = False
            entity.callback_group.ending_execution(entity)
            if gc is not None:
                gc.trigger()
            return True
        tb = tb.tb_next
    return False


def _spin(executor, nodes):
    """executor.spin(), except that a message rclpy cannot take (its conversion to Python
    fails: seen with malformed messages on the wire) is dropped with a warning, at most one
    every 5 s, and the subscription goes on, instead of ending the process."""
    import time

    dropped, last = 0, -math.inf
    while executor.context.ok():
        try:
            executor.spin_once(timeout_sec=0.5)
        except ExternalShutdownException:
            return                                      # the context was shut down: done
        except Exception as e:  # noqa: BLE001 - only what taking a message raised is dropped
            if not (_raised_taking_a_message(e) and _release_after_failed_take(e)):
                raise
            dropped += 1
            if time.monotonic() - last >= 5.0:
                nodes[0].get_logger().warning(f"dropped {dropped} message(s) that could not be taken: "
                                              f"{type(e).__name__}: {str(e)[:120]}")
                dropped, last = 0, time.monotonic()


def run_nodes(node_factories, args=None, threads: int = 1) -> int:
    """run_node for several nodes on one executor in this process (the one-process container);
    each factory makes one node."""
    signal.signal(signal.SIGTERM, _interrupt)
    signal.signal(signal.SIGINT, _interrupt)
    faulthandler.register(signal.SIGUSR1, all_threads=True)   # `kill -USR1 <pid>`: where is a hung node?
    rclpy.init(args=args if args is not None else sys.argv, signal_handler_options=SignalHandlerOptions.NO)
    nodes, executor = [], None
    code = 0
    try:
        executor = SingleThreadedExecutor() if threads <= 1 else MultiThreadedExecutor(num_threads=threads)
        for factory in node_factories:
            nodes.append(factory())
            executor.add_node(nodes[-1])
        _spin(executor, nodes)
    except (KeyboardInterrupt, ExternalShutdownException):
        code = 0
    except GlocDiffError as e:
        print(f"[FATAL] {e}", file=sys.stderr, flush=True)
        code = 2
    except Exception:  # noqa: BLE001 - the process must say why it died
        traceback.print_exc()
        code = 1
    finally:
        signal.signal(signal.SIGINT, signal.SIG_IGN)   # a second Ctrl-C must not cut the shutdown short
        signal.signal(signal.SIGTERM, signal.SIG_IGN)
        steps = [lambda: executor and executor.shutdown(timeout_sec=2.0)]
        steps += [lambda n=n: n.destroy_node() for n in reversed(nodes)]
        for step in steps + [rclpy.try_shutdown]:
            try:
                step()
            except Exception:  # noqa: BLE001 - shutting down; nothing left to save
                pass
    return code
