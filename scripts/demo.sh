#!/usr/bin/env bash
# Set up from nothing, then run the main job: Newell's teapot in every TextArt style,
# written as SVG + PostScript + PNG into ./out/ (or the folder given as $1).
set -euo pipefail
cd "$(dirname "$0")/.."
./scripts/setup.sh
OUT=${1:-out}
mkdir -p "$OUT"
PY=.venv/bin/python
for style in text hatch; do
  echo "demo: teapot, $style style"
  $PY scripts/textart_batch.py --model teapot --style "$style" \
      --svg "$OUT/teapot_$style.svg" --ps "$OUT/teapot_$style.ps" --png "$OUT/teapot_$style.png" \
      --stats "$OUT/teapot_$style.json"
done
echo "demo: wrote $(ls "$OUT"/teapot_* | tr '\n' ' ')"
