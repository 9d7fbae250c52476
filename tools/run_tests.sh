#!/usr/bin/env bash
# Runs the test suite inside the project environment (sourced by `make test`).
# pytest's exit code 5 ("no tests collected") is turned into a failure: a suite that ran
# nothing must never look green.
set -uo pipefail
cd "$(dirname "$0")/.."
python -m pytest "$@"
rc=$?
if [ "$rc" -eq 5 ]; then
  echo "run_tests: pytest collected no tests; failing" >&2
  exit 1
fi
exit "$rc"
