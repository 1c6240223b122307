#!/usr/bin/env bash
# Run the test suite in the set-up workspace. Fails when any test fails and when no test ran
# (pytest's exit status 5 is turned into a failure). Extra arguments go to pytest.
set -uo pipefail
cd "$(dirname "$0")/.."
# shellcheck disable=SC1091
. tools/env.sh
# The linter first (pyproject.toml: pyflakes, pycodestyle, bugbear, pyupgrade, import order): seconds;
# then the type checker over every package (pyproject.toml [tool.mypy]): under a minute from a cold cache.
if [ "$#" -eq 0 ]; then
  ruff check src tests bench experiments tools || { echo "run_tests: ruff found problems (ruff check --fix fixes most)" >&2; exit 1; }
  mypy || { echo "run_tests: mypy found type errors" >&2; exit 1; }
fi
# pytest.ini names tests/ as the test path, so extra arguments may narrow the run.
python -m pytest "$@"
rc=$?
if [ "$rc" -eq 5 ]; then
  echo "run_tests: pytest collected no tests: failing" >&2
  exit 1
fi
exit "$rc"
