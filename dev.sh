#!/usr/bin/env bash
# One entry point for a fresh machine (Python >= 3.11). The first call creates .venv and installs
# the package; later calls reinstall only when its install inputs change (see below), so after the
# first set-up every command runs offline.
#   ./dev.sh run    -> create .venv, install the package, run the main job: the node, streaming
#                      and logging to ./bags/ (Ctrl-C stops it and finishes the bag)
#   ./dev.sh test   -> create .venv, install the package, colcon-build it, run the whole test suite
#   ./dev.sh colcon -> create .venv, install the package, colcon-build it and check the install space
#   ./dev.sh soak [--duration S] -> real-time soak of the node (default 30 min; CI: --duration 120),
#                      RSS/CPU/lag/gaps to benchmarks/soak.{csv,md} (docs/reliability.md)
set -euo pipefail
cd "$(dirname "$0")"
export ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST
PY=${PYTHON:-python3}
if [ ! -x .venv/bin/python ]; then
    "$PY" -m venv .venv
fi
# Install (editable) only when what determines the install changed, so that after the first set-up
# run, test and colcon work without a package registry. The stamp is a hash of the install inputs
# (the Python, the extras, setup.py, setup.cfg, pyproject.toml, package.xml, the ament resource
# marker), written only after pip succeeded. An editable install maps the package folder, so edits
# to its modules, new subpackages included, need no reinstall. DEV_REINSTALL=1 (or deleting the
# stamp) forces one.
SPEC='.[ros,test,colcon,sweep]'
STAMP=.venv/install-inputs.sha256
install_hash() {
    .venv/bin/python - "$SPEC" <<'PYEOF'
import hashlib
import sys
h = hashlib.sha256(f'{sys.version}\n{sys.argv[1]}\n'.encode())
for name in ('setup.py', 'setup.cfg', 'pyproject.toml', 'package.xml',
             'resource/compressor_vib_ros'):
    try:
        with open(name, 'rb') as f:
            data = f.read()
    except FileNotFoundError:
        data = b'(absent)'
    h.update(f'{name} {len(data)}\n'.encode() + data)
print(h.hexdigest())
PYEOF
}
want=$(install_hash)
if [ "${DEV_REINSTALL:-0}" != 0 ] || [ ! -x .venv/bin/compressor_vib_node ] \
        || [ ! -x .venv/bin/colcon ] || [ "$(cat "$STAMP" 2>/dev/null)" != "$want" ]; then
    rm -f "$STAMP"
    .venv/bin/pip install -q -e "$SPEC"
    echo "$want" >"$STAMP"
fi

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
             share/compressor_vib_ros/layouts/compressor_vib.foxglove.json \
             share/compressor_vib_ros/layouts/compressor_vib.plotjuggler.xml \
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
