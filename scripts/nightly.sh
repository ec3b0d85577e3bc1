#!/usr/bin/env bash
# Nightly regression sweep: build release, run studies/nightly/nightly.toml into a temp
# folder, and compare it with the committed baseline. Exit 0 no drift, 1 drift (every
# cell and metric outside tolerance is printed, largest first, then the full table), 2 cannot compare (the
# baseline is stale: cells added or removed, another study, another schema), anything
# else a build or run failure.
#
#   scripts/nightly.sh                 # what CI runs
#   NIGHTLY_JSON=out.json scripts/nightly.sh   # also keep the JSON report
#   NIGHTLY_KEEP=1 scripts/nightly.sh  # keep the run folder (path printed)
#
# Refreshing the baseline on purpose: see studies/nightly/README.md.
set -euo pipefail

root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cd "$root"
study="studies/nightly/nightly.toml"
baseline="studies/nightly/baseline.toml"

cargo build --release --locked --workspace --bins
bin="$root/target/release/rollsweep"

work="$(mktemp -d "${TMPDIR:-/tmp}/rollsweep-nightly.XXXXXX")"
if [[ -z "${NIGHTLY_KEEP:-}" ]]; then
    trap 'rm -rf "$work"' EXIT
else
    echo "nightly: keeping $work"
fi

start=$(date +%s)
"$bin" run "$study" --out "$work/out" --quiet
echo "nightly: sweep ran in $(( $(date +%s) - start )) s"

status=0
"$bin" regress "$work/out" --baseline "$baseline" --verbose || status=$?
if [[ -n "${NIGHTLY_JSON:-}" ]]; then
    "$bin" regress "$work/out" --baseline "$baseline" --json > "$NIGHTLY_JSON" || true
fi
case $status in
    0) echo "nightly: no drift" ;;
    1) echo "nightly: DRIFT against $baseline (if intended, refresh it: studies/nightly/README.md)" ;;
    2) echo "nightly: cannot compare with $baseline (stale baseline? studies/nightly/README.md)" ;;
    *) echo "nightly: regress failed with exit $status" ;;
esac
exit $status
