#!/usr/bin/env bash
# Set up from nothing (scripts/setup.sh), then run the whole test suite on bpy 5.0.1 (.venv), then
# the Blender tests (tests/blender) again on every older bpy of the version matrix.
#
# Extra arguments go to the main pytest run, e.g. ./scripts/test.sh tests/core -k compose
# (the matrix runs only when no test path is given, or when TEXTART_BPY_MATRIX is set explicitly).
#
# Version matrix: TEXTART_BPY_MATRIX (default "4.2.23 4.5.17"; "" skips it). Each version gets its
# own venv .venv-bpy<MAJOR><MINOR> (Python 3.11, bpy==<version> + requirements.txt without its bpy
# pin), cached between runs (a stamp of requirements.txt + version) and built from nothing when
# missing. On the older versions the tests marked `latest_only` (5.0-only features or heavy
# scenes already covered on 5.0.1) are deselected to keep CI within its time budget.
set -euo pipefail
cd "$(dirname "$0")/.."
./scripts/setup.sh

explicit_paths=0
for a in "$@"; do
  case "$a" in tests*|*.py|*::*) explicit_paths=1 ;; esac
done
if [ -n "${TEXTART_BPY_MATRIX+x}" ]; then MATRIX=$TEXTART_BPY_MATRIX
elif [ "$explicit_paths" -eq 1 ]; then MATRIX=""
else MATRIX="4.2.23 4.5.17"; fi

# pytest options that make sense for the matrix runs too (-q, -x, -k ..., -v)
passthru=()
for a in "$@"; do
  case "$a" in tests*|*.py|*::*) ;; *) passthru+=("$a") ;; esac
done

bpy_venv() {   # bpy_venv VERSION -> path of a ready venv (built or reused)
  local ver=$1 tag dir stamp want
  tag=$(echo "$ver" | awk -F. '{print $1 $2}')
  dir=.venv-bpy$tag
  stamp=$dir/.textart-requirements
  want=$( (grep -v '^bpy==' requirements.txt; echo "bpy==$ver") | sha256sum | cut -d' ' -f1)
  if [ -x "$dir/bin/python" ] && [ -f "$stamp" ] && [ "$(cat "$stamp")" = "$want" ]; then
    echo "$dir"; return
  fi
  echo "test.sh: building $dir (bpy $ver)" >&2
  rm -rf "$dir"
  "${PYTHON:-python3.11}" -m venv "$dir" >&2
  "$dir/bin/python" -m pip install -q --disable-pip-version-check "bpy==$ver" >&2
  grep -v '^bpy==' requirements.txt > "$dir/requirements-nobpy.txt"
  "$dir/bin/python" -m pip install -q --disable-pip-version-check -r "$dir/requirements-nobpy.txt" >&2
  echo "$want" > "$stamp"
  echo "$dir"
}

set +e
t0=$(date +%s)
.venv/bin/python -m pytest "$@"
rc=$?
echo "test.sh: main suite (bpy $(.venv/bin/python -c 'import importlib.metadata as m; print(m.version("bpy"))' 2>/dev/null)) rc=$rc in $(( $(date +%s) - t0 )) s"
set -e
if [ "$rc" -eq 5 ]; then
  echo "test.sh: pytest collected no tests" >&2
  exit 1
fi

for ver in $MATRIX; do
  t1=$(date +%s)
  dir=$(bpy_venv "$ver")
  set +e
  "$dir/bin/python" -m pytest tests/blender -m "not latest_only" -p no:cacheprovider "${passthru[@]}"
  r=$?
  set -e
  echo "test.sh: tests/blender on bpy $ver rc=$r in $(( $(date +%s) - t1 )) s"
  if [ "$r" -ne 0 ]; then rc=$r; fi
done
exit "$rc"
