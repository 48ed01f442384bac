#!/usr/bin/env bash
# Set up from nothing (scripts/setup.sh), then run the whole test suite.
# Extra arguments go to pytest, e.g. ./scripts/test.sh tests/core -k compose
set -euo pipefail
cd "$(dirname "$0")/.."
./scripts/setup.sh
set +e
.venv/bin/python -m pytest "$@"
rc=$?
set -e
if [ "$rc" -eq 5 ]; then
  echo "test.sh: pytest collected no tests" >&2
  exit 1
fi
exit "$rc"
