#!/usr/bin/env bash
# One idempotent setup: .venv from requirements.txt, the ROS CMake path fix, colcon build.
# Each step runs only when its inputs changed since the last successful run, so a second
# run with nothing changed is a few hashes (well under 10 s).
set -euo pipefail
root=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
cd "$root"

PYTHON=${PYTHON:-python3.11}
venv="$root/.venv"
export ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST

hash_of() { cat "$@" 2>/dev/null | sha256sum | cut -d' ' -f1; }

# 1. Python environment, pinned.
req_hash=$(hash_of requirements.txt scripts/fix_ros_cmake.py)
if [ ! -x "$venv/bin/python" ] || [ "$(cat "$venv/.glocdiff-requirements" 2>/dev/null)" != "$req_hash" ]; then
  echo "setup: creating $venv from requirements.txt (about 2 minutes)"
  if ! command -v "$PYTHON" >/dev/null; then
    echo "setup: $PYTHON not found; set PYTHON to a Python 3.11 interpreter" >&2; exit 1
  fi
  [ -x "$venv/bin/python" ] || "$PYTHON" -m venv "$venv"
  "$venv/bin/python" -m pip install --quiet --upgrade 'pip==26.3' 2>&1 | grep -v "is ignored" || true
  "$venv/bin/python" -m pip install --quiet --no-deps -r requirements.txt 2>&1 | grep -v "is ignored" || true
  "$venv/bin/python" -m pip check >/dev/null || { "$venv/bin/python" -m pip check; exit 1; }
  "$venv/bin/python" scripts/fix_ros_cmake.py
  rm -rf build install log   # a new interpreter invalidates the CMake cache
  echo "$req_hash" > "$venv/.glocdiff-requirements"
fi

# 2. Workspace build. glocdiff_ros is a symlink install, so Python edits need no rebuild;
# interface files, package manifests and entry points do.
src_hash=$( (find src interfaces -type f \( -name '*.msg' -o -name '*.srv' -o -name '*.action' \
      -o -name 'package.xml' -o -name 'CMakeLists.txt' -o -name 'setup.py' -o -name 'setup.cfg' \
      -o -path '*/launch/*' -o -path '*/resource/*' \) | sort | xargs sha256sum; echo "$req_hash") | sha256sum | cut -d' ' -f1)
if [ ! -f install/setup.bash ] || [ "$(cat install/.glocdiff-src 2>/dev/null)" != "$src_hash" ]; then
  echo "setup: colcon build"
  # shellcheck disable=SC1091
  source "$venv/bin/activate"
  export AMENT_PREFIX_PATH="$venv" CMAKE_PREFIX_PATH="$venv"
  # interfaces/: message packages the ROS 2 wheels lack (tf2_msgs), built only where the
  # environment has none of its own (a full ROS install brings the real one)
  bases=(src)
  "$venv/bin/python" -c "import tf2_msgs" 2>/dev/null || bases+=(interfaces)
  colcon build --symlink-install --base-paths "${bases[@]}" --event-handlers console_direct- \
    --cmake-args -DBUILD_TESTING=OFF -DPython3_EXECUTABLE="$venv/bin/python" >log_colcon.txt 2>&1 \
    || { tail -40 log_colcon.txt; echo "setup: colcon build failed (full log: log_colcon.txt)" >&2; exit 1; }
  rm -f log_colcon.txt
  echo "$src_hash" > install/.glocdiff-src
fi
# 3. The shipped models as ONNX files, which policy_node runs with ONNX Runtime (params/policy.yaml
# backend auto): the RGB model in models/onnx, the RGB-D model in models/onnx/rgbd. Each is redone
# when its weights, the exporter or the policy's settings change (about a minute each).
export_onnx() {  # <out folder> <policy weights> <depth weights>
  local out=$1 model=$2 depth=$3 h
  h=$(hash_of "$model" "$depth" src/glocdiff_ros/glocdiff_ros/core/model/onnx_export.py params/policy.yaml \
    <(echo "$req_hash"))
  [ "$(cat "$out/.glocdiff-export" 2>/dev/null)" = "$h" ] && return 0
  echo "setup: glocdiff export onnx --out $out (about a minute)"
  # shellcheck disable=SC1091
  (source "$root/env.sh" && python -m glocdiff_ros export onnx --model "$model" --depth "$depth" --out "$out" \
    >log_export.txt 2>&1) || { tail -20 log_export.txt; echo "setup: ONNX export failed (full log: log_export.txt)" >&2; exit 1; }
  rm -f log_export.txt
  echo "$h" > "$out/.glocdiff-export"
}
export_onnx models/onnx models/glocdiff.safetensors models/depth_rgb.safetensors
export_onnx models/onnx/rgbd models/glocdiff_rgbd.safetensors models/depth_autoencoder.safetensors

# 4. `glocdiff` on PATH: the package's console script, linked into .venv/bin so that
# timeout, xargs, subprocess and a Dockerfile's CMD can call it once env.sh is sourced.
ln -sfn ../../install/glocdiff_ros/lib/glocdiff_ros/glocdiff "$venv/bin/glocdiff"
echo "setup: ready (source env.sh)"
