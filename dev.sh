#!/usr/bin/env bash
# One entry point for a fresh machine (Python >= 3.11):
#   ./dev.sh run    -> create .venv, install the package, run the main job: the node, streaming
#                      and logging to ./bags/ (Ctrl-C stops it and finishes the bag)
#   ./dev.sh test   -> create .venv, install the package, colcon-build it, run the whole test suite
#   ./dev.sh colcon -> create .venv, install the package, colcon-build it and check the install space
#   ./dev.sh soak [--duration S] -> real-time soak of the node (default 30 min; CI: --duration 120),
#                      RSS/CPU/lag/gaps to benchmarks/soak.{csv,md} (README "Reliability")
set -euo pipefail
cd "$(dirname "$0")"
export ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST
PY=${PYTHON:-python3}
if [ ! -x .venv/bin/python ]; then
    "$PY" -m venv .venv
fi
.venv/bin/pip install -q -e '.[ros,test,colcon,sweep]'

# colcon (from PyPI, GUIDE.md section 4) builds the ament_python package as a ROS workspace would,
# into .colcon/ (git-ignored); `ros2 run compressor_vib_ros compressor_vib_node` starts
# install/compressor_vib_ros/lib/compressor_vib_ros/compressor_vib_node.
colcon_build() {
    local base=.colcon
    local prefix=$base/install/compressor_vib_ros
    rm -rf "$base"
    .venv/bin/colcon --log-base "$base/log" build --paths . --build-base "$base/build" \
        --install-base "$base/install" --event-handlers console_direct- >"$base.log" 2>&1 \
        || { cat "$base.log" >&2; echo "colcon build failed" >&2; return 1; }
    local missing=0
    for f in lib/compressor_vib_ros/compressor_vib_node lib/compressor_vib_ros/compressor-vib \
             share/compressor_vib_ros/package.xml share/compressor_vib_ros/config/node.yaml \
             share/compressor_vib_ros/config/compressor.yaml \
             share/ament_index/resource_index/packages/compressor_vib_ros; do
        [ -e "$prefix/$f" ] || { echo "colcon: $prefix/$f missing" >&2; missing=1; }
    done
    [ -x "$prefix/lib/compressor_vib_ros/compressor_vib_node" ] || missing=1
    [ "$missing" = 0 ] || return 1
    # the installed executable runs from the install space and finds its packaged compressor.yaml:
    # an imu_rate that does not divide the model's internal rate is refused with exit 2 (after the
    # configuration is loaded, before any DDS traffic)
    local install site out code=0
    install=$PWD/$prefix
    site=$(echo "$install"/lib/python3*/site-packages)
    out=$(cd / && PYTHONPATH="$site" AMENT_PREFIX_PATH="$install" \
          "$install/lib/compressor_vib_ros/compressor_vib_node" \
          --ros-args -p imu_rate:=3000.0 -p bag.enabled:=false 2>&1) || code=$?
    if [ "$code" != 2 ] || ! grep -q 'imu_rate: 3000 Hz must divide' <<<"$out"; then
        echo "colcon: the installed compressor_vib_node did not run as expected (exit $code):" >&2
        echo "$out" >&2
        return 1
    fi
    rm -f "$base.log"
    echo "colcon: built and installed into $prefix (ros2 run's compressor_vib_node runs)"
}

case "${1:-}" in
    run) shift; exec .venv/bin/compressor_vib_node --ros-args --params-file config/node.yaml "$@" ;;
    test) shift; colcon_build; exec .venv/bin/python -m pytest -q "$@" ;;
    colcon) colcon_build ;;
    soak) shift; PYTHONPATH=$PWD exec .venv/bin/python benchmarks/soak.py "$@" ;;
    *) echo "usage: ./dev.sh run|test|colcon|soak [args...]" >&2; exit 2 ;;
esac
