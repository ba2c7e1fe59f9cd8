#!/usr/bin/env bash
# Checks that a change leaves every output byte-identical: builds the binary at BASE (a git
# revision; default HEAD) and the working tree's, runs `run.sh` with both, and diffs the
# manifests. Exit 0 when they match.
#
#   tools/byte-identity/compare.sh [BASE] [--no-gpu]
#
# MIPFIT_BASE_BIN=/path/to/mipfit skips building BASE. Work goes to $TMPDIR/mipfit-byte-identity.
set -euo pipefail
ROOT=$(cd "$(dirname "${BASH_SOURCE[0]}")/../.." && pwd)
BASE=${1:-HEAD}
GPU=${2:-}
WORK=${TMPDIR:-/tmp}/mipfit-byte-identity
mkdir -p "$WORK"
if [ -z "${MIPFIT_BASE_BIN:-}" ]; then
    rev=$(git -C "$ROOT" rev-parse "$BASE")
    tree=$WORK/base-$rev
    [ -d "$tree" ] || git -C "$ROOT" worktree add --detach "$tree" "$rev" >/dev/null
    (cd "$tree" && cargo build --release -q -p mipfit-cli)
    MIPFIT_BASE_BIN=$tree/target/release/mipfit
fi
(cd "$ROOT" && cargo build --release -q -p mipfit-cli)
"$ROOT/tools/byte-identity/run.sh" "$MIPFIT_BASE_BIN" "$WORK/before" $GPU >/dev/null
"$ROOT/tools/byte-identity/run.sh" "$ROOT/target/release/mipfit" "$WORK/after" $GPU >/dev/null
if diff "$WORK/before/MANIFEST" "$WORK/after/MANIFEST"; then
    echo "byte-identical: $(wc -l <"$WORK/after/MANIFEST") outputs ($WORK/before vs $WORK/after)"
else
    echo "outputs differ (lines above: < before, > after)" >&2
    exit 1
fi
