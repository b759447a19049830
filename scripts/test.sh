#!/usr/bin/env bash
# Run the test suite in the project venv (created/updated by scripts/setup_venv.sh).
#
#   ./scripts/test.sh              ruff check, then all tests except those marked `slow` (pytest -m "not slow")
#   ./scripts/test.sh --slow       all tests, slow ones included
#   ./scripts/test.sh -m ros       the multi-process ROS 2 tests alone (a marker of the caller's is
#                                  ANDed with "not slow" unless it names slow or --slow is given)
#   ./scripts/test.sh ARGS...      other arguments go to pytest unchanged (e.g. -k, -x, a path).
#
# ROS isolation: RMW_IMPLEMENTATION is unset (the wheels only ship rmw_fastrtps_cpp; a stray value
# kills the process). ROS_DOMAIN_ID, unless already set, is 1 + (PID mod 200), i.e. in 1..200, so that
# concurrent runs on one host rarely share a domain (Fast DDS accepts 0..232). Discovery is limited to
# localhost, and aero_struct/nodes/fastdds_fastdisc.xml shortens Fast DDS participant announcements (avoids the
# ~2.7 s late-joiner discovery delay). Exit code: pytest's, except "no tests collected" (5) -> 1.
set -euo pipefail

ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
"$ROOT/scripts/setup_venv.sh"
cd "$ROOT"

unset RMW_IMPLEMENTATION
export ROS_DOMAIN_ID="${ROS_DOMAIN_ID:-$(( $$ % 200 + 1 ))}"
export ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST
export MPLBACKEND=Agg
export OPENBLAS_NUM_THREADS="${OPENBLAS_NUM_THREADS:-1}"  # one BLAS thread (aero_struct/__init__.py)
export FASTDDS_DEFAULT_PROFILES_FILE="$ROOT/ros_ws/src/aero_struct/aero_struct/nodes/fastdds_fastdisc.xml"

slow=0
user_marker=""
args=()
while [[ $# -gt 0 ]]; do
    case "$1" in
        --slow) slow=1 ;;
        -m) user_marker="$2"; shift ;;
        -m*) user_marker="${1#-m}" ;;
        *) args+=("$1") ;;
    esac
    shift
done
# the slow tests run only with --slow or a marker that names them, also under a marker of the
# caller's (-m ros: the ROS tests that are not slow; -m slow: the slow ones)
if [[ -n "$user_marker" ]]; then
    if [[ $slow -eq 1 || "$user_marker" == *slow* ]]; then
        marker=(-m "$user_marker")
    else
        marker=(-m "($user_marker) and not slow")
    fi
elif [[ $slow -eq 0 ]]; then
    marker=(-m "not slow")
else
    marker=()
fi

echo "test.sh: ROS_DOMAIN_ID=$ROS_DOMAIN_ID$([[ $slow -eq 1 ]] && echo ', including slow tests' || true)"
# the lint first (pyproject.toml [tool.ruff]): a finding fails the run like a failing test
if ! "$ROOT/.venv/bin/ruff" check --quiet "$ROOT"; then
    echo "test.sh: FAILURE: ruff check found the problems above" >&2
    exit 1
fi
rc=0
"$ROOT/.venv/bin/python" -m pytest ${marker[@]+"${marker[@]}"} ${args[@]+"${args[@]}"} || rc=$?
if [[ $rc -eq 5 ]]; then
    echo "test.sh: FAILURE: pytest collected no tests (exit 5)" >&2
    exit 1
fi
exit $rc
