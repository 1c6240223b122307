#!/usr/bin/env bash
# Run the test suite in the set-up workspace. Fails when any test fails and when no test ran
# (pytest's exit status 5 is turned into a failure). Extra arguments go to pytest.
set -uo pipefail
cd "$(dirname "$0")/.."
# shellcheck disable=SC1091
. tools/env.sh
# The formatter's check and the linter first (pyproject.toml: pyflakes, pycodestyle, bugbear, pyupgrade, import
# order): seconds; then the type checker over every package (pyproject.toml [tool.mypy]: strict):
# under a minute from a cold cache.
if [ "$#" -eq 0 ]; then
  # numba's cache, filled by the set-up, brought up to date beside the linters for every process of the runs below
  # (tools/warm_kernels.py: seconds when it is, a kernel compiled where its source changed since)
  python tools/warm_kernels.py &
  warm=$!
  ruff format --check --quiet src tests bench experiments tools || { echo "run_tests: ruff format would reformat the files above (run ruff format)" >&2; exit 1; }
  ruff check src tests bench experiments tools || { echo "run_tests: ruff found problems (ruff check --fix fixes most)" >&2; exit 1; }
  mypy || { echo "run_tests: mypy found type errors" >&2; exit 1; }
  wait "$warm" || { echo "run_tests: tools/warm_kernels.py failed: the compiled kernels do not build" >&2; exit 1; }
fi
run_pytest() {
  python -m pytest "$@"
  local rc=$?
  if [ "$rc" -eq 5 ]; then
    echo "run_tests: pytest collected no tests ($*): failing" >&2
    return 1
  fi
  return "$rc"
}
# pytest.ini names tests/ as the test path, so extra arguments may narrow the run (one pytest run, in order).
if [ "$#" -gt 0 ]; then
  run_pytest "$@"
  exit $?
fi
# The whole suite in three runs:
#  1. the tests that compute in this process only (no node processes, no DDS, no serial line, nothing timed), on two
#     pytest-xdist workers, each module on one of them (its module fixtures built once; the two quick reports, one
#     module, share their DS1);
#  2. the tests of node processes, DDS and serial lines whose deadlines are generous, on two workers, each file on
#     one of them (each test has a DDS domain of its own: tests/conftest.py);
#  3. one at a time, the tests that time what they see (a stop within 2 s, a soak that drops nothing, a shaped link,
#     settling and move ends on a serial line, a DDS lease's end, stand-in cameras paired within the capture's 5 s),
#     which another test's load would disturb. A new folder runs in run 2.
# Runs 3 and 2 leave much of the two cores idle (run 3 about 0.8 of a core, run 2 0.4-0.6: their processes wait on DDS,
# serial lines and timers), so run 1 runs beside them at the lowest priority: in a session of its own (the scheduler's
# autogroup of that session at nice 19, its processes at nice 19) it takes only the time the others leave idle. Run 3
# first, then run 2, then what is left of run 1; run 1's output follows run 2's.
# The longest modules first, so that the two workers end together (xdist hands out the scopes in order).
COMPUTE_ONLY=(tests/experiments tests/controller tests/model tests/learner tests/test_core_config_paths.py tests/test_core_head.py
              tests/test_core_imports_no_ros.py tests/test_core_validation.py tests/test_manifests.py tests/test_core_units.py
              tests/test_architecture.py tests/test_node_reference.py tests/bag/test_sqlite_bags.py tests/bag/test_pure_modules.py
              tests/bag/test_writer_reader.py tests/description/test_urdf.py tests/description/test_learned_frames.py
              tests/description/test_viewer_configs.py tests/interfaces/test_definitions.py tests/ros/test_ptu_command.py
              tests/sim/test_sim_geometry.py tests/sim/test_sim_head.py tests/sim/test_sim_render.py tests/sim/test_sim_rig.py
              tests/sim/test_sim_scene.py tests/sim/test_sim_sift.py tests/sim/test_sim_demo.py tests/sim/test_world_any_scene.py
              tests/sim/test_world_head_fixed.py tests/sim/test_world_motion.py tests/sim/test_world_movers.py
              tests/sim/test_world_photometric.py tests/sim/test_world_profile.py tests/sim/test_world_scene_change.py
              tests/sim/test_world_stream.py)
TIMED=(tests/graph/test_simulated_graph.py tests/graph/test_soak.py tests/graph/test_two_hosts.py tests/graph/test_covered_camera.py
       tests/ptu/test_move_end.py tests/ptu/test_motion.py tests/nodes/test_head_ros_settle.py tests/nodes/test_crashed_peers.py)
ignore=()
for path in "${COMPUTE_ONLY[@]}" "${TIMED[@]}"; do ignore+=("--ignore=$path"); done
# Runs 1 and 2 have a worker per core: OpenBLAS and OpenCV in each worker (and the node processes it starts) compute on
# one thread, where each would start a thread per core and the two workers' threads would contend for the two cores
# (run 1 on this project's 2-core machine: 233 s against 255 s).
one_thread() { (export OMP_NUM_THREADS=1 OPENBLAS_NUM_THREADS=1 OPENCV_FOR_THREADS_NUM=1; "$@"); }
log1=$(mktemp "${TMPDIR:-/tmp}/run_tests_1.XXXXXX")
# Run 1 is this script again with arguments (one pytest run, exit 5 a failure), its per-test limit allowing for the wait.
# The subshell becomes the new session's leader (setsid forks only for a process-group leader), so $run1 names its group.
(
  export OMP_NUM_THREADS=1 OPENBLAS_NUM_THREADS=1 OPENCV_FOR_THREADS_NUM=1
  exec setsid -w bash -c 'echo 19 > /proc/self/autogroup 2>/dev/null; exec nice -n 19 bash "$@"' run_1 \
    "$0" -n 2 --dist loadscope --timeout 1200 "${COMPUTE_ONLY[@]}"
) >"$log1" 2>&1 &
run1=$!
trap 'kill -- -"$run1" 2>/dev/null; rm -f "$log1"' EXIT
run_pytest "${TIMED[@]}"
third=$?
one_thread run_pytest -n 2 --dist loadfile tests "${ignore[@]}"
second=$?
echo "run_tests: run 1 (compute only, beside runs 3 and 2 at the lowest priority):"
wait "$run1"
first=$?
cat "$log1"
[ "$first" -eq 0 ] && [ "$second" -eq 0 ] && [ "$third" -eq 0 ]
