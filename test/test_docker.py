"""The Dockerfiles mirror the setup: what they copy and the commands they name exist here."""
import re
import shlex
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
DOCKERFILES = [ROOT / "docker" / "Dockerfile", ROOT / "docker" / "Dockerfile.jetson"]


def _instructions(path):
    text = re.sub(r"\\\n", " ", path.read_text())
    for line in text.splitlines():
        line = line.strip()
        if line and not line.startswith("#"):
            op, _, rest = line.partition(" ")
            yield op.upper(), rest.strip()


@pytest.mark.parametrize("dockerfile", DOCKERFILES, ids=lambda p: p.name)
def test_copied_files_exist(dockerfile):
    copies = [rest for op, rest in _instructions(dockerfile) if op == "COPY"]
    assert copies
    for rest in copies:
        *sources, _dest = shlex.split(rest)
        for src in sources:
            assert (ROOT / src).exists(), f"{dockerfile.name} copies {src}, which is not in the repo"


@pytest.mark.parametrize("dockerfile", DOCKERFILES, ids=lambda p: p.name)
def test_build_steps_mirror_the_setup(dockerfile):
    runs = " ".join(rest for op, rest in _instructions(dockerfile) if op == "RUN")
    assert "rosdep install --from-paths src" in runs
    assert "colcon build --symlink-install" in runs
    assert "ln -s /ws/install/glocdiff_ros/lib/glocdiff_ros/glocdiff /usr/local/bin/glocdiff" in runs
    requirements = (ROOT / "requirements.txt").read_text()
    for group in re.findall(r"grep -E '\^\(([^)]*)\)==' requirements.txt", runs):
        for name in group.split("|"):
            assert re.search(rf"^{re.escape(name)}==", requirements, re.M), f"{name} is not pinned"
    launch = [rest for op, rest in _instructions(dockerfile) if op == "CMD"][0]
    assert "glocdiff.launch.py" in launch
    assert (ROOT / "src" / "glocdiff_ros" / "launch" / "glocdiff.launch.py").is_file()


def test_x86_image_is_ros_jazzy_base_with_the_pinned_torch():
    df = (ROOT / "docker" / "Dockerfile").read_text()
    assert re.search(r"^FROM ros:jazzy-ros-base$", df, re.M)
    assert "grep -E '^torch==' requirements.txt" in df
    assert "torch==2.13.0" in (ROOT / "requirements.txt").read_text().splitlines()


def test_package_xml_declares_what_the_nodes_import():
    xml = (ROOT / "src" / "glocdiff_ros" / "package.xml").read_text()
    for dep in ("rclpy", "glocdiff_msgs", "sensor_msgs", "nav_msgs", "geometry_msgs", "diagnostic_msgs",
                "rosgraph_msgs", "python3-numpy", "python3-opencv", "python3-yaml"):
        assert f"<exec_depend>{dep}</exec_depend>" in xml, dep
    msgs = (ROOT / "src" / "glocdiff_msgs" / "package.xml").read_text()
    assert "<member_of_group>rosidl_interface_packages</member_of_group>" in msgs
