#!/usr/bin/env bash
# The test command (make test, .ci/run): pytest over test/ in the project environment.
# pytest exit 5 (no tests collected) is a failure here: a suite that runs nothing proves nothing.
set -uo pipefail
root=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
cd "$root"
# shellcheck disable=SC1091
source env.sh || exit 1
export ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST
python -m pytest test -q "$@"
rc=$?
if [ "$rc" -eq 5 ]; then echo "run_tests: pytest collected no tests" >&2; exit 1; fi
exit "$rc"
