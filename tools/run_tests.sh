#!/usr/bin/env bash
# Run the test suite in the set-up workspace. Fails when any test fails and when no test ran
# (pytest's exit status 5 is turned into a failure). Extra arguments go to pytest.
set -uo pipefail
cd "$(dirname "$0")/.."
# shellcheck disable=SC1091
. tools/env.sh
# The formatter's check and the linter first (pyproject.toml: pyflakes, pycodestyle, bugbear, pyupgrade, import
# order): seconds; then the type checker over every package (pyproject.toml [tool.mypy]: every function annotated):
# under a minute from a cold cache.
if [ "$#" -eq 0 ]; then
  ruff format --check --quiet src tests bench experiments tools || { echo "run_tests: ruff format would reformat the files above (run ruff format)" >&2; exit 1; }
  ruff check src tests bench experiments tools || { echo "run_tests: ruff found problems (ruff check --fix fixes most)" >&2; exit 1; }
  mypy || { echo "run_tests: mypy found type errors" >&2; exit 1; }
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
# The whole suite in two runs. First the tests that compute in this process only (no node processes, no DDS,
# no pseudo-terminal, nothing timed): on two pytest-xdist workers, each module on one of them (its module fixtures
# built once; the two quick reports, one module, share their DS1). Then every other folder, one test at a time as
# before: node processes, DDS, serial lines and timing, which another test's load would disturb. A new folder runs
# in the second.
COMPUTE_ONLY=(tests/model tests/learner tests/controller tests/experiments tests/test_core_config_paths.py tests/test_core_head.py
              tests/test_core_imports_no_ros.py tests/test_core_validation.py tests/test_manifests.py)
ignore=()
for path in "${COMPUTE_ONLY[@]}"; do ignore+=("--ignore=$path"); done
run_pytest -n 2 --dist loadscope "${COMPUTE_ONLY[@]}"
first=$?
run_pytest tests "${ignore[@]}"
second=$?
[ "$first" -eq 0 ] && [ "$second" -eq 0 ]
