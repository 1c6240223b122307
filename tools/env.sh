# Source me (bash): puts the venv and the colcon install space of this workspace on the paths.
_ws_root=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
# shellcheck disable=SC1091
. "$_ws_root/.venv/bin/activate"
export AMENT_PREFIX_PATH=$VIRTUAL_ENV CMAKE_PREFIX_PATH=$VIRTUAL_ENV
# colcon's setup scripts read unset variables: relax `set -u` while sourcing them.
case $- in *u*) _ws_u=1; set +u ;; *) _ws_u= ;; esac
# shellcheck disable=SC1091
. "$_ws_root/install/setup.bash" 2>/dev/null
[ -n "$_ws_u" ] && set -u
unset _ws_u
unset _ws_root
