#!/usr/bin/env bash
# One idempotent set-up step for a fresh machine (and a fast no-op when nothing changed):
#   1. a virtual environment in .venv with the pinned requirements (requirements.lock),
#   2. the mend of the ROS wheels' exported CMake paths (tools/mend_ros_wheels.py),
#   3. colcon build --symlink-install of every package in src/ (and fallback/tf2_msgs where no tf2_msgs is installed),
#      and numba's cache of the compiled kernels filled beside it.
# Afterwards: `source tools/env.sh` puts the workspace on the paths of the current shell.
set -euo pipefail
cd "$(dirname "$0")/.."
ROOT=$PWD
PY=${PYTHON:-python3}

if [ ! -x .venv/bin/python ]; then
  echo "setup: creating .venv"
  "$PY" -m venv .venv
fi
# shellcheck disable=SC1091
. .venv/bin/activate

stamp=.venv/.requirements.sha256
want=$(cat requirements.txt requirements.lock | sha256sum | cut -d' ' -f1)
if [ ! -f "$stamp" ] || [ "$(cat "$stamp")" != "$want" ]; then
  echo "setup: installing pinned requirements (about a minute on a fresh machine)"
  python -m pip install -q --disable-pip-version-check --upgrade pip 'setuptools==79.0.1' wheel
  python -m pip install -q --disable-pip-version-check -r requirements.txt -c requirements.lock
  python -m pip install -q --disable-pip-version-check -r requirements.lock
  python tools/mend_ros_wheels.py
  echo "$want" > "$stamp"
fi

# tf2_msgs: the ROS wheels have none. fallback/tf2_msgs (TFMessage alone, Jazzy's definition) is built only where
# no tf2_msgs is installed, neither in the venv nor in a prefix the caller's environment names (a sourced
# /opt/ros/jazzy): it never shadows a system one, and a copy built earlier is removed once a system one appears.
system_tf2_msgs=
for prefix in "$VIRTUAL_ENV" $(tr ':' ' ' <<<"${AMENT_PREFIX_PATH:-}"); do
  case $prefix in "$ROOT"/install*) continue ;; esac
  if [ -f "$prefix/share/ament_index/resource_index/packages/tf2_msgs" ]; then system_tf2_msgs=$prefix; break; fi
done
base_paths=(.)
if [ -n "$system_tf2_msgs" ]; then
  rm -rf install/tf2_msgs build/tf2_msgs
else
  base_paths+=(fallback/tf2_msgs)
fi

# colcon: rebuild only when a file under src/ (or fallback/) changed since the last successful build.
export AMENT_PREFIX_PATH=$VIRTUAL_ENV CMAKE_PREFIX_PATH=$VIRTUAL_ENV
bstamp=build/.src.sha256
# Python modules are symlinked (develop mode), so editing one needs no rebuild: hash the rest.
have=$({ find src fallback -type f -not -name '*.pyc' -not -path '*/__pycache__/*' \
         -not \( -name '*.py' -not -name setup.py -not -path '*/launch/*' \) -print0 | sort -z \
         | xargs -0 stat -c '%n %s %Y'; echo "tf2_msgs from ${system_tf2_msgs:-fallback}"; } | sha256sum | cut -d' ' -f1)
if [ ! -d install ] || [ ! -f "$bstamp" ] || [ "$(cat "$bstamp")" != "$have" ]; then
  echo "setup: colcon build --symlink-install, numba's kernel cache filled beside it"
  # The build's longest part (the interfaces' code generation) keeps one core busy: the compiled kernels, which need
  # no ROS, are cached from the source tree meanwhile (tools/warm_kernels.py; the cache lies beside the sources,
  # where the installed symlinks lead, so every later process loads them).
  src_paths=$(printf '%s:' "$ROOT"/src/saccade_core "$ROOT"/src/saccade_model "$ROOT"/src/saccade_controller)
  PYTHONPATH=${src_paths%:} python tools/warm_kernels.py >/tmp/warm_kernels_$$.log 2>&1 &
  warm=$!
  colcon --log-base log build --base-paths "${base_paths[@]}" --symlink-install --event-handlers console_direct- \
    --cmake-args -DBUILD_TESTING=OFF -DPython3_EXECUTABLE="$ROOT/.venv/bin/python" >/tmp/colcon_build_$$.log 2>&1 \
    || { cat /tmp/colcon_build_$$.log; kill "$warm" 2>/dev/null; echo "setup: colcon build failed" >&2; exit 1; }
  wait "$warm" || { cat /tmp/warm_kernels_$$.log; echo "setup: tools/warm_kernels.py failed: the compiled kernels do not build" >&2; exit 1; }
  rm -f /tmp/colcon_build_$$.log /tmp/warm_kernels_$$.log
  mkdir -p build && echo "$have" > "$bstamp"
fi
echo "setup: ready (source tools/env.sh to use the workspace in this shell)"
