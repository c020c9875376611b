"""`glocdiff bringup <graph.yaml>`: start a node graph as separate processes.

ros2 launch is not installable from the wheels, so this small supervisor does its job: one
process per node with its params files, log lines prefixed with the node name, and one
shutdown path (Ctrl-C, SIGTERM, or a node exiting non-zero stops all, SIGINT first, then
SIGTERM, then SIGKILL). Tests start their graphs through the same ProcessGraph.

Graph file:
    use_sim_time: true            # optional, passed to every node
    nodes:
      - name: planner_node        # log prefix and the ROS node name (params files key on it)
        executable: planner_node  # found as <prefix>/lib/glocdiff_ros/<exe>, like ros2 run
        params: [planner.yaml]    # relative to the graph file
        parameters: {publish_rate: 5.0}   # inline overrides
        exit_on_done: false       # true: when it exits 0, stop the graph and return 0
        respawn: false            # true: started again when it exits (respawn_delay s later)
      - name: helper
        command: [python, helper.py]      # instead of executable: any command
    lifecycle:                    # optional: the lifecycle manager (nav2_lifecycle_manager's job)
      nodes: [planner_node]       # managed nodes, brought up in this order
      heartbeat_period: 0.5       # s between GetState calls to each active node
      heartbeat_timeout: 4.0      # s without an answer: the node has failed (Nav2's bond_timeout)
      transition_timeout: 60.0    # s for one configure or activate

With `lifecycle:`, `glocdiff bringup` starts the managed nodes with autostart false, configures
and activates them in order, and watches them. When one dies or stops answering, the others
are deactivated in reverse order (the controller publishes zero, the navigator ends its goal
with DEACTIVATED); one with `respawn: true` is started again (a frozen one killed first),
brought back to active, and the others are activated again; one without stops the graph.
Ctrl-C deactivates them all, in reverse order, before the processes are stopped.
"""
from __future__ import annotations

import contextlib
import dataclasses
import fcntl
import os
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import yaml

from glocdiff_ros.core.errors import GlocDiffError

PACKAGE = "glocdiff_ros"


class GraphError(GlocDiffError):
    """A graph file that cannot be started; the message names the file and the entry."""


@dataclasses.dataclass
class NodeSpec:
    name: str
    argv: list
    exit_on_done: bool = False
    nodes: tuple = ()          # the ROS nodes the process runs, where not just `name` (the container)
    respawn: bool = False      # restarted when it exits (Nav2's respawn), respawn_delay s later
    respawn_delay: float = 1.0
    managed: bool = False      # brought up and watched by the lifecycle manager


def node_names(specs) -> list[str]:
    """The ROS node names a list of specs brings up (what wait_for_graph waits for)."""
    return [n for s in specs for n in (s.nodes or (s.name,))]


def find_executable(executable: str, package: str = PACKAGE) -> str:
    """<prefix>/lib/<package>/<executable> on AMENT_PREFIX_PATH, as `ros2 run` looks it up."""
    for prefix in filter(None, os.environ.get("AMENT_PREFIX_PATH", "").split(os.pathsep)):
        candidate = Path(prefix) / "lib" / package / executable
        if candidate.is_file() and os.access(candidate, os.X_OK):
            return str(candidate)
    raise GraphError(f"executable '{executable}' of package '{package}' not found under AMENT_PREFIX_PATH "
                     "(run `make setup` and `source env.sh`)")


def _format_value(v) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, (list, tuple)):
        return "[" + ",".join(_format_value(x) for x in v) + "]"
    if isinstance(v, str):
        return v if v else "''"
    return repr(v)


def node_argv(entry: dict, base: Path, use_sim_time=None, where: str = "") -> list:
    """Command line of one graph entry."""
    if "command" in entry:
        argv = [str(a) for a in entry["command"]]
    elif "executable" in entry:
        argv = [find_executable(entry["executable"], entry.get("package", PACKAGE))]
    else:
        raise GraphError(f"{where}: needs 'executable' or 'command'")
    argv += [str(a) for a in entry.get("args", [])]
    ros_args = []
    for p in entry.get("params", []) or []:
        path = Path(p) if os.path.isabs(p) else base / p
        if not path.is_file():
            raise GraphError(f"{where}: params file not found: {path}")
        ros_args += ["--params-file", str(path)]
    if "executable" in entry:  # the entry's name is the node's name, as launch_ros does it
        ros_args += ["-r", f"__node:={entry['name']}"]
    params = dict(entry.get("parameters", {}) or {})
    if use_sim_time is not None and "use_sim_time" not in params:
        params["use_sim_time"] = bool(use_sim_time)
    for k, v in params.items():
        ros_args += ["-p", f"{k}:={_format_value(v)}"]
    for src, dst in (entry.get("remappings", {}) or {}).items():
        ros_args += ["-r", f"{src}:={dst}"]
    if ros_args:
        argv += ["--ros-args"] + ros_args
    return argv


