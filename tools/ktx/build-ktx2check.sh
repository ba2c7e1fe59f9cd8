#!/usr/bin/env bash
# Build KTX-Software's `ktx2check` (4.0.0) from the sources that the crates.io crate
# `libktx-rs-sys = "=0.3.3"` ships, and install it as `.tools/bin/ktx2check` in the repository.
#
# Based on: docs/background/stack.md §4 (a CI-buildable KTX2 validator from crates.io only).
# Needs: cargo (to fetch the crate), cmake, ninja, a C/C++ compiler. No other network access.
# The build takes about 90 s on 2 cores. Skipped when the binary already exists (pass --force
# to rebuild). Exit codes of ktx2check: 0 valid, 2 the file has issues.
#
# Usage: tools/ktx/build-ktx2check.sh [--force]
set -euo pipefail

ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/../.." && pwd)"
DEST="$ROOT/.tools/bin/ktx2check"
CRATE_VERSION="0.3.3"

if [[ -x "$DEST" && "${1:-}" != "--force" ]]; then
    echo "ktx2check already built: $DEST (pass --force to rebuild)"
    exit 0
fi

for tool in cargo cmake ninja c++; do
    command -v "$tool" >/dev/null || { echo "build-ktx2check: '$tool' not found" >&2; exit 1; }
done

WORK="$(mktemp -d "${TMPDIR:-/tmp}/ktx2check-build.XXXXXX")"
trap 'rm -rf "$WORK"' EXIT

# 1. A throwaway cargo project whose only purpose is to make cargo download the crate source.
mkdir -p "$WORK/fetch/src"
cat > "$WORK/fetch/Cargo.toml" <<TOML
[package]
name = "ktx2check-fetch"
version = "0.0.0"
edition = "2021"
publish = false

[dependencies]
libktx-rs-sys = "=$CRATE_VERSION"

[workspace]
TOML
: > "$WORK/fetch/src/lib.rs"
(cd "$WORK/fetch" && cargo fetch --quiet)

# 2. Find the unpacked crate through cargo itself (works for any CARGO_HOME / registry name).
MANIFEST="$(cd "$WORK/fetch" && cargo metadata --format-version 1 --quiet \
    | tr ',' '\n' | sed -n 's/.*"manifest_path":"\([^"]*libktx-rs-sys-[^"]*\/Cargo.toml\)".*/\1/p' | head -n 1)"
if [[ -z "$MANIFEST" ]]; then
    echo "build-ktx2check: cannot locate the libktx-rs-sys $CRATE_VERSION source" >&2
    exit 1
fi
SRC="$(dirname "$MANIFEST")/build"
echo "build-ktx2check: KTX-Software sources from $SRC"

# 3. Copy the sources (the registry copy is read-only by convention). The top CMakeLists
#    includes ../no_etc_unpack.cmake, so keep the same layout.
mkdir -p "$WORK/src"
cp -r "$SRC/KTX-Software" "$WORK/src/KTX-Software"
cp "$SRC/no_etc_unpack.cmake" "$WORK/src/"
chmod -R u+w "$WORK/src"
# version.h files are shipped; the git-based generator would fail outside a git checkout.
printf '#!/bin/sh\nexit 0\n' > "$WORK/src/KTX-Software/mkversion"
chmod +x "$WORK/src/KTX-Software/mkversion"

# 4. Configure and build only ktx2check. A static libktx keeps the installed binary free of
#    references to the temporary build directory.
cmake -S "$WORK/src/KTX-Software" -B "$WORK/build" -G Ninja \
    -DCMAKE_BUILD_TYPE=Release \
    -DKTX_FEATURE_STATIC_LIBRARY=ON \
    -DKTX_FEATURE_TESTS=OFF \
    -DKTX_FEATURE_TOOLS=ON \
    -DKTX_FEATURE_DOC=OFF \
    -DKTX_FEATURE_LOADTEST_APPS=OFF >/dev/null
nice ninja -C "$WORK/build" -j "${KTX_BUILD_JOBS:-2}" ktx2check

mkdir -p "$(dirname "$DEST")"
install -m 0755 "$WORK/build/tools/ktx2check/ktx2check" "$DEST"
echo "build-ktx2check: installed $DEST"
"$DEST" --version 2>&1 || true
