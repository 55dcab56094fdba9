#!/usr/bin/env bash
# One entry point for a fresh machine (Python >= 3.11):
#   ./dev.sh run   -> create .venv, install the package, run the main job: the node, streaming
#                     and logging to ./bags/ (Ctrl-C stops it and finishes the bag)
#   ./dev.sh test  -> create .venv, install the package, run the whole test suite
set -euo pipefail
cd "$(dirname "$0")"
export ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST
PY=${PYTHON:-python3}
if [ ! -x .venv/bin/python ]; then
    "$PY" -m venv .venv
fi
.venv/bin/pip install -q -e '.[ros,test]'
case "${1:-}" in
    run) shift; exec .venv/bin/compressor_vib_node --ros-args --params-file config/node.yaml "$@" ;;
    test) shift; exec .venv/bin/python -m pytest -q "$@" ;;
    *) echo "usage: ./dev.sh run|test [args...]" >&2; exit 2 ;;
esac