GRAPH_KEYS = ("nodes", "use_sim_time", "lifecycle")
LIFECYCLE_KEYS = ("nodes", "heartbeat_period", "heartbeat_timeout", "transition_timeout")
NODE_KEYS = ("name", "executable", "package", "command", "args", "params", "parameters", "remappings", "exit_on_done",
             "respawn", "respawn_delay")


def _unknown_keys(given, known, where: str):
    """A misspelt key would be ignored silently (a node without its parameters): name it."""
    import difflib

    for key in given:
        if key not in known:
            close = difflib.get_close_matches(str(key), known, n=1)
            hint = f" (did you mean '{close[0]}'?)" if close else f" (known: {', '.join(known)})"
            raise GraphError(f"{where}: unknown key '{key}'{hint}")


def graph_nodes(path, overrides: dict | None = None) -> tuple[list[dict], dict]:
    """The graph file's node entries, checked, with params paths made absolute, overrides
    ({node_name: {param: value}}) merged and use_sim_time applied. Shared by the supervisor
    and the ROS 2 launch file. Returns (entries, graph-level document)."""
    path = Path(path).absolute()
    if not path.is_file():
        raise GraphError(f"{path}: graph file not found")
    try:
        doc = yaml.safe_load(path.read_text()) or {}
    except yaml.YAMLError as e:
        raise GraphError(f"{path}: not valid YAML ({e})") from None
    if not isinstance(doc, dict):
        raise GraphError(f"{path}: a graph file is a mapping with a 'nodes' list")
    _unknown_keys(doc, GRAPH_KEYS, str(path))
    entries = doc.get("nodes")
    if not isinstance(entries, list) or not entries:
        raise GraphError(f"{path}: needs a non-empty 'nodes' list")
    out, names = [], set()
    for i, entry in enumerate(entries):
        where = f"{path}: nodes[{i}]"
        if not isinstance(entry, dict) or "name" not in entry:
            raise GraphError(f"{where}: each node needs a 'name'")
        _unknown_keys(entry, NODE_KEYS, f"{where} ({entry['name']})")
        if entry["name"] in names:
            raise GraphError(f"{where}: duplicate node name '{entry['name']}'")
        if "executable" not in entry and "command" not in entry:
            raise GraphError(f"{where}: needs 'executable' or 'command'")
        names.add(entry["name"])
        entry = dict(entry)
        params = []
        for p in entry.get("params", []) or []:
            full = Path(p) if os.path.isabs(p) else path.parent / p
            if not full.is_file():
                raise GraphError(f"{where}: params file not found: {full}")
            params.append(str(full))
        entry["params"] = params
        inline = dict(entry.get("parameters", {}) or {})
        if overrides and entry["name"] in overrides:
            inline.update(overrides[entry["name"]])
        if doc.get("use_sim_time") is not None and "use_sim_time" not in inline:
            inline["use_sim_time"] = bool(doc["use_sim_time"])
        entry["parameters"] = inline
        entry["where"] = where
        out.append(entry)
    lifecycle = doc.get("lifecycle")
    if lifecycle is not None:
        where = f"{path}: lifecycle"
        if not isinstance(lifecycle, dict):
            raise GraphError(f"{where}: a mapping with a 'nodes' list")
        _unknown_keys(lifecycle, LIFECYCLE_KEYS, where)
        managed = lifecycle.get("nodes")
        if not isinstance(managed, list) or not managed:
            raise GraphError(f"{where}: needs a non-empty 'nodes' list")
        for name in managed:
            if name not in names:
                raise GraphError(f"{where}: '{name}' is not a node of the graph")
        for key in LIFECYCLE_KEYS[1:]:
            if key in lifecycle and not (isinstance(lifecycle[key], (int, float)) and lifecycle[key] > 0):
                raise GraphError(f"{where}: {key} must be a number > 0, got {lifecycle[key]!r}")
    return out, doc


