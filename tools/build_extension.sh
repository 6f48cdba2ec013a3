#!/usr/bin/env bash
# Builds the extension in release mode: `develop` into .venv, `wheel` into dist/.
#
# Profile-guided (PGO) when llvm-profdata is at hand (rustup's llvm-tools component, added here
# when rustup is present): an instrumented build flies one simulated hour of each case of the
# sample mission, and the release build is optimised with that profile. The numerics are the
# same to the bit (PGO changes code layout and inlining, not floating-point operations); the
# mission loop executes about 8 % fewer instructions (bench/README.md, "Profile-guided build").
# PGO=0, or no llvm-profdata, gives the plain release build.
set -euo pipefail
cd "$(dirname "$0")/.."
mode=${1:?usage: tools/build_extension.sh develop|wheel}
venv=$PWD/.venv
pgo=$PWD/target/pgo
maturin() { VIRTUAL_ENV=$venv PATH=$venv/bin:$PATH "$venv/bin/maturin" "$@"; }
build() {  # build MODE RUSTFLAGS TARGET_DIR
  case $1 in
    develop) RUSTFLAGS=$2 CARGO_TARGET_DIR=$3 maturin develop --release --quiet ;;
    wheel) rm -rf dist && RUSTFLAGS=$2 CARGO_TARGET_DIR=$3 maturin build --release --quiet --out dist ;;
    *) echo "unknown mode '$1' (develop or wheel)" >&2; exit 2 ;;
  esac
}

profdata=""
if [ "${PGO:-1}" = 1 ]; then
  if command -v rustup >/dev/null 2>&1; then rustup component add llvm-tools >/dev/null 2>&1 || true; fi
  profdata=$(ls "$(rustc --print sysroot)"/lib/rustlib/*/bin/llvm-profdata 2>/dev/null | head -n 1 || true)
  [ -n "$profdata" ] || echo "PGO: no llvm-profdata (rustup component add llvm-tools): plain release build" >&2
fi
# The wheel takes the profile of the last develop (make wheel builds that first).
if [ -z "$profdata" ] || { [ "$mode" = wheel ] && [ ! -f "$pgo/merged.profdata" ]; }; then
  build "$mode" "${RUSTFLAGS:-}" "$PWD/target"
  exit 0
fi

if [ "$mode" = develop ]; then
  # The profile of this source: instrumented build (into the venv), training flight, merge. The
  # profile is rewritten only when the instrumented build changed (rustc tracks the file: a new
  # one rebuilds every crate).
  build develop "${RUSTFLAGS:-} -Cprofile-generate=$pgo/raw" "$pgo/gen"
  so=$(sha256sum python/heliotrope/_native.abi3.so | cut -d' ' -f1)
  if [ ! -f "$pgo/merged.profdata" ] || [ "$(cat "$pgo/trained.sha256" 2>/dev/null)" != "$so" ]; then
    rm -rf "$pgo/raw"   # build scripts run instrumented too: keep only the flight's counts
    "$venv/bin/python" -c "
from heliotrope import mission
sc = mission.default_scenario()
for case in ('sun_track', 'fixed'):
    mission.run(sc, hours=1.0, case=case)"
    "$profdata" merge -o "$pgo/merged.new" "$pgo/raw"
    if cmp -s "$pgo/merged.new" "$pgo/merged.profdata"; then rm "$pgo/merged.new"; else mv "$pgo/merged.new" "$pgo/merged.profdata"; fi
    echo "$so" > "$pgo/trained.sha256"
  fi
fi
build "$mode" "${RUSTFLAGS:-} -Cprofile-use=$pgo/merged.profdata" "$pgo/use"
