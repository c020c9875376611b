"""The workspace a newcomer gets from `make setup`: env.sh, installed executables, idempotence."""
import ast
import os
import subprocess
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def _entry_points():
    tree = ast.parse((ROOT / "src" / "glocdiff_ros" / "setup.py").read_text())
    for node in ast.walk(tree):
        if isinstance(node, ast.Assign) and getattr(node.targets[0], "id", "") == "EXECUTABLES":
            return ast.literal_eval(node.value)
    raise AssertionError("no EXECUTABLES in setup.py")


def test_every_node_executable_is_installed_where_ros2_run_looks():
    lib = ROOT / "install" / "glocdiff_ros" / "lib" / "glocdiff_ros"
    for name in _entry_points():
        exe = lib / name
        assert exe.is_file() and os.access(exe, os.X_OK), f"{exe} missing"
        assert ".venv/bin/python" in exe.read_text().splitlines()[0]


def test_env_sh_gives_the_import_line_and_loopback_dds():
    script = ("source env.sh && python -c 'import rclpy, glocdiff_msgs.msg, glocdiff_msgs.action, glocdiff_ros' "
              "&& echo $ROS_AUTOMATIC_DISCOVERY_RANGE && glocdiff --help >/dev/null && echo ok")
    env = {k: v for k, v in os.environ.items() if not k.startswith(("AMENT", "COLCON", "ROS_"))}
    out = subprocess.run(["bash", "-c", script], cwd=ROOT, env=env, capture_output=True, text=True, timeout=60)
    assert out.returncode == 0, out.stderr
    assert out.stdout.split() == ["LOCALHOST", "ok"]


def test_setup_run_again_with_nothing_changed_rebuilds_nothing():
    out = subprocess.run(["bash", "scripts/setup.sh"], cwd=ROOT, capture_output=True, text=True, timeout=600)
    assert out.returncode == 0, out.stdout + out.stderr
    assert "colcon build" not in out.stdout and "creating" not in out.stdout
    assert out.stdout.strip() == "setup: ready (source env.sh)"


def test_glocdiff_is_an_executable_that_other_programs_can_call():
    # not a shell function: timeout, xargs and subprocess find it on PATH after env.sh
    script = ("source env.sh && test \"$(type -t glocdiff)\" = file "
              "&& timeout 60 glocdiff --help >/dev/null && echo bench | xargs glocdiff --help >/dev/null "
              "&& python -c 'import subprocess; subprocess.run([\"glocdiff\", \"world\", \"--help\"], check=True, "
              "capture_output=True)' && echo ok")
    env = {k: v for k, v in os.environ.items() if not k.startswith(("AMENT", "COLCON", "ROS_"))}
    out = subprocess.run(["bash", "-c", script], cwd=ROOT, env=env, capture_output=True, text=True, timeout=120)
    assert out.returncode == 0, out.stderr
    assert out.stdout.split() == ["ok"]