def lifecycle_options(path) -> dict:
    """The graph file's `lifecycle:` (checked by graph_nodes), {} without one."""
    _, doc = graph_nodes(path)
    return dict(doc.get("lifecycle") or {})


def load_graph(path, overrides: dict | None = None, one_process: bool = False, manage: bool = False) -> list[NodeSpec]:
    """Parse a graph file into NodeSpecs (command lines). one_process: this package's nodes
    become one spec, the container (tools/container.py) running them all on one executor;
    other entries (commands) stay processes of their own. manage: the nodes of the file's
    `lifecycle:` start unconfigured (autostart false) for run_graph's lifecycle manager;
    without it (and in the container) every node configures and activates itself."""
    import json

    from glocdiff_ros.tools.container import contained

    entries, doc = graph_nodes(path, overrides)
    inside = {e["name"] for e in contained(entries)} if one_process else set()
    managed = set((doc.get("lifecycle") or {}).get("nodes", [])) if manage and not one_process else set()
    for e in entries:
        if e["name"] in managed:
            e["parameters"] = {**e["parameters"], "autostart": False}
    specs = [NodeSpec(e["name"], node_argv(e, Path(path).parent, None, e["where"]), bool(e.get("exit_on_done", False)),
                      respawn=bool(e.get("respawn", False)), respawn_delay=float(e.get("respawn_delay", 1.0)),
                      managed=e["name"] in managed)
             for e in entries if e["name"] not in inside]
    if inside:
        specs.insert(0, NodeSpec("container", [sys.executable, "-m", "glocdiff_ros.tools.container", str(path),
                                               "--overrides", json.dumps(overrides or {})],
                                 nodes=tuple(e["name"] for e in entries if e["name"] in inside)))
    return specs


