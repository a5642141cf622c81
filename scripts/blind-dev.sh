#!/bin/sh
# The diagnosis on data it did not make: every case of the independent
# simulator's development set (../shared/data/blind-dev, or $1) through
# ../shared/tools/score-blind.py with its nominal.ini, from scratch, and the
# set's total run time.  Exit status: the scorer's (0 when >= 80 % right and
# none confidently wrong).
set -u
SMC=${SMC:-build/smc}
SET=${1:-../shared/data/blind-dev}
OUT=${2:-out/blind-dev}
THREADS=${THREADS:-2}
SCORER=${SCORER:-$(dirname "$SET")/../tools/score-blind.py}
[ -f "$SET/answers.json" ] || { echo "blind-dev: no development set at $SET" >&2; exit 2; }
[ -f "$SCORER" ] || SCORER=../shared/tools/score-blind.py
rm -rf "$OUT"
start=$(date +%s)
python3 "$SCORER" "$SMC" "$SET/nominal.ini" "$SET" "$SET/answers.json" --out "$OUT" --threads "$THREADS"
rc=$?
echo "blind-dev: total run time $(( $(date +%s) - start )) s on $THREADS threads (results in $OUT)"
exit $rc