def child_env(domain_id: int | None = None, extra: dict | None = None) -> dict:
    env = dict(os.environ)
    env["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"  # never leave loopback
    env["PYTHONUNBUFFERED"] = "1"
    env.setdefault("RCUTILS_COLORIZED_OUTPUT", "0")
    if domain_id is not None:
        env["ROS_DOMAIN_ID"] = str(domain_id)
    if extra:
        env.update(extra)
    return env


class ProcessGraph:
    """Processes started together and stopped together; output prefixed by name."""

    def __init__(self, env: dict | None = None, out=None, prefix_width: int = 12):
        self.env = env or child_env()
        self.out = out or sys.stdout
        self.procs: dict[str, subprocess.Popen] = {}
        self.specs: dict[str, NodeSpec] = {}
        self.lines: dict[str, list[str]] = {}
        self._width = prefix_width
        self._threads: dict[str, threading.Thread] = {}
        self._print_lock = threading.Lock()

    def start(self, spec: NodeSpec) -> subprocess.Popen:
        if spec.name in self.procs and self.procs[spec.name].poll() is not None:   # a respawn
            self._threads[spec.name].join(timeout=1.0)
            del self.procs[spec.name]
        if spec.name in self.procs:
            raise GraphError(f"a process named '{spec.name}' is already running")
        proc = subprocess.Popen(spec.argv, env=self.env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
                                stdin=subprocess.DEVNULL, start_new_session=True, text=True, bufsize=1)
        self.procs[spec.name], self.specs[spec.name] = proc, spec
        self.lines.setdefault(spec.name, [])    # a respawned node keeps its earlier output
        t = threading.Thread(target=self._pump, args=(spec.name, proc), daemon=True)
        t.start()
        self._threads[spec.name] = t
        return proc

    def _pump(self, name, proc):
        tag = f"[{name}]".ljust(self._width + 2)
        for line in proc.stdout:
            line = line.rstrip("\n")
            self.lines[name].append(line)
            with self._print_lock:
                try:
                    print(f"{tag} {line}", file=self.out, flush=True)
                except ValueError:  # output closed at interpreter exit
                    return

    def output(self, name: str) -> str:
        return "\n".join(self.lines.get(name, []))

    def wait(self, name: str, timeout: float) -> int:
        """Wait for a process to exit and for its output to be read to the end; its code."""
        code = self.procs[name].wait(timeout)
        self._threads[name].join(timeout=5.0)
        return code

    def running(self) -> list[str]:
        return [n for n, p in self.procs.items() if p.poll() is None]

    def wait_any(self, poll: float = 0.05, should_stop=lambda: False):
        """Block until a process exits (-> (name, code)) or should_stop() (-> None)."""
        while True:
            for name, proc in self.procs.items():
                code = proc.poll()
                if code is not None and not getattr(proc, "_gd_seen", False):
                    proc._gd_seen = True
                    return name, code
            if should_stop() or not self.running():
                return None
            time.sleep(poll)

    def stop(self, name: str, timeout: float = 5.0, interrupted: bool = False) -> int | None:
        """SIGINT, then SIGTERM, then SIGKILL to the process group; returns the exit code.
        interrupted: its SIGINT is sent already (a second one would cut its shutdown short)."""
        proc = self.procs[name]
        for sig, wait in ((signal.SIGINT, timeout), (signal.SIGTERM, 3.0), (signal.SIGKILL, 3.0)):
            if proc.poll() is not None:
                break
            try:
                if not (interrupted and sig == signal.SIGINT):
                    os.killpg(proc.pid, sig)
            except ProcessLookupError:
                break
            try:
                proc.wait(wait)
            except subprocess.TimeoutExpired:
                continue
        try:  # stragglers of the group (a node's own children)
            os.killpg(proc.pid, signal.SIGKILL)
        except (ProcessLookupError, PermissionError):
            pass
        return proc.poll()

    def stop_all(self, timeout: float = 5.0):
        interrupted = set()
        for name in self.running():  # signal all first, so they shut down in parallel
            try:
                os.killpg(self.procs[name].pid, signal.SIGINT)
                interrupted.add(name)
            except ProcessLookupError:
                pass
        for name in list(self.procs):
            self.stop(name, timeout, interrupted=name in interrupted)
        for t in self._threads.values():
            t.join(timeout=1.0)


def run_graph(specs: list[NodeSpec], env: dict | None = None, lifecycle: dict | None = None) -> int:
    """Run until Ctrl-C/SIGTERM (-> 0), a node exits non-zero (-> its code), an exit_on_done
    node exits 0 (-> 0), or every node has exited (-> 0). A node with respawn is started again
    respawn_delay s after it exits, whatever its code. With managed specs, `lifecycle` (the
    graph file's `lifecycle:`) runs the lifecycle manager over them (see the module's doc)."""
    graph = ProcessGraph(env=env)
    stop = threading.Event()
    previous = {s: signal.signal(s, lambda *_: stop.set()) for s in (signal.SIGINT, signal.SIGTERM)}
    order = [n for n in (lifecycle or {}).get("nodes", []) if n in {s.name for s in specs if s.managed}]
    manager = _ManagerSession(graph.env, order, lifecycle or {}) if order else None
    code = 0

    def alive(name):
        return graph.procs[name].poll() is None

    try:
        for spec in specs:
            graph.start(spec)
        if manager:
            failed = manager.lm.bring_up(order, alive=alive)
            if failed:
                print(f"[bringup] {failed} could not be brought up; stopping the graph", file=sys.stderr, flush=True)
                return 2
            print(f"[bringup] lifecycle: {len(order)} nodes active", flush=True)
        frozen: list = []

        def should_stop():
            if manager and not frozen:
                frozen.extend(manager.lm.unresponsive())
            return stop.is_set() or bool(frozen)

        while True:
            event = graph.wait_any(poll=0.02, should_stop=should_stop)
            if event is None and frozen:       # a managed node stopped answering: killed, handled as dead
                name = frozen.pop(0)
                print(f"[bringup] {name} did not answer for {manager.lm.heartbeat_timeout:g} s; killing it",
                      file=sys.stderr, flush=True)
                manager.lm.forget(name)
                _kill(graph.procs[name])
                frozen.clear()
                continue
            if event is None:
                break
            name, rc = event
            spec = graph.specs[name]
            down, was_active = [], set()
            if manager:
                manager.lm.forget(name)
                was_active = set(manager.lm.active)
                down = manager.lm.take_down()
                if down:
                    print(f"[bringup] {name} exited with code {rc}; deactivated {', '.join(down)}", flush=True)
            if spec.respawn:
                print(f"[bringup] {name} exited with code {rc}; respawning in {spec.respawn_delay:g} s", flush=True)
                if stop.wait(spec.respawn_delay):
                    break
                graph.start(spec)
                if manager:
                    # every node that was active comes back, also one whose deactivate answered
                    # late (it may be inactive by now: bring_up asks each its state first)
                    again = [n for n in order if n == name or n in was_active]
                    failed = manager.lm.bring_up(again, alive=alive)
                    if failed:
                        print(f"[bringup] {failed} could not be brought back up; stopping the graph",
                              file=sys.stderr, flush=True)
                        code = 2
                        break
                    print(f"[bringup] lifecycle: {name} respawned; {len(again)} nodes active again", flush=True)
                continue
            if rc != 0:
                print(f"[bringup] {name} exited with code {rc}; stopping the graph", file=sys.stderr, flush=True)
                code = rc
                break
            if graph.specs[name].exit_on_done:
                print(f"[bringup] {name} finished; stopping the graph", flush=True)
                break
    finally:
        if manager:
            with contextlib.suppress(Exception):
                manager.lm.take_down()          # the controller publishes zero before anything stops
            manager.close()
        graph.stop_all()
        for s, h in previous.items():
            signal.signal(s, h)
    return code


def _kill(proc):
    try:
        os.killpg(proc.pid, signal.SIGKILL)
    except ProcessLookupError:
        pass


class _ManagerSession:
    """The lifecycle manager's own rclpy node, on the graph's domain, spinning in a thread."""

    def __init__(self, env: dict, names, options: dict):
        import rclpy
        from rclpy.executors import SingleThreadedExecutor
        from rclpy.signals import SignalHandlerOptions

        from glocdiff_ros.ros.lifecycle_manager import LifecycleManager
        from glocdiff_ros.ros.node import BackgroundSpinner

        self._rclpy = rclpy
        self.context = rclpy.Context()
        domain = env.get("ROS_DOMAIN_ID")
        rclpy.init(context=self.context, domain_id=int(domain) if domain else None,
                   signal_handler_options=SignalHandlerOptions.NO)
        self.node = rclpy.create_node("lifecycle_manager", context=self.context)
        self.executor = SingleThreadedExecutor(context=self.context)
        self.executor.add_node(self.node)
        self.spinner = BackgroundSpinner(self.executor)
        self.lm = LifecycleManager(self.node, names, log=lambda m: print(f"[lifecycle] {m}", flush=True),
                                   **{k: float(v) for k, v in options.items() if k != "nodes"})

    def close(self):
        self.spinner.stop()
        self.executor.shutdown(timeout_sec=1.0)
        self.node.destroy_node()
        self._rclpy.try_shutdown(context=self.context)


class DomainLease:
    """A ROS_DOMAIN_ID no other process on this machine holds (an flock per id).

    1..101 are the ids whose DDS ports stay out of Linux's ephemeral range; the caller's own
    ROS_DOMAIN_ID is skipped so tests never talk to a graph the user is running.
    """

    def __init__(self, first: int = 1, last: int = 101):
        self.domain_id, self._fd = None, None
        own = os.environ.get("ROS_DOMAIN_ID", "")
        start = first + os.getpid() % (last - first + 1)
        for k in range(last - first + 1):
            did = first + (start - first + k) % (last - first + 1)
            if str(did) == own:
                continue
            fd = os.open(f"/tmp/glocdiff-domain-{did}.lock", os.O_CREAT | os.O_RDWR, 0o666)
            try:
                fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
            except OSError:
                os.close(fd)
                continue
            self.domain_id, self._fd = did, fd
            return
        raise GraphError(f"no free ROS_DOMAIN_ID in {first}..{last}")

    def release(self):
        if self._fd is not None:
            os.close(self._fd)
            self._fd = None


@contextlib.contextmanager
def graph_session(node_name: str, use_sim_time: bool = False, out=None):
    """A private ROS domain with a ProcessGraph on it and an rclpy node of our own spinning in
    the background (the demo and the graph benchmark drive their graphs through this); on
    exit every process is stopped and the domain released."""
    import rclpy
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.parameter import Parameter

    from glocdiff_ros.ros.node import BackgroundSpinner

    lease = DomainLease()
    graph = ProcessGraph(env=child_env(lease.domain_id), out=out)
    context = rclpy.Context()
    rclpy.init(context=context, domain_id=lease.domain_id)
    node = rclpy.create_node(node_name, context=context,
                             parameter_overrides=[Parameter("use_sim_time", value=use_sim_time)])
    executor = SingleThreadedExecutor(context=context)
    executor.add_node(node)
    spinner = BackgroundSpinner(executor)
    try:
        yield graph, node
    finally:
        graph.stop_all()
        spinner.stop()
        executor.shutdown(timeout_sec=1.0)
        node.destroy_node()
        rclpy.try_shutdown(context=context)
        lease.release()


def wait_for_graph(graph: ProcessGraph, node, names, timeout: float = 120.0):
    """Until every name is a node of the graph; a process that dies first is an error."""
    deadline = time.monotonic() + timeout
    while not set(names) <= set(node.get_node_names()):
        dead = [n for n, p in graph.procs.items() if p.poll() is not None]
        if dead or time.monotonic() > deadline:
            raise GraphError(f"the graph did not come up ({', '.join(dead) or 'timeout'}):\n"
                             + "\n".join(graph.output(n)[-2000:] for n in dead))
        time.sleep(0.2)


# the shipped weights in models/: policy file, depth cue
MODEL_FILES = {"rgb": ("glocdiff.safetensors", "depth_rgb.safetensors"),
               "rgbd": ("glocdiff_rgbd.safetensors", "depth_autoencoder.safetensors")}
# where scripts/setup.sh exports each shipped pair for ONNX Runtime, beside its weights
ONNX_DIRS = {"rgb": "onnx", "rgbd": "onnx/rgbd"}


def weights_overrides(model_path, depth_path) -> dict:
    """{node: {param: value}} that run policy_node on these weights. A depth cue that reads a
    depth image (the RGB-D model) also needs the simulator's depth as a real depth camera gives
    it (holes, range limits, noise) and camera_node passing it through to /glocdiff/image_depth.
    A shipped pair also gets its own ONNX export's folder (backend auto checks that it is of
    these weights, else runs torch)."""
    from glocdiff_ros.core.weights import read_metadata

    model_path, depth_path = Path(model_path).resolve(), Path(depth_path).resolve()
    out = {"policy_node": {"model_path": str(model_path), "depth_path": str(depth_path)}}
    for key, names in MODEL_FILES.items():
        if (model_path.name, depth_path.name) == names:
            out["policy_node"]["onnx_dir"] = str(model_path.parent / ONNX_DIRS[key])
    if int(read_metadata(depth_path).get("in_channels", 3)) == 1:
        out["sim_agv_node"] = {"publish_depth": True, "depth_faults": True}
        out["camera_node"] = {"depth_topic": "/camera/depth/image_raw"}
    return out


def merge_overrides(*layers: dict) -> dict:
    """{node: {param: value}} layers, later ones winning param by param."""
    out: dict = {}
    for layer in layers:
        for node, values in (layer or {}).items():
            out.setdefault(node, {}).update(values)
    return out


def sim_episode_graph(world, out_dir, episode, models="models", overrides=None, one_process: bool = False):
    """params/sim_bringup.yaml on `world` (saved to out_dir), its `episode` loaded, the
    shipped weights from `models`, ground-truth localization (what the benchmarks and the
    fuzzer drive), then `overrides` ({node: {param: value}}) -> the graph's NodeSpecs."""
    from glocdiff_ros.core.settings import project_root

    root = project_root()
    folder = world.save(Path(out_dir))
    models = Path(models).resolve()
    graph = merge_overrides({
        "sim_agv_node": {"world_dir": str(folder), "episode": int(episode), "real_time_factor": 1.0},
        "planner_node": {"yaml_filename": str(folder / "floorplan.yaml")},
        "localization_node": {"mode": "ground_truth"},
        "policy_node": {"model_path": str(models / "glocdiff.safetensors"),
                        "depth_path": str(models / "depth_rgb.safetensors")}}, overrides)
    return load_graph(root / "params" / "sim_bringup.yaml", overrides=graph, one_process=one_process)


def long_episode_graph(seed: int, out_dir, models="models", extra=None, one_process: bool = False):
    """sim_episode_graph on a generated 8 x 14 m apartment's longest episode, with a navigator
    that never times the goal out (for measuring the graph while it drives) -> (world,
    episode, specs); `extra` ({node: {param: value}}) on top."""
    from glocdiff_ros.sim.world import WorldConfig, generate_world

    world = generate_world(seed, WorldConfig(style="apartment", size=(8.0, 14.0)))
    ep = max(world.episodes, key=lambda e: e.geodesic)
    overrides = {"navigator_node": {"timeout": 1000.0}}
    for node, values in (extra or {}).items():
        overrides.setdefault(node, {}).update(values)
    specs = sim_episode_graph(world, out_dir, world.episodes.index(ep), models, overrides, one_process=one_process)
    return world, ep, specs
